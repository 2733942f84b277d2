//! StableLego's force model of an assembly as one LP that grows and shrinks
//! with the assembly, kept solved by the warm-started simplex.
//!
//! Units are chosen so that the numbers stay near 1: forces are measured in
//! units of the knob capacity `T` and lever arms in studs (`L`). The objective
//! is StableLego's `Σ|residual| + α·Σ max drag + β·Σ drag` in newtons and
//! newton-metres, divided by `α·T`, so its minimisers are exactly StableLego's.
//!
//! Per brick, five balance rows (Fx, Fy, Fz, τx, τy), each with its residual
//! pair as the row's unit columns, and a max-drag column. Per knob connection
//! of one stud, 3 or 4 contact points, each with a support and a drag column
//! (acting on both bricks, or on the upper brick alone when the lower one is
//! the base plate, which supplies any force) and a row `drag ≤ max drag` of
//! the upper brick (its slack is the row's unit column); two free knob-press
//! columns. Per pair of cells side by side in a layer, one compressive
//! contact column. Variables StableLego keeps in pairs tied by equalities are
//! merged (the two presses of a stud along an axis are one free variable).
//!
//! A brick's rows and columns are added when it is pushed and removed when it
//! is popped, in last-in-first-out order like [`Assembly`]'s bricks; a push is
//! recorded at once and *materialised* (added to the LP and the LP
//! re-optimised from the previous optimal basis) only when an analysis asks,
//! so a build that never asks costs nothing. Each materialised brick keeps an
//! undo mark, so popping it restores the previous optimum exactly.
//!
//! The LP decomposes into the connected components of the contact graph (the
//! plate is not a node); an analysis reads the component of one brick.

use std::collections::HashSet;

use super::lu::NONE;
use super::simplex::{Mark, Simplex, Status};
use super::{Analysis, Failure, Interrupt, CAPACITY_TOLERANCE, RESIDUAL_TOLERANCE, TIE_THRESHOLD};
use crate::assembly::Assembly;

/// The physical constants of the model (StableLego's configuration).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Constants {
    /// Gravity, m/s².
    pub g: f64,
    /// Friction capacity of one contact point, N.
    pub capacity_n: f64,
    /// Brick height, m.
    pub brick_height_m: f64,
    /// Stud pitch, m.
    pub stud_pitch_m: f64,
    /// Weight of the sum of per-brick maximum drags.
    pub alpha: f64,
    /// Weight of the sum of all drags.
    pub beta: f64,
}

impl Default for Constants {
    fn default() -> Self {
        Constants {
            g: 9.8,
            capacity_n: 0.98,
            brick_height_m: 0.0096,
            stud_pitch_m: 0.0078,
            alpha: 1e-3,
            beta: 1e-6,
        }
    }
}

/// Contact point offsets (dx, dy) in studs from the stud centre when the upper
/// brick is 1×N (4 points) and 2×N (3 points).
pub const FOUR_POINTS: [(f64, f64); 4] = [(0.0, -0.25), (-0.25, 0.0), (0.0, 0.25), (0.25, 0.0)];
/// See [`FOUR_POINTS`].
pub const THREE_POINTS: [(f64, f64); 3] = [(0.125, -0.125), (-0.25, 0.0), (0.125, 0.125)];

/// Row offsets of the five balance equations of a brick.
const FX: u32 = 0;
const FY: u32 = 1;
const FZ: u32 = 2;
const TX: u32 = 3;
const TY: u32 = 4;
const EQUATIONS: [&str; 5] = ["Fx", "Fy", "Fz", "Tx", "Ty"];

/// Pivots allowed per optimisation, per row of the LP (plus a floor); past
/// it the LP is solved again from the all-residual basis.
const PIVOTS_PER_ROW: usize = 50;

/// The objective's coefficients and the press lever, in the LP's units.
#[derive(Debug, Clone, Copy)]
struct Scale {
    /// Residual of a force balance, per unit of `T`.
    force: f64,
    /// Residual of a torque balance, per `T`·stud.
    torque: f64,
    /// A brick's max drag, per `T`.
    max: f64,
    /// Each drag, per `T`.
    drag: f64,
    /// Half a brick's height in studs (the knob presses' and side contacts' lever).
    h: f64,
}

impl Scale {
    fn new(k: &Constants) -> Self {
        let l = k.stud_pitch_m;
        Scale {
            force: 1.0 / k.alpha,
            torque: l / k.alpha,
            max: 1.0,
            drag: k.beta / k.alpha,
            h: k.brick_height_m / 2.0 / l,
        }
    }
}

/// A brick in the LP.
#[derive(Debug, Clone)]
struct BrickLp {
    /// Its index in the assembly.
    asm: u32,
    /// First of its five balance rows.
    row0: u32,
    /// Per balance row: its residual columns (+, −).
    residual: [[u32; 2]; 5],
    /// Its max-drag column.
    max_col: u32,
    /// Its drag columns (it is the upper brick of the contact).
    drags: Vec<u32>,
    /// Centre of its footprint, studs.
    centre: (f64, f64),
    /// Whether its connections have 4 contact points (1×N).
    four_point: bool,
    /// Whether it sits on the base plate.
    on_base: bool,
    /// Its layer.
    z: u32,
    /// Its weight, in units of `T`.
    weight: f64,
    /// Rows and columns added when it was materialised.
    rows: (u32, u32),
    cols: (u32, u32),
    /// Bricks whose drag lists its materialisation extended.
    extended: Vec<u32>,
    /// The LP's state before it was added.
    mark: Mark,
    /// Whether the LP was at an optimum then.
    optimal_before: bool,
    /// The costs shifted and not yet put back when it was added (an undo
    /// brings the LP back to that state, shifted costs included).
    shifted_before: Vec<(u32, f64)>,
    /// Where it is (to recognise it when it is pushed again).
    placement: crate::placement::Placement,
}

/// StableLego's force model of (part of) an assembly, kept optimal as bricks
/// are pushed and popped.
#[derive(Debug, Clone)]
pub struct ForceModel {
    k: Constants,
    scale: Scale,
    lp: Simplex,
    /// Materialised bricks, in push order.
    bricks: Vec<BrickLp>,
    /// Pushed but not yet materialised (assembly indices, in push order).
    pending: Vec<u32>,
    /// Per assembly index: its local index among `bricks`, or `NONE`.
    local_of: Vec<u32>,
    /// Whether the LP is at an optimum.
    optimal: bool,
    /// Whether pops are allowed (otherwise the journal is dropped after each settle).
    undoable: bool,
    /// Whether the last materialised brick has been popped but kept, solved,
    /// in case the same brick is pushed again next (a check, then the step).
    spec: bool,
    /// Optimisations run (materialisations, re-solves and the ties rule's phases).
    pub lp_solves: u64,
    /// During a cold start only: per local brick, every contact point
    /// (under it and on top of it) and the knob presses of each of its
    /// studs, whichever of the two bricks of a connection was listed first
    /// (the whole structure's crash must not depend on the listing order).
    cold: Option<Vec<ColdSupport>>,
    /// Asked inside the simplex.
    interrupt: Interrupt,
    /// Costs a crash shifted (see [`Simplex::shift_costs`]), put back after
    /// the next dual simplex phase.
    shifted: Vec<(u32, f64)>,
}

/// How an optimisation ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Settled {
    Optimal,
    /// No optimum (numerical trouble, even from the all-residual basis).
    NotConverged,
    /// The interrupt stopped it.
    Interrupted,
}

impl Settled {
    /// Both ended well, or the worse of the two (an interrupt first).
    fn and(self, other: Settled) -> Settled {
        match (self, other) {
            (Settled::Interrupted, _) | (_, Settled::Interrupted) => Settled::Interrupted,
            (Settled::NotConverged, _) | (_, Settled::NotConverged) => Settled::NotConverged,
            _ => Settled::Optimal,
        }
    }
}

impl ForceModel {
    /// An empty model. With `undoable`, pops restore earlier optima (the
    /// search's way of working); without, the model only grows (a one-off
    /// analysis, which then keeps no journal).
    pub fn new(k: Constants, undoable: bool) -> Self {
        ForceModel {
            k,
            scale: Scale::new(&k),
            lp: Simplex::new(),
            undoable,
            bricks: Vec::new(),
            pending: Vec::new(),
            local_of: Vec::new(),
            optimal: true,
            spec: false,
            lp_solves: 0,
            cold: None,
            shifted: Vec::new(),
            interrupt: Interrupt::never(),
        }
    }

    /// The model's constants.
    pub fn constants(&self) -> &Constants {
        &self.k
    }

    /// Bricks pushed (materialised or not).
    pub fn len(&self) -> usize {
        self.bricks.len() - usize::from(self.spec) + self.pending.len()
    }

    /// Whether nothing is pushed.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The LP's objective at its current point (StableLego's objective over
    /// `α·T`).
    pub fn objective(&self) -> f64 {
        self.lp.objective()
    }

    /// The optimality certificate of the current basis, recomputed from it:
    /// the largest violation of `A x = b` and the bounds, and the smallest
    /// reduced cost of a column that could move (for tests).
    #[cfg(test)]
    pub(crate) fn certificate(&mut self) -> (f64, f64) {
        // The maintained values must agree with a fresh computation, and
        // then be primal and dual feasible.
        let (dx, _, dd) = self.lp.drift();
        (
            self.lp.infeasibility().max(dx),
            self.lp.worst_reduced_cost().min(-dd),
        )
    }

    /// Simplex pivots made so far.
    pub fn pivots(&self) -> u64 {
        self.lp.pivots
    }

    /// Basis factorisations made so far.
    pub fn refactors(&self) -> u64 {
        self.lp.refactors
    }

    /// Records brick `b` of the assembly (placed, not yet in the model).
    pub fn push(&mut self, b: usize) {
        self.pending.push(b as u32);
    }

    /// Takes back the last push; returns its assembly index.
    pub fn pop(&mut self) -> Option<usize> {
        if let Some(b) = self.pending.pop() {
            return Some(b as usize);
        }
        assert!(
            self.undoable,
            "ForceModel::pop on a model built without undo"
        );
        self.discard_spec();
        let brick = self.bricks.last()?;
        // Kept (solved) until something else happens; see `settle`.
        self.spec = true;
        Some(brick.asm as usize)
    }

    /// Really removes the speculatively kept brick, if any.
    fn discard_spec(&mut self) {
        if std::mem::take(&mut self.spec) {
            self.undo_last();
        }
    }

    /// Removes the last materialised brick's rows and columns, restoring the
    /// LP as it was before it.
    fn undo_last(&mut self) {
        let Some(brick) = self.bricks.pop() else {
            return;
        };
        self.lp.undo(brick.mark);
        for &o in &brick.extended {
            let drags = &mut self.bricks[o as usize].drags;
            while drags.last().is_some_and(|&c| c >= brick.cols.0) {
                drags.pop();
            }
        }
        self.local_of[brick.asm as usize] = NONE;
        self.optimal = brick.optimal_before;
        self.shifted = brick.shifted_before;
    }

    /// Materialises every pending brick, re-optimising after each (so every
    /// pop lands on an optimum), or with `each = false` once at the end.
    fn settle(&mut self, asm: &Assembly, each: bool) -> Settled {
        let mut pending = std::mem::take(&mut self.pending);
        if self.spec {
            // The kept brick comes back when the first push is that brick
            // again, at the same place.
            let last = self.bricks.last().expect("a kept brick");
            let same = pending.first().is_some_and(|&b| {
                b == last.asm
                    && asm.bricks().get(b as usize).map(|p| p.placement) == Some(last.placement)
            });
            if same {
                self.spec = false;
                pending.remove(0);
            } else {
                self.discard_spec();
            }
        }
        let mut ok = Settled::Optimal;
        if !each && self.bricks.is_empty() && !pending.is_empty() {
            // A cold start: every brick at once, then one physical basis.
            self.cold = Some(Vec::with_capacity(pending.len()));
            for &b in &pending {
                self.materialize(asm, b as usize, false);
            }
            self.global_crash();
            self.cold = None;
            self.optimal = false;
        }
        for &b in &pending {
            if self.local_of.get(b as usize).is_some_and(|&l| l != NONE) {
                continue;
            }
            // Once interrupted, the rest is only added (each brick's undo
            // mark then records a model that is not optimal, so a pop
            // back to it re-optimises).
            if each && !self.optimal && ok != Settled::Interrupted {
                ok = ok.and(self.optimize());
            }
            self.materialize(asm, b as usize, true);
            self.optimal = false;
        }
        if !self.optimal && ok != Settled::Interrupted {
            ok = ok.and(self.optimize());
        }
        if !self.undoable {
            self.lp.forget();
        }
        ok
    }

    /// Asked inside the simplex from now on (see [`crate::stability::Interrupt`]):
    /// an optimisation it stops leaves the model not optimal, and the next
    /// analysis goes on from where it stopped.
    pub fn set_interrupt(&mut self, interrupt: Interrupt) {
        self.interrupt = interrupt;
    }

    /// Re-optimises; on numerical trouble or too many pivots, solves again
    /// from the all-residual basis ([`Settled::NotConverged`] when that fails
    /// too). An interrupt stops it wherever it is.
    fn optimize(&mut self) -> Settled {
        self.lp_solves += 1;
        if self.interrupt.now() {
            self.optimal = false;
            return Settled::Interrupted;
        }
        let limit = PIVOTS_PER_ROW * self.lp.n_rows() + 1000;
        let mut status = Status::Optimal;
        if self.lp.primal_infeasible() {
            status = self.lp.dual_optimize(limit, &self.interrupt);
        }
        // A crash's shifted costs go back.
        let shifted = std::mem::take(&mut self.shifted);
        self.lp.restore_costs(&shifted);
        if status == Status::Optimal {
            status = self.lp.optimize(limit, &self.interrupt);
        }
        if status != Status::Optimal && status != Status::Interrupted {
            self.lp.reset_to_units();
            status = self.lp.optimize(limit, &self.interrupt);
        }
        self.optimal = status == Status::Optimal;
        match status {
            Status::Optimal => Settled::Optimal,
            Status::Interrupted => Settled::Interrupted,
            _ => Settled::NotConverged,
        }
    }

    /// Adds brick `b`'s rows and columns to the LP.
    fn materialize(&mut self, asm: &Assembly, b: usize, crash: bool) {
        if self.local_of.len() < asm.len() {
            self.local_of.resize(asm.len(), NONE);
        }
        let mark = self.lp.mark();
        let (r0, c0) = (self.lp.n_rows() as u32, self.lp.n_cols() as u32);
        let sc = self.scale;
        let pb = &asm.bricks()[b];
        let f = pb.footprint;
        let centre = (
            f.x0 as f64 + (f.x1 - f.x0 - 1) as f64 / 2.0,
            f.y0 as f64 + (f.y1 - f.y0 - 1) as f64 / 2.0,
        );
        let weight = pb.mass_kg * self.k.g / self.k.capacity_n;
        let mut residual = [[NONE; 2]; 5];
        for (r, res) in residual.iter_mut().enumerate() {
            let rhs = if r as u32 == FZ { weight } else { 0.0 };
            let cost = if r < 3 { sc.force } else { sc.torque };
            let (_, units) = self.lp.add_row(rhs, cost, true, &[]);
            *res = units;
        }
        let max_col = self.lp.add_col(sc.max, 0.0, f64::INFINITY, &[]) as u32;
        let local = self.bricks.len() as u32;
        self.local_of[b] = local;
        self.bricks.push(BrickLp {
            asm: b as u32,
            row0: r0,
            residual,
            max_col,
            drags: Vec::new(),
            centre,
            four_point: pb.four_point,
            on_base: f.z == 0,
            z: f.z,
            weight,
            rows: (r0, r0),
            cols: (c0, c0),
            extended: Vec::new(),
            mark,
            optimal_before: self.optimal,
            shifted_before: self.shifted.clone(),
            placement: pb.placement,
        });
        if let Some(cold) = self.cold.as_mut() {
            cold.push(ColdSupport::default());
        }

        // Knob connections: studs of b on the plate or on bricks below, and
        // studs of bricks above on b.
        let mut extended = Vec::new();
        let mut support = Support::default();
        for c in f.cells() {
            if c[2] == 0 {
                self.add_stud(local, None, c[0], c[1], Some((&mut support, false)));
            } else if let Some(lo) = self.model_occupant(asm, [c[0], c[1], c[2] - 1]) {
                self.add_stud(local, Some(lo), c[0], c[1], Some((&mut support, false)));
            }
            if let Some(up) = self.model_occupant(asm, [c[0], c[1], c[2] + 1]) {
                if up != local {
                    self.add_stud(up, Some(local), c[0], c[1], Some((&mut support, true)));
                    if !extended.contains(&up) {
                        extended.push(up);
                    }
                }
            }
        }
        // Side contacts, one per pair of cells side by side (compressive).
        for c in f.cells() {
            let [x, y, z] = c;
            if let Some(o) = self
                .model_occupant(asm, [x + 1, y, z])
                .filter(|&o| o != local)
            {
                self.add_side(local, o, 0);
            }
            if x > 0 {
                if let Some(o) = self
                    .model_occupant(asm, [x - 1, y, z])
                    .filter(|&o| o != local)
                {
                    self.add_side(o, local, 0);
                }
            }
            if let Some(o) = self
                .model_occupant(asm, [x, y + 1, z])
                .filter(|&o| o != local)
            {
                self.add_side(local, o, 1);
            }
            if y > 0 {
                if let Some(o) = self
                    .model_occupant(asm, [x, y - 1, z])
                    .filter(|&o| o != local)
                {
                    self.add_side(o, local, 1);
                }
            }
        }
        let me = &mut self.bricks[local as usize];
        me.rows.1 = self.lp.n_rows() as u32;
        me.cols.1 = self.lp.n_cols() as u32;
        me.extended = extended;
        if crash {
            self.crash(local, weight, &support);
        }
    }

    /// The physical start for a whole structure: every brick's weight and
    /// what loads it carried by a triangle of its contacts around their
    /// centre of pressure (as [`ForceModel::crash`] does for one brick), and
    /// the resulting basis installed and factorised once. A brick that rests
    /// on something is carried by the contacts under it; one that rests on
    /// nothing hangs from the contacts on top of it, and nothing rests on a
    /// brick that hangs while it can rest on something else. The bricks are
    /// taken in the order the load flows (a brick before those that carry
    /// it; the highest first among those ready), so each brick's load is
    /// known when it is reached, whatever the listing order. A brick no
    /// triangle carries keeps its load in its residuals (the simplex then
    /// finds the drags that hold it).
    fn global_crash(&mut self) {
        let n = self.bricks.len();
        let cold = self.cold.take().unwrap_or_default();
        // A brick rests on something when a chain of bricks, each on the
        // one below, leads from it down to the plate; every other brick
        // hangs (from the bricks on top of it).
        let mut hangs = vec![true; n];
        let mut found: Vec<u32> = Vec::new();
        for (l, c) in cold.iter().enumerate() {
            if c.points.iter().any(|p| !p.drag_is_up && p.other == NONE) {
                hangs[l] = false;
                found.push(l as u32);
            }
        }
        while let Some(g) = found.pop() {
            for p in &cold[g as usize].points {
                if p.drag_is_up && hangs[p.other as usize] {
                    hangs[p.other as usize] = false;
                    found.push(p.other);
                }
            }
        }
        // Every other brick: its distance (in contacts, up or down) from the
        // resting ones.
        let mut reach = vec![u32::MAX; n];
        let mut queue = std::collections::VecDeque::new();
        for l in 0..n {
            if !hangs[l] {
                reach[l] = 0;
                queue.push_back(l as u32);
            }
        }
        while let Some(g) = queue.pop_front() {
            for p in &cold[g as usize].points {
                if p.other != NONE && reach[p.other as usize] == u32::MAX {
                    reach[p.other as usize] = reach[g as usize] + 1;
                    queue.push_back(p.other);
                }
            }
        }
        // Whether brick `l` may pass load to `other` (`NONE`: the plate):
        // a resting brick to the plate or to resting bricks under it, any
        // other brick to bricks nearer the resting ones. Loads then flow
        // down among resting bricks and towards them from the others, so
        // they never come round to where they started.
        let carried_by = |l: usize, p: &ContactPoint| {
            if hangs[l] {
                p.other != NONE && reach[p.other as usize] < reach[l]
            } else {
                !p.drag_is_up && (p.other == NONE || !hangs[p.other as usize])
            }
        };
        // Presses: one stud's, joining the brick to one that carries it (or
        // the plate). The columns of two studs that join the same two
        // bricks are parallel; a pair is picked only by the brick further
        // from the plate along the load's flow, so never twice.
        let carriers: Vec<Support> = cold
            .iter()
            .enumerate()
            .map(|(l, c)| Support {
                points: c
                    .points
                    .iter()
                    .filter(|p| carried_by(l, p))
                    .copied()
                    .collect(),
                presses: c
                    .presses
                    .iter()
                    .find(|&&(_, _, (upper, lower))| {
                        let other = if upper == l as u32 { lower } else { upper };
                        if hangs[l] {
                            other != NONE && reach[other as usize] < reach[l]
                        } else {
                            upper == l as u32 && (lower == NONE || !hangs[lower as usize])
                        }
                    })
                    .map(|&(x, y, _)| (x, y)),
            })
            .collect();
        // Load order: a brick once every brick it carries is done.
        let mut waiting = vec![0usize; n];
        let mut next: Vec<Vec<u32>> = vec![Vec::new(); n];
        for (l, sup) in carriers.iter().enumerate() {
            for p in &sup.points {
                if p.other != NONE && !next[l].contains(&p.other) {
                    next[l].push(p.other);
                    waiting[p.other as usize] += 1;
                }
            }
        }
        let key = |l: u32| (self.bricks[l as usize].z, std::cmp::Reverse(l));
        let mut ready: std::collections::BinaryHeap<_> = (0..n as u32)
            .filter(|&l| waiting[l as usize] == 0)
            .map(|l| (key(l), l))
            .collect();
        // Carriers lie lower (among resting bricks) or nearer the resting
        // ones, so the flow has no cycle and every brick is reached.
        let mut order = Vec::with_capacity(n);
        while let Some((_, l)) = ready.pop() {
            order.push(l);
            for &o in &next[l as usize] {
                waiting[o as usize] -= 1;
                if waiting[o as usize] == 0 {
                    ready.push((key(o), o));
                }
            }
        }
        debug_assert_eq!(order.len(), n, "the load flows without a cycle");
        // Per brick: the downward point loads from the bricks it carries.
        let mut loads: Vec<Vec<(f64, f64, f64)>> = vec![Vec::new(); n];
        let units = self.lp.basis().to_vec();
        let mut basis = units.clone();
        let mut used: HashSet<u32> = HashSet::new();
        // Per brick whose max-drag column the crash makes basic: its row and
        // the drag that put it there (the largest wins).
        let mut max_at: Vec<Option<(u32, f64)>> = vec![None; n];
        for &l in &order {
            let br = &self.bricks[l as usize];
            let (cx, cy) = br.centre;
            let own = br.weight;
            let total: f64 = own + loads[l as usize].iter().map(|p| p.2).sum::<f64>();
            let (mut mx, mut my) = (cx * own, cy * own);
            for &(px, py, f) in &loads[l as usize] {
                mx += px * f;
                my += py * f;
            }
            let row0 = br.row0;
            let sup = &carriers[l as usize];
            let carried = if total.abs() > 1e-12 {
                sup.crash((mx / total, my / total), total)
            } else {
                None
            };
            // A column another brick's crash made basic (a contact both
            // bricks lean on) cannot be basic twice.
            let carried = carried.filter(|c| c.cols.iter().all(|j| !used.contains(j)));
            if let Some(c) = carried {
                used.extend(c.cols);
                basis[(row0 + FX) as usize] = c.presses.0;
                basis[(row0 + FY) as usize] = c.presses.1;
                for k in 0..3 {
                    basis[(row0 + FZ) as usize + k] = c.cols[k];
                    let p = sup.points[c.points[k]];
                    if p.other != NONE {
                        loads[p.other as usize].push((p.x, p.y, c.force[k]));
                    }
                }
                for (owner, row, drag) in c.drags {
                    let o = owner as usize;
                    match max_at[o] {
                        Some((_, d)) if d >= drag => {}
                        before => {
                            if let Some((r, _)) = before {
                                basis[r as usize] = units[r as usize];
                            }
                            basis[row as usize] = self.bricks[o].max_col;
                            max_at[o] = Some((row, drag));
                        }
                    }
                }
            } else {
                // Residuals carry the load: the sign of each balance's
                // remainder picks the residual column.
                let (mut tx, mut ty) = (0.0, 0.0);
                for &(px, py, f) in &loads[l as usize] {
                    tx += f * (py - cy);
                    ty -= f * (px - cx);
                }
                let rest = [0.0, 0.0, total, tx, ty];
                for (r, &v) in rest.iter().enumerate() {
                    let [up, down] = br.residual[r];
                    basis[row0 as usize + r] = if v < 0.0 { down } else { up };
                }
            }
        }
        self.lp.install_basis(&basis);
    }

    /// The physical start for a new brick: its weight carried by three of
    /// its supports (a triangle around its centre, forces non-negative) and
    /// its horizontal balance by two knob presses, in place of its five
    /// residual columns, in one block pivot. It keeps the duals at the scale
    /// of drags (a residual's cost would spread over the whole load path)
    /// and is often already optimal. Skipped when no triangle carries the
    /// brick or the load path below cannot take the weight.
    fn crash(&mut self, local: u32, weight: f64, support: &Support) {
        let br = &self.bricks[local as usize];
        if weight <= 0.0 {
            return;
        }
        let Some(c) = support.crash(br.centre, weight) else {
            return;
        };
        let row0 = br.row0;
        let mut entering = vec![c.presses.0, c.presses.1, c.cols[0], c.cols[1], c.cols[2]];
        let mut positions = vec![row0 + FX, row0 + FY, row0 + FZ, row0 + TX, row0 + TY];
        // A brick whose drags the crash uses needs its max-drag column basic
        // (at its largest drag's row); one that has it basic already keeps
        // it, and the dual simplex repairs the drag rows if need be.
        for &(owner, row, _) in &c.drags {
            let m = self.bricks[owner as usize].max_col;
            if !self.lp.is_basic(m as usize) {
                entering.push(m);
                positions.push(row);
            }
        }
        // The load path may end up outside its bounds (a support pulled
        // negative): the dual simplex repairs that.
        let made = self.lp.block_pivot(&entering, &positions, false);
        // Neither side feasible (on a tall column the new weight pulls
        // supports far below negative): the costs that make it dual
        // infeasible are shifted, so the dual simplex repairs the load path
        // from this near-optimal start, and put back before the primal
        // simplex finishes. Undone, the crash would leave the new weight to
        // its residuals, whose cost the primal simplex takes hundreds of
        // pivots to spread down the column. Primal feasible, the primal
        // simplex goes on from it.
        if made && self.lp.dual_infeasible() && self.lp.primal_infeasible() {
            let shifted = self.lp.shift_costs();
            self.shifted.extend(shifted);
        }
    }

    /// The model brick (local index) occupying cell `c`, if any.
    fn model_occupant(&self, asm: &Assembly, c: [u32; 3]) -> Option<u32> {
        let o = asm.occupant(c)?;
        let l = *self.local_of.get(o)?;
        (l != NONE).then_some(l)
    }

    /// The balance-row entries of a vertical unit force (`dir` = 1 up) at
    /// stud point `(px, py)` on local brick `lb`.
    fn vertical(&self, out: &mut Vec<(u32, f64)>, lb: u32, dir: f64, px: f64, py: f64) {
        let br = &self.bricks[lb as usize];
        let (lx, ly) = (px - br.centre.0, py - br.centre.1);
        let base = br.row0;
        out.push((base + FZ, dir));
        if ly != 0.0 {
            out.push((base + TX, dir * ly));
        }
        if lx != 0.0 {
            out.push((base + TY, -dir * lx));
        }
    }

    /// The knob connection of stud `(i, j)`: `upper` rests on `lower` (`None`:
    /// the base plate).
    fn add_stud(
        &mut self,
        upper: u32,
        lower: Option<u32>,
        i: u32,
        j: u32,
        mut support: Option<(&mut Support, bool)>,
    ) {
        let sc = self.scale;
        let four = self.bricks[upper as usize].four_point;
        let pts: &[(f64, f64)] = if four { &FOUR_POINTS } else { &THREE_POINTS };
        let mut n_col = Vec::with_capacity(6);
        let mut f_col = Vec::with_capacity(7);
        for &(dx, dy) in pts {
            let (px, py) = (i as f64 + dx, j as f64 + dy);
            // Support n pushes the upper brick up and the lower one down; the
            // drag f pulls the other way.
            n_col.clear();
            f_col.clear();
            self.vertical(&mut n_col, upper, 1.0, px, py);
            self.vertical(&mut f_col, upper, -1.0, px, py);
            if let Some(lo) = lower {
                self.vertical(&mut n_col, lo, -1.0, px, py);
                self.vertical(&mut f_col, lo, 1.0, px, py);
            }
            let nc = self.lp.add_col(0.0, 0.0, f64::INFINITY, &n_col) as u32;
            // drag − max drag + slack = 0.
            let m = self.bricks[upper as usize].max_col;
            let (row, _) = self.lp.add_row(0.0, 0.0, false, &[(m, -1.0)]);
            f_col.push((row as u32, 1.0));
            let fc = self.lp.add_col(sc.drag, 0.0, f64::INFINITY, &f_col) as u32;
            self.bricks[upper as usize].drags.push(fc);
            let bottom = ContactPoint {
                x: px,
                y: py,
                up: nc,
                down: fc,
                drag_is_up: false,
                drag_row: row as u32,
                owner: upper,
                other: lower.unwrap_or(NONE),
            };
            if let Some(cold) = self.cold.as_mut() {
                cold[upper as usize].points.push(bottom);
                if let Some(lo) = lower {
                    cold[lo as usize].points.push(bottom.seen_from_below());
                }
            }
            if let Some((s, from_below)) = support.as_mut() {
                s.points.push(if *from_below {
                    // The new brick is the lower one: the drag pulls it up.
                    bottom.seen_from_below()
                } else {
                    bottom
                });
            }
        }
        // Knob presses: one free variable per axis (positive: pushes the lower
        // brick towards +x / +y at its top face).
        let (ur, h) = (self.bricks[upper as usize].row0, sc.h);
        let mut px_col = vec![(ur + FX, -1.0), (ur + TY, h)];
        let mut py_col = vec![(ur + FY, -1.0), (ur + TX, -h)];
        if let Some(lo) = lower {
            let lr = self.bricks[lo as usize].row0;
            px_col.extend([(lr + FX, 1.0), (lr + TY, h)]);
            py_col.extend([(lr + FY, 1.0), (lr + TX, -h)]);
        }
        let pxc = self
            .lp
            .add_col(0.0, f64::NEG_INFINITY, f64::INFINITY, &px_col) as u32;
        let pyc = self
            .lp
            .add_col(0.0, f64::NEG_INFINITY, f64::INFINITY, &py_col) as u32;
        if let Some((s, _)) = support {
            s.presses.get_or_insert((pxc, pyc));
        }
        if let Some(cold) = self.cold.as_mut() {
            let pair = (upper, lower.unwrap_or(NONE));
            cold[upper as usize].presses.push((pxc, pyc, pair));
            if let Some(lo) = lower {
                cold[lo as usize].presses.push((pxc, pyc, pair));
            }
        }
    }

    /// The side contact between local bricks `a` (lower coordinate) and `o`
    /// (next to it along `axis`, 0 = x, 1 = y): compressive only.
    fn add_side(&mut self, a: u32, o: u32, axis: u32) {
        let h = self.scale.h;
        let (ar, or) = (self.bricks[a as usize].row0, self.bricks[o as usize].row0);
        let col = if axis == 0 {
            [(or + FX, 1.0), (or + TY, -h), (ar + FX, -1.0), (ar + TY, h)]
        } else {
            [(or + FY, 1.0), (or + TX, h), (ar + FY, -1.0), (ar + TX, -h)]
        };
        self.lp.add_col(0.0, 0.0, f64::INFINITY, &col);
    }
}

/// A point where a vertical force can act on a brick: on its underside (a
/// stud it rests on) or its top (a stud of a brick resting on it).
#[derive(Debug, Clone, Copy)]
struct ContactPoint {
    /// Where, in studs.
    x: f64,
    y: f64,
    /// The column that pushes the brick up (a support below it, or the drag
    /// of the brick above), and the one that pushes it down.
    up: u32,
    down: u32,
    /// Whether the drag is `up` (a top point) or `down` (a bottom point).
    drag_is_up: bool,
    /// The drag's row `drag ≤ max drag` (its slack is basic at the row's own
    /// position until a pivot moves it) and the brick whose drag it is.
    drag_row: u32,
    owner: u32,
    /// The brick on the other side (local index; `NONE`: the plate).
    other: u32,
}

impl ContactPoint {
    /// The same contact as a point on top of the lower brick (whose drag
    /// pulls it up), for a point made as one under the upper brick.
    fn seen_from_below(&self) -> ContactPoint {
        ContactPoint {
            up: self.down,
            down: self.up,
            drag_is_up: true,
            other: self.owner,
            ..*self
        }
    }
}

/// A brick's contact points and the knob presses of every stud it shares
/// with the plate or another brick, for the whole structure's crash.
#[derive(Debug, Clone, Default)]
struct ColdSupport {
    points: Vec<ContactPoint>,
    /// The x and y press columns of a stud and the bricks it joins (upper,
    /// lower or `NONE` for the plate).
    presses: Vec<(u32, u32, (u32, u32))>,
}

/// A new brick's contact points and the knob presses of one of its studs,
/// for the crash.
#[derive(Debug, Clone, Default)]
struct Support {
    points: Vec<ContactPoint>,
    presses: Option<(u32, u32)>,
}

/// A brick's physical start (see [`Support::crash`]).
#[derive(Debug, Clone)]
struct Crash {
    presses: (u32, u32),
    /// Indices into the support's points.
    points: [usize; 3],
    /// The column per point.
    cols: [u32; 3],
    /// Upward force on the brick per point.
    force: [f64; 3],
    /// Per brick whose drags the crash uses: that brick, its largest drag's
    /// row and that drag.
    drags: Vec<(u32, u32, f64)>,
}

impl Support {
    /// The crash of a brick carrying a vertical load `total` at `cop`
    /// (studs): two presses, and at three contact points the column that
    /// gives the force the point must carry (a support or a pull), with the
    /// largest drag's row per brick whose drags it uses. `None` without
    /// three points or for a load that is a pure couple.
    fn crash(&self, cop: (f64, f64), total: f64) -> Option<Crash> {
        let (px, py) = self.presses?;
        if total == 0.0 || self.points.len() < 3 {
            return None;
        }
        let xy: Vec<(f64, f64)> = self.points.iter().map(|p| (p.x, p.y)).collect();
        let (tri, w) = best_triangle(&xy, cop)?;
        let mut cols = [0u32; 3];
        let mut force = [0.0; 3];
        let mut drags: Vec<(u32, u32, f64)> = Vec::new();
        for k in 0..3 {
            let p = &self.points[tri[k]];
            let t = w[k] * total;
            force[k] = t;
            let (col, is_drag) = if t >= 0.0 {
                (p.up, p.drag_is_up)
            } else {
                (p.down, !p.drag_is_up)
            };
            cols[k] = col;
            if is_drag {
                match drags.iter_mut().find(|d| d.0 == p.owner) {
                    Some(d) if t.abs() > d.2 => *d = (p.owner, p.drag_row, t.abs()),
                    Some(_) => {}
                    None => drags.push((p.owner, p.drag_row, t.abs())),
                }
            }
        }
        Some(Crash {
            presses: (px, py),
            points: tri,
            cols,
            force,
            drags,
        })
    }
}

/// Three contact points, among those furthest out in eight directions,
/// whose vertical forces balance a load at `cop`: the triangle that needs the
/// smallest largest pull (0 when `cop` lies inside: supports alone), then the
/// largest smallest share; with each point's share of the load (barycentric
/// weights, summing to 1). `None` when the points are collinear.
fn best_triangle(points: &[(f64, f64)], cop: (f64, f64)) -> Option<([usize; 3], [f64; 3])> {
    let mut ext: Vec<usize> = Vec::with_capacity(8);
    for k in 0..8 {
        let a = k as f64 * std::f64::consts::FRAC_PI_4;
        let (dx, dy) = (a.cos(), a.sin());
        let best = (0..points.len()).max_by(|&i, &j| {
            let si = (points[i].0 - cop.0) * dx + (points[i].1 - cop.1) * dy;
            let sj = (points[j].0 - cop.0) * dx + (points[j].1 - cop.1) * dy;
            si.total_cmp(&sj).then(j.cmp(&i))
        })?;
        if !ext.contains(&best) {
            ext.push(best);
        }
    }
    // (largest pull, −smallest share): smaller is better.
    type Candidate = ((f64, f64), [usize; 3], [f64; 3]);
    let mut best: Option<Candidate> = None;
    for a in 0..ext.len() {
        for b in a + 1..ext.len() {
            for c in b + 1..ext.len() {
                let t = [ext[a], ext[b], ext[c]];
                let p = |i: usize| (points[t[i]].0 - cop.0, points[t[i]].1 - cop.1);
                let (p0, p1, p2) = (p(0), p(1), p(2));
                // Barycentric weights of the load point (the origin).
                let det = (p1.0 - p0.0) * (p2.1 - p0.1) - (p2.0 - p0.0) * (p1.1 - p0.1);
                if det.abs() < 1e-9 {
                    continue;
                }
                let w1 = ((-p0.0) * (p2.1 - p0.1) - (p2.0 - p0.0) * (-p0.1)) / det;
                let w2 = ((p1.0 - p0.0) * (-p0.1) - (-p0.0) * (p1.1 - p0.1)) / det;
                let w0 = 1.0 - w1 - w2;
                let w = [w0, w1, w2];
                let low = w0.min(w1).min(w2);
                let key = ((-low).max(0.0), -low);
                if best.is_none_or(|b| key < b.0) {
                    best = Some((key, t, w));
                }
            }
        }
    }
    best.map(|b| (b.1, b.2))
}

/// A brick's score and why it fails, from the LP's values.
type Scored = (f64, Option<Failure>);

/// The interrupt stopped an optimisation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Cut;

impl ForceModel {
    /// Materialises what is pending, optimises, and analyses the component
    /// of assembly brick `b` (which must be pushed).
    pub fn analyse_around(&mut self, asm: &Assembly, b: usize) -> Analysis {
        let before = self.lp_solves;
        let ok = self.settle(asm, true);
        let local = self.local_of[b];
        let comp = self.component(asm, local);
        let mut out = Analysis::empty();
        self.analyse_into(&comp, ok, &mut out);
        out.lp_solves = (self.lp_solves - before) as usize;
        finish(out)
    }

    /// Materialises everything pending (optimising once, at the end) and
    /// analyses every component.
    pub fn analyse_all(&mut self, asm: &Assembly) -> Analysis {
        let before = self.lp_solves;
        let ok = self.settle(asm, false);
        let mut seen = vec![false; self.bricks.len()];
        let mut out = Analysis::empty();
        for l in 0..self.bricks.len() {
            if seen[l] {
                continue;
            }
            let comp = self.component(asm, l as u32);
            for &c in &comp {
                seen[c as usize] = true;
            }
            self.analyse_into(&comp, ok, &mut out);
        }
        out.lp_solves = (self.lp_solves - before) as usize;
        finish(out)
    }

    /// Appends the analysis of one component (local indices) to `out`.
    fn analyse_into(&mut self, comp: &[u32], ok: Settled, out: &mut Analysis) {
        let unsolved = |m: &Self, out: &mut Analysis, why: Failure| {
            out.converged = false;
            for &l in comp {
                out.bricks.push(m.bricks[l as usize].asm as usize);
                out.scores.push(1.0);
                out.failures.push(Some(why));
            }
        };
        match ok {
            Settled::Optimal => {}
            Settled::NotConverged => return unsolved(self, out, Failure::NotConverged),
            Settled::Interrupted => return unsolved(self, out, Failure::TimeLimit),
        }
        let mut scored = self.scores(comp);
        let worst = |s: &[Scored]| s.iter().map(|s| s.0).fold(0.0, f64::max);
        let on_plate = comp.iter().any(|&l| self.bricks[l as usize].on_base);
        if worst(&scored) > TIE_THRESHOLD && on_plate {
            match self.ties(comp) {
                Ok(Some(tied)) if worst(&tied) <= TIE_THRESHOLD => {
                    scored = tied;
                    out.ties_broken = true;
                }
                Ok(_) => {}
                // No verdict: the optimum fails, but a tie might pass.
                Err(Cut) => return unsolved(self, out, Failure::TimeLimit),
            }
        }
        for (&l, (s, f)) in comp.iter().zip(scored) {
            out.bricks.push(self.bricks[l as usize].asm as usize);
            out.scores.push(s);
            out.failures.push(f);
        }
    }

    /// The component of local brick `l` (local indices).
    fn component(&self, asm: &Assembly, l: u32) -> Vec<u32> {
        let mut seen = vec![false; self.bricks.len()];
        let mut comp = vec![l];
        seen[l as usize] = true;
        let mut stack = vec![l];
        while let Some(c) = stack.pop() {
            for &o in asm.contacts(self.bricks[c as usize].asm as usize) {
                let Some(&lo) = self.local_of.get(o as usize) else {
                    continue;
                };
                if lo != NONE && !seen[lo as usize] {
                    seen[lo as usize] = true;
                    comp.push(lo);
                    stack.push(lo);
                }
            }
        }
        comp
    }

    /// Scores of `comp`'s bricks at the LP's current point.
    fn scores(&self, comp: &[u32]) -> Vec<Scored> {
        let k = &self.k;
        comp.iter()
            .map(|&l| {
                let br = &self.bricks[l as usize];
                let mut worst = (0.0, 0usize);
                for (r, &[up, down]) in br.residual.iter().enumerate() {
                    let v = (self.lp.x(up as usize) - self.lp.x(down as usize)).abs();
                    if v > worst.0 {
                        worst = (v, r);
                    }
                }
                let drag = br
                    .drags
                    .iter()
                    .map(|&c| self.lp.x(c as usize))
                    .fold(0.0, f64::max);
                if worst.0 > RESIDUAL_TOLERANCE {
                    let unit = if worst.1 < 3 {
                        k.capacity_n
                    } else {
                        k.capacity_n * k.stud_pitch_m
                    };
                    let f = Failure::Unbalanced {
                        residual: worst.0 * unit,
                        equation: EQUATIONS[worst.1],
                    };
                    (1.0, Some(f))
                } else if drag >= 1.0 - CAPACITY_TOLERANCE {
                    let f = Failure::DragAtCapacity {
                        drag_n: drag * k.capacity_n,
                    };
                    (1.0, Some(f))
                } else {
                    let s = drag.max(0.0);
                    let f = (s > TIE_THRESHOLD).then_some(Failure::DragAtCapacity {
                        drag_n: s * k.capacity_n,
                    });
                    (s, f)
                }
            })
            .collect()
    }

    /// The ties rule: over the optimal face of `comp`'s LP, the distribution
    /// with the least residual and then the smallest largest drag; `None`
    /// when no optimal distribution is balanced. The LP is left as it was.
    ///
    /// The optimal face is exactly the feasible set with every column whose
    /// reduced cost is positive at the optimum held at its bound
    /// (complementary slackness with the optimal duals), so no tolerance on
    /// the objective is involved.
    fn ties(&mut self, comp: &[u32]) -> Result<Option<Vec<Scored>>, Cut> {
        let mark = self.lp.mark();
        let mut rows: Vec<u32> = Vec::new();
        let mut cols: Vec<u32> = Vec::new();
        for &l in comp {
            let br = &self.bricks[l as usize];
            rows.extend(br.rows.0..br.rows.1);
            cols.extend(br.cols.0..br.cols.1);
        }
        // The face.
        for &j in &cols {
            let j = j as usize;
            if !self.lp.is_basic(j) && self.lp.d(j) > super::simplex::DUAL_TOL {
                let v = self.lp.x(j);
                self.lp.set_bounds(j, v, v);
            }
        }
        for &j in &cols {
            self.lp.set_cost(j as usize, 0.0);
        }
        let residual_cols: Vec<u32> = comp
            .iter()
            .flat_map(|&l| self.bricks[l as usize].residual.into_iter().flatten())
            .collect();
        let scored = self.scores(comp);
        let unbalanced = scored
            .iter()
            .any(|s| matches!(s.1, Some(Failure::Unbalanced { .. })));
        let result = 'phases: {
            if unbalanced {
                // Phase A: the least residual on the face.
                for &j in &residual_cols {
                    self.lp.set_cost(j as usize, 1.0);
                }
                self.lp.reprice(&rows, &cols);
                match self.optimize() {
                    Settled::Optimal => {}
                    Settled::NotConverged => break 'phases Ok(None),
                    Settled::Interrupted => break 'phases Err(Cut),
                }
                let scored = self.scores(comp);
                if scored
                    .iter()
                    .any(|s| matches!(s.1, Some(Failure::Unbalanced { .. })))
                {
                    break 'phases Ok(None);
                }
                for &j in &residual_cols {
                    self.lp.set_cost(j as usize, 0.0);
                    self.lp.set_bounds(j as usize, 0.0, 0.0);
                }
            }
            // Phase B: the smallest largest drag, τ = max drag − T0.
            let t0 = comp
                .iter()
                .map(|&l| self.lp.x(self.bricks[l as usize].max_col as usize))
                .fold(0.0, f64::max);
            let tau = self.lp.add_col(1.0, f64::NEG_INFINITY, f64::INFINITY, &[]) as u32;
            cols.push(tau);
            for &l in comp {
                let br = &self.bricks[l as usize];
                if br.drags.is_empty() {
                    continue;
                }
                let m = br.max_col;
                let (row, [slack, _]) = self.lp.add_row(t0, 0.0, false, &[(m, 1.0), (tau, -1.0)]);
                rows.push(row as u32);
                cols.push(slack);
            }
            self.lp.reprice(&rows, &cols);
            match self.optimize() {
                Settled::Optimal => Ok(Some(self.scores(comp))),
                Settled::NotConverged => Ok(None),
                Settled::Interrupted => Err(Cut),
            }
        };
        self.lp.undo(mark);
        self.optimal = true;
        result
    }
}

/// Sorts an analysis by assembly index.
fn finish(mut a: Analysis) -> Analysis {
    let mut rows: Vec<(usize, f64, Option<Failure>)> = a
        .bricks
        .iter()
        .zip(&a.scores)
        .zip(&a.failures)
        .map(|((&b, &s), &f)| (b, s, f))
        .collect();
    rows.sort_unstable_by_key(|r| r.0);
    a.bricks = rows.iter().map(|r| r.0).collect();
    a.scores = rows.iter().map(|r| r.1).collect();
    a.failures = rows.iter().map(|r| r.2).collect();
    a
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::brick::Library;
    use crate::grid::Dims;
    use crate::placement::Placement;
    use crate::stability::Analyzer;

    fn stack(lib: &Library, spec: &[(u32, u32, u32, u32, u8)]) -> Assembly {
        let mut asm = Assembly::new(Dims::new(16, 16, 8).unwrap());
        for &(id, x, y, z, ori) in spec {
            let k = lib.index_of(id).unwrap();
            asm.place(lib, Placement::new(lib, k, x, y, z, ori))
                .unwrap();
        }
        asm
    }

    #[test]
    fn maintained_values_match_a_fresh_computation() {
        let lib = Library::standard();
        // A 2x4 on the plate, one on top, a cantilevered 1x4, a 1x1 on top.
        let asm = stack(
            &lib,
            &[
                (2, 2, 2, 0, 0),
                (2, 2, 2, 1, 1),
                (5, 3, 2, 2, 0),
                (10, 6, 2, 3, 0),
                (3, 8, 8, 0, 0),
                (4, 0, 12, 0, 1),
                (3, 14, 0, 0, 0),
            ],
        );
        let mut m = ForceModel::new(Constants::default(), true);
        for b in 0..asm.len() {
            m.push(b);
            let a = m.analyse_around(&asm, b);
            let (dx, dy, dd) = m.lp.drift();
            eprintln!(
                "brick {b}: pivots {} drift x {dx:.2e} y {dy:.2e} d {dd:.2e} max {:.4}",
                m.pivots(),
                a.max_score()
            );
            assert!(
                dx < 1e-9 && dy < 1e-6 && dd < 1e-6,
                "brick {b}: {dx} {dy} {dd}"
            );
        }
    }

    #[test]
    fn an_interrupted_analysis_gives_no_verdict_and_the_model_recovers() {
        let lib = Library::standard();
        // A cantilever that fails, then bricks that hold it down.
        let asm = stack(
            &lib,
            &[
                (2, 2, 2, 0, 0),
                (5, 3, 2, 1, 0),
                (2, 2, 2, 2, 1),
                (10, 6, 2, 2, 0),
                (2, 4, 2, 3, 0),
            ],
        );
        let cold = |n: usize| {
            let mut part = asm.clone();
            while part.len() > n {
                part.pop();
            }
            Analyzer::new().analyse(&part)
        };
        let mut m = ForceModel::new(Constants::default(), true);
        for b in 0..asm.len() {
            m.push(b);
            // Every other step is cut short first, then asked again.
            if b % 2 == 1 {
                m.set_interrupt(Interrupt::when(|| true));
                let cut = m.analyse_around(&asm, b);
                assert!(cut.interrupted(), "brick {b}: {cut:?}");
                assert!(!cut.passes());
                m.set_interrupt(Interrupt::never());
            }
            let a = m.analyse_around(&asm, b);
            let c = cold(b + 1);
            assert!(!a.interrupted());
            assert_eq!(a.passes(), c.passes(), "brick {b}");
            assert!(
                (a.max_score() - c.max_score()).abs() < 1e-6,
                "brick {b}: {} vs cold {}",
                a.max_score(),
                c.max_score()
            );
        }
        // A cold analysis cut short names the time limit for its bricks.
        let cut = Analyzer::new()
            .interrupted_by(Interrupt::when(|| true))
            .analyse(&asm);
        assert!(cut.interrupted() && !cut.passes(), "{cut:?}");
        assert_eq!(cut.failure_of(0), Some(Failure::TimeLimit));
    }
}
