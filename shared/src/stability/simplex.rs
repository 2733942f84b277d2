//! A bounded primal simplex over an LP that grows and shrinks, warm-started
//! from the basis it was left at, and undoable to any mark.
//!
//! The LP is `min cᵀx  s.t.  A x = b,  l ≤ x ≤ u`. Every row owns one or
//! two *unit* columns (a column with a single entry, ±1, in that row: the
//! residual pair of a balance row, the slack of an inequality), so a row is
//! always added together with a basic column that keeps the basis feasible
//! and block triangular (see [`super::lu`]), and the all-unit basis is a
//! feasible start for any LP ([`Simplex::reset_to_units`], the cold start).
//!
//! Pricing is Devex's (Forrest and Goldfarb's approximate steepest edge,
//! its reference framework the nonbasic set at the start of each
//! optimisation) over a list of candidate columns that is kept up to date as
//! reduced costs change, so a warm start only looks at the columns a change
//! touched; the dual simplex picks its leaving row by the dual Devex
//! weights in the same way; the ratio test is Harris's two-pass test; a run of
//! degenerate pivots switches to Bland's rule until the objective moves.
//!
//! Every change to the solution, the basis, a bound or a cost is journaled,
//! so [`Simplex::undo`] restores a [`Mark`] exactly (and truncates the rows
//! and columns added since).

use super::lu::{Factor, FactorMark, SparseVec, MAX_BLOCK, NONE};
use super::Interrupt;

/// A column's (row, value) entries: most columns of the force model have at
/// most six (a knob press acts on Fz, τx and τy of two bricks), so they live
/// inline and a cold model of thousands of columns allocates none of them.
type ColEntries = smallvec::SmallVec<[(u32, f64); 6]>;

/// Primal feasibility tolerance (the values are forces in units of the knob
/// capacity and torques in capacity · studs).
pub(crate) const PRIMAL_TOL: f64 = 1e-9;
/// Dual feasibility (optimality) tolerance.
pub(crate) const DUAL_TOL: f64 = 1e-9;
/// Smallest `|α|` accepted as a pivot.
const PIVOT_TOL: f64 = 1e-9;
/// A reduced cost this small counts as zero for a local dual pivot (which
/// moves no dual, so it must not hide a real one).
const LOCAL_DUAL_ZERO: f64 = 1e-12;
/// Etas before a refactorisation.
const REFACTOR_ETAS: usize = 100;
/// A Devex weight past this starts a fresh reference framework (the
/// weights only approximate steepest edge while they stay moderate).
const DEVEX_RESET: f64 = 1e4;
/// Replaced factors kept for undo (see `Simplex::saved`).
const SAVED_FACTORS: usize = 2;
/// Degenerate pivots in a row before Bland's rule takes over.
const STALL: usize = 200;

/// How an optimisation ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Status {
    Optimal,
    IterationLimit,
    /// The factorisation failed or the LP looked unbounded (numerical trouble).
    Numerical,
    /// The interrupt asked to stop (the basis is left as it was, feasible
    /// for the phase that ran).
    Interrupted,
}

/// Pivots between two questions to the interrupt (a few hundred
/// microseconds on the largest LPs, so a time limit holds to well within a
/// second, while a clock read per pivot would cost more than small pivots).
const INTERRUPT_EVERY: usize = 16;

#[derive(Debug, Clone, Copy)]
enum Op {
    X(u32, f64),
    D(u32, f64),
    Y(u32, f64),
    Basis { pos: u32, old: u32 },
    Lb(u32, f64),
    Ub(u32, f64),
    Cost(u32, f64),
}

/// A point to undo to.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Mark {
    journal: usize,
    rows: usize,
    cols: usize,
    factor: FactorMark,
    optimal: bool,
}

/// Devex reference weights (Forrest and Goldfarb) over columns, for the
/// primal pricing, or over basis positions, for the dual: weight `i` counts
/// while its stamp is the current epoch, else it is 1, so a fresh framework
/// is one epoch step, not a pass over every weight.
#[derive(Debug, Clone, Default)]
struct Devex {
    w: Vec<f64>,
    stamp: Vec<u32>,
    epoch: u32,
}

impl Devex {
    #[inline]
    fn weight(&self, i: usize) -> f64 {
        if self.stamp.get(i) == Some(&self.epoch) {
            self.w[i]
        } else {
            1.0
        }
    }

    fn set(&mut self, i: usize, w: f64) {
        if self.w.len() <= i {
            self.w.resize(i + 1, 1.0);
            self.stamp.resize(i + 1, u32::MAX);
        }
        self.w[i] = w;
        self.stamp[i] = self.epoch;
    }

    /// A fresh framework: every weight back to 1.
    fn reset(&mut self) {
        self.epoch = self.epoch.wrapping_add(1);
        if self.epoch == u32::MAX {
            self.stamp.fill(u32::MAX);
            self.epoch = 0;
        }
    }

    fn truncate(&mut self, n: usize) {
        self.w.truncate(n);
        self.stamp.truncate(n);
    }

    /// The update after a pivot on `pivot` whose row (primal: over columns)
    /// or column (dual: over positions) is `idx`/`val`: every entry `i`
    /// but `from` and those `skip` names grows to its share of `from`'s
    /// weight, and `to` gets `from`'s through the pivot. Primal: `from` the
    /// entering column, `to` the leaving one, basic columns skipped; dual:
    /// both the pivot's position.
    fn update(
        &mut self,
        idx: &[u32],
        val: &[f64],
        skip: impl Fn(usize) -> bool,
        from: usize,
        to: usize,
        pivot: f64,
    ) {
        let wf = self.weight(from);
        let mut largest = 0.0f64;
        for &i in idx {
            let i = i as usize;
            if i == from || skip(i) {
                continue;
            }
            let ratio = val[i] / pivot;
            let w = ratio * ratio * wf;
            if w > self.weight(i) {
                self.set(i, w);
                largest = largest.max(w);
            }
        }
        let wt = (wf / (pivot * pivot)).max(1.0);
        self.set(to, wt);
        if largest.max(wt) > DEVEX_RESET {
            self.reset();
        }
    }
}

/// The LP and its simplex state.
#[derive(Debug, Clone, Default)]
pub(crate) struct Simplex {
    cols: Vec<ColEntries>,
    rows: Vec<Vec<(u32, f64)>>,
    cost: Vec<f64>,
    lb: Vec<f64>,
    ub: Vec<f64>,
    rhs: Vec<f64>,
    /// Per row: its unit columns with entry +1 and −1 (`NONE` if absent).
    unit: Vec<[u32; 2]>,
    basis: Vec<u32>,
    pos_of: Vec<u32>,
    x: Vec<f64>,
    y: Vec<f64>,
    d: Vec<f64>,
    factor: Factor,
    /// Factors a refactorisation replaced while they were valid, oldest
    /// first (at most [`SAVED_FACTORS`]): an undo to a mark of one of their
    /// epochs takes it back instead of factorising the restored basis again
    /// (a search's speculative pushes refactorise every hundred pivots, and
    /// each pop back across that would otherwise refactorise too).
    saved: Vec<Factor>,
    epoch: u64,
    needs_refactor: bool,
    cand: Vec<u32>,
    in_cand: Vec<bool>,
    /// Whether every attractive column is in `cand`.
    cand_complete: bool,
    journal: Vec<Op>,
    journaling: bool,
    /// The journal's segment: a new one starts at every mark and undo, and
    /// a value is journaled only at its first write in a segment (the value
    /// the segment started with is all an undo needs).
    segment: u32,
    /// Per column (x, d) and row (y): the segment of its last journal entry.
    stamp_x: Vec<u32>,
    stamp_d: Vec<u32>,
    stamp_y: Vec<u32>,
    w_rows: SparseVec,
    w_pos: SparseVec,
    alpha: SparseVec,
    rho: SparseVec,
    prow: SparseVec,
    /// Work vectors of a block pivot.
    block: Vec<SparseVec>,
    /// Positions whose basic value may be outside its bounds.
    infeasible: Vec<u32>,
    in_infeasible: Vec<bool>,
    /// Devex reference weights of the primal pricing, per column (every
    /// optimisation starts a fresh framework, its nonbasic set).
    devex: Devex,
    /// The dual simplex's, per basis position (a fresh framework each dual
    /// optimisation).
    dual_devex: Devex,
    /// Pivots made.
    pub pivots: u64,

    /// Factorisations made.
    pub refactors: u64,
}

impl Simplex {
    /// An empty LP; every change is journaled (see [`Simplex::forget`]).
    pub fn new() -> Self {
        Simplex {
            journaling: true,
            cand_complete: true,
            ..Simplex::default()
        }
    }

    /// Rows.
    pub fn n_rows(&self) -> usize {
        self.rows.len()
    }

    /// Columns.
    pub fn n_cols(&self) -> usize {
        self.cols.len()
    }

    /// Value of column `j`.
    #[inline]
    pub fn x(&self, j: usize) -> f64 {
        self.x[j]
    }

    /// Reduced cost of column `j`.
    #[inline]
    pub fn d(&self, j: usize) -> f64 {
        self.d[j]
    }

    /// Whether column `j` is basic.
    pub fn is_basic(&self, j: usize) -> bool {
        self.pos_of[j] != NONE
    }

    /// The objective `cᵀx`.
    pub fn objective(&self) -> f64 {
        self.cost.iter().zip(&self.x).map(|(c, x)| c * x).sum()
    }

    /// The most negative reduced cost in a direction the column may move
    /// (0 when the basis is dual feasible; for tests).
    #[cfg(test)]
    pub fn worst_reduced_cost(&self) -> f64 {
        let mut worst: f64 = 0.0;
        for j in 0..self.cols.len() {
            if self.pos_of[j] != NONE || self.lb[j] == self.ub[j] {
                continue;
            }
            let d = self.d[j];
            if self.x[j] < self.ub[j] {
                worst = worst.min(d);
            }
            if self.x[j] > self.lb[j] {
                worst = worst.min(-d);
            }
        }
        worst
    }

    /// The largest violation of `A x = b` and of the bounds (for tests).
    #[cfg(test)]
    pub fn infeasibility(&self) -> f64 {
        let mut worst: f64 = 0.0;
        for (i, row) in self.rows.iter().enumerate() {
            let ax: f64 = row.iter().map(|&(j, v)| v * self.x[j as usize]).sum();
            worst = worst.max((ax - self.rhs[i]).abs());
        }
        for j in 0..self.cols.len() {
            worst = worst
                .max(self.lb[j] - self.x[j])
                .max(self.x[j] - self.ub[j]);
        }
        worst
    }

    /// The largest disagreement of the maintained basic values, duals and
    /// reduced costs with a fresh computation from the basis (for tests).
    #[cfg(test)]
    pub fn drift(&mut self) -> (f64, f64, f64) {
        let (x, y, d) = (self.x.clone(), self.y.clone(), self.d.clone());
        let journal = self.journal.len();
        if self.needs_refactor {
            self.refactor();
        }
        self.recompute();
        // Relative to each vector's largest entry.
        let rel = |a: &[f64], b: &[f64]| {
            let scale = 1.0 + b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            a.iter()
                .zip(b)
                .map(|(u, v)| (u - v).abs())
                .fold(0.0, f64::max)
                / scale
        };
        let (dx, dy, dd) = (rel(&x, &self.x), rel(&y, &self.y), rel(&d, &self.d));
        // Put the maintained values back and drop what recompute journaled.
        self.journal.truncate(journal);
        self.x = x;
        self.y = y;
        self.d = d;
        self.next_segment();
        self.rescan();
        (dx, dy, dd)
    }

    // ----- journaled writes -----

    #[inline]
    fn set_x(&mut self, j: usize, v: f64) {
        if self.journaling && self.stamp_x[j] != self.segment {
            self.stamp_x[j] = self.segment;
            self.journal.push(Op::X(j as u32, self.x[j]));
        }
        self.x[j] = v;
    }

    #[inline]
    fn set_d(&mut self, j: usize, v: f64) {
        if self.journaling && self.stamp_d[j] != self.segment {
            self.stamp_d[j] = self.segment;
            self.journal.push(Op::D(j as u32, self.d[j]));
        }
        self.d[j] = v;
    }

    #[inline]
    fn set_y(&mut self, i: usize, v: f64) {
        if self.journaling && self.stamp_y[i] != self.segment {
            self.stamp_y[i] = self.segment;
            self.journal.push(Op::Y(i as u32, self.y[i]));
        }
        self.y[i] = v;
    }

    /// Starts a new journal segment.
    fn next_segment(&mut self) {
        self.segment = self.segment.wrapping_add(1);
        if self.segment == u32::MAX {
            // After four billion segments: no stamp may match a new one.
            for s in self
                .stamp_x
                .iter_mut()
                .chain(&mut self.stamp_d)
                .chain(&mut self.stamp_y)
            {
                *s = u32::MAX;
            }
            self.segment = 0;
        }
    }

    fn set_basis(&mut self, pos: usize, col: usize) {
        let old = self.basis[pos];
        if self.journaling {
            self.journal.push(Op::Basis {
                pos: pos as u32,
                old,
            });
        }
        if old != NONE {
            self.pos_of[old as usize] = NONE;
        }
        self.basis[pos] = col as u32;
        self.pos_of[col] = pos as u32;
    }

    /// Sets the bounds of column `j` (journaled). A nonbasic column moves to
    /// a bound it now violates, and the basic values follow.
    pub fn set_bounds(&mut self, j: usize, lb: f64, ub: f64) {
        if self.journaling {
            self.journal.push(Op::Lb(j as u32, self.lb[j]));
            self.journal.push(Op::Ub(j as u32, self.ub[j]));
        }
        self.lb[j] = lb;
        self.ub[j] = ub;
        if !self.is_basic(j) {
            let v = self.x[j];
            let to = v.clamp(lb, ub);
            if to != v {
                self.shift_nonbasic(j, to - v);
            }
        }
        self.touch(j);
    }

    /// Sets the cost of column `j` (journaled); call [`Simplex::reprice`] after.
    pub fn set_cost(&mut self, j: usize, c: f64) {
        if self.journaling {
            self.journal.push(Op::Cost(j as u32, self.cost[j]));
        }
        self.cost[j] = c;
    }

    /// Cost shifting: gives every nonbasic column whose reduced cost has the
    /// wrong sign a cost that makes it 0 (journaled), so the basis is dual
    /// feasible for the shifted costs and the dual simplex can repair a
    /// primal infeasible start that is dual infeasible too. Returns the
    /// original costs for [`Simplex::restore_costs`].
    pub fn shift_costs(&mut self) -> Vec<(u32, f64)> {
        if !self.cand_complete {
            self.rescan();
        }
        let mut shifted = Vec::new();
        for k in 0..self.cand.len() {
            let j = self.cand[k] as usize;
            if self.attractive(j).is_some() {
                shifted.push((j as u32, self.cost[j]));
                self.set_cost(j, self.cost[j] - self.d[j]);
                self.set_d(j, 0.0);
            }
        }
        shifted
    }

    /// Puts back the costs [`Simplex::shift_costs`] changed, with the duals
    /// and reduced costs they change (every dual when one of the columns
    /// has become basic).
    pub fn restore_costs(&mut self, shifted: &[(u32, f64)]) {
        if shifted.is_empty() {
            return;
        }
        let mut basic = false;
        for &(j, c) in shifted {
            let j = j as usize;
            let change = c - self.cost[j];
            self.set_cost(j, c);
            if self.is_basic(j) {
                basic = true;
            } else {
                self.set_d(j, self.d[j] + change);
                self.touch(j);
            }
        }
        if !basic || (self.needs_refactor && !self.refactor()) {
            return;
        }
        self.reprice_all();
    }

    /// Moves nonbasic column `j` by `delta`; the basic values follow.
    fn shift_nonbasic(&mut self, j: usize, delta: f64) {
        self.load_col(j);
        self.solve_alpha();
        let xj = self.x[j] + delta;
        self.set_x(j, xj);
        let idx = std::mem::take(&mut self.alpha.idx);
        for &p in &idx {
            let a = self.alpha.val[p as usize];
            let b = self.basis[p as usize] as usize;
            let v = self.x[b] - a * delta;
            self.set_x(b, v);
        }
        self.alpha.idx = idx;
        self.alpha.clear();
    }

    // ----- structure -----

    fn grow_cols(&mut self) {
        let n = self.cols.len();
        self.prow.resize(n);
        self.in_cand.resize(n, false);
    }

    fn grow_rows(&mut self) {
        let m = self.rows.len();
        self.w_rows.resize(m);
        self.w_pos.resize(m);
        self.alpha.resize(m);
        self.rho.resize(m);
    }

    fn push_col(&mut self, cost: f64, lb: f64, ub: f64) -> usize {
        let j = self.cols.len();
        self.cols.push(ColEntries::new());
        self.cost.push(cost);
        self.lb.push(lb);
        self.ub.push(ub);
        self.x.push(0.0);
        self.d.push(cost);
        self.stamp_x.push(u32::MAX);
        self.stamp_d.push(u32::MAX);
        self.pos_of.push(NONE);
        self.grow_cols();
        j
    }

    /// Adds a row `Σ entries + (unit) = rhs` with a unit column of entry +1
    /// (and, with `both_signs`, one of entry −1), each of cost `unit_cost`
    /// and bounds `[0, ∞)`; `entries` are existing columns. The unit column
    /// whose value is non-negative becomes basic. Returns the row and its
    /// unit columns (+1, −1 or `NONE`).
    pub fn add_row(
        &mut self,
        rhs: f64,
        unit_cost: f64,
        both_signs: bool,
        entries: &[(u32, f64)],
    ) -> (usize, [u32; 2]) {
        if self.needs_refactor {
            // The C block and the dual update below need the current factor.
            self.refactor();
        }
        let i = self.rows.len();
        // Room for the entries, the units and a few columns added later.
        self.rows.push(Vec::with_capacity(entries.len() + 6));
        self.rhs.push(rhs);
        self.y.push(0.0);
        self.stamp_y.push(u32::MAX);
        self.basis.push(NONE);
        self.grow_rows();
        for &(j, v) in entries {
            self.rows[i].push((j, v));
            self.cols[j as usize].push((i as u32, v));
        }
        let up = self.push_col(unit_cost, 0.0, f64::INFINITY);
        self.cols[up].push((i as u32, 1.0));
        self.rows[i].push((up as u32, 1.0));
        let down = if both_signs {
            let c = self.push_col(unit_cost, 0.0, f64::INFINITY);
            self.cols[c].push((i as u32, -1.0));
            self.rows[i].push((c as u32, -1.0));
            c as u32
        } else {
            NONE
        };
        self.unit.push([up as u32, down]);
        // The unit's value: what the other columns leave of the rhs.
        let rest: f64 = entries.iter().map(|&(j, v)| v * self.x[j as usize]).sum();
        let v = rhs - rest;
        let (u, coef, val) = if v < 0.0 && down != NONE {
            (down as usize, -1.0, -v)
        } else {
            (up, 1.0, v.max(0.0))
        };
        // Basic columns with an entry in the new row: the extension's C.
        let ext: Vec<(u32, f64)> = entries
            .iter()
            .filter(|&&(j, _)| self.pos_of[j as usize] != NONE)
            .map(|&(j, v)| (self.pos_of[j as usize], v))
            .collect();
        // The new row's dual, and what it does to the old ones (only when a
        // basic column of cost-bearing rows meets a costly unit).
        let yi = self.cost[u] / coef;
        if yi != 0.0 && !ext.is_empty() {
            // Bᵀ Δy = −Cᵀ y_i over the old basis.
            for &(p, v) in &ext {
                self.w_pos.add(p as usize, -v * yi);
            }
            let mut e = std::mem::take(&mut self.w_pos);
            let mut z = std::mem::take(&mut self.rho);
            self.factor.btran(&mut e, &mut z);
            self.w_pos = e;
            let zi = std::mem::take(&mut z.idx);
            for &r in &zi {
                let dv = z.val[r as usize];
                if dv == 0.0 {
                    continue;
                }
                let yr = self.y[r as usize] + dv;
                self.set_y(r as usize, yr);
                for k in 0..self.rows[r as usize].len() {
                    let (j, a) = self.rows[r as usize][k];
                    if !self.is_basic(j as usize) {
                        let dj = self.d[j as usize] - dv * a;
                        self.set_d(j as usize, dj);
                        self.touch(j as usize);
                    }
                }
            }
            z.idx = zi;
            z.clear();
            self.rho = z;
        }
        self.factor.push_ext(i, i, coef, &ext);
        self.set_basis(i, u);
        self.set_x(u, val);
        self.set_y(i, yi);
        self.set_d(u, 0.0);
        // Reduced costs of the columns in the new row.
        for k in 0..self.rows[i].len() {
            let (j, a) = self.rows[i][k];
            let j = j as usize;
            if !self.is_basic(j) {
                let dj = self.d[j] - yi * a;
                self.set_d(j, dj);
                self.touch(j);
            }
        }
        (i, [up as u32, down])
    }

    /// Adds a column at value 0 (so `lb ≤ 0 ≤ ub` and 0 is a bound unless
    /// the column is free) with entries in existing rows; returns it.
    pub fn add_col(&mut self, cost: f64, lb: f64, ub: f64, entries: &[(u32, f64)]) -> usize {
        debug_assert!(lb == 0.0 || ub == 0.0 || (lb.is_infinite() && ub.is_infinite()));
        let j = self.push_col(cost, lb, ub);
        self.cols[j].reserve_exact(entries.len());
        let mut dj = cost;
        for &(i, v) in entries {
            self.cols[j].push((i, v));
            self.rows[i as usize].push((j as u32, v));
            dj -= self.y[i as usize] * v;
        }
        self.d[j] = dj;
        self.touch(j);
        j
    }

    // ----- marks -----

    /// The current point, to undo to. A factor an undo left stale is
    /// refactorised first (whatever comes next needs it), so the mark
    /// records the fresh one: a mark of the stale factor could never be
    /// truncated back to, and every undo to it would refactorise again.
    pub fn mark(&mut self) -> Mark {
        if self.needs_refactor {
            self.refactor();
        }
        self.next_segment();
        Mark {
            journal: self.journal.len(),
            rows: self.rows.len(),
            cols: self.cols.len(),
            factor: self.factor.mark(),
            optimal: self.cand_complete && self.cand.is_empty(),
        }
    }

    /// Restores the state at `mark` exactly (rows and columns added since
    /// are removed).
    pub fn undo(&mut self, mark: Mark) {
        debug_assert!(self.journaling || self.journal.is_empty());
        while self.journal.len() > mark.journal {
            match self.journal.pop().expect("length checked") {
                Op::X(j, v) => self.x[j as usize] = v,
                Op::D(j, v) => self.d[j as usize] = v,
                Op::Y(i, v) => self.y[i as usize] = v,
                Op::Basis { pos, old } => {
                    let new = self.basis[pos as usize];
                    if new != NONE {
                        self.pos_of[new as usize] = NONE;
                    }
                    self.basis[pos as usize] = old;
                    if old != NONE {
                        self.pos_of[old as usize] = pos;
                    }
                }
                Op::Lb(j, v) => self.lb[j as usize] = v,
                Op::Ub(j, v) => self.ub[j as usize] = v,
                Op::Cost(j, v) => self.cost[j as usize] = v,
            }
        }
        // Entries of removed columns in kept rows, and of removed rows in kept columns.
        for j in mark.cols..self.cols.len() {
            for &(i, _) in &self.cols[j] {
                if (i as usize) < mark.rows {
                    let row = &mut self.rows[i as usize];
                    while row.last().is_some_and(|e| e.0 as usize >= mark.cols) {
                        row.pop();
                    }
                }
            }
        }
        for i in mark.rows..self.rows.len() {
            for &(j, _) in &self.rows[i] {
                if (j as usize) < mark.cols {
                    let col = &mut self.cols[j as usize];
                    while col.last().is_some_and(|e| e.0 as usize >= mark.rows) {
                        col.pop();
                    }
                }
            }
        }
        self.cand.clear();
        for f in &mut self.in_cand {
            *f = false;
        }
        self.next_segment();
        self.stamp_x.truncate(mark.cols);
        self.stamp_d.truncate(mark.cols);
        self.devex.truncate(mark.cols);
        self.dual_devex.truncate(mark.rows);
        self.stamp_y.truncate(mark.rows);
        self.cols.truncate(mark.cols);
        self.cost.truncate(mark.cols);
        self.lb.truncate(mark.cols);
        self.ub.truncate(mark.cols);
        self.x.truncate(mark.cols);
        self.d.truncate(mark.cols);
        self.pos_of.truncate(mark.cols);
        self.in_cand.truncate(mark.cols);
        self.prow.resize(mark.cols);
        self.rows.truncate(mark.rows);
        self.rhs.truncate(mark.rows);
        self.unit.truncate(mark.rows);
        self.y.truncate(mark.rows);
        self.basis.truncate(mark.rows);
        self.w_rows.resize(mark.rows);
        self.w_pos.resize(mark.rows);
        self.alpha.resize(mark.rows);
        self.rho.resize(mark.rows);
        // Updates since the mark come off the factor; after a
        // refactorisation, off the factor it replaced when that is kept,
        // else the restored basis is factorised again (lazily).
        if self.needs_refactor || !self.factor.truncate(mark.factor) {
            self.needs_refactor = true;
            if let Some(k) = self
                .saved
                .iter()
                .rposition(|f| f.epoch() == mark.factor.epoch())
            {
                // Those saved after it belong to undone states. One with
                // many updates would make every branch tried from here
                // refactorise again on its way up: the restored basis is
                // factorised afresh instead, once for all of them.
                self.saved.truncate(k + 1);
                self.factor = self.saved.pop().expect("position found");
                self.needs_refactor =
                    !self.factor.truncate(mark.factor) || self.factor.etas() >= REFACTOR_ETAS / 2;
            }
        }
        self.cand_complete = mark.optimal;
        debug_assert!(self.basis.iter().all(|&b| b != NONE));
    }

    /// Drops the journal (nothing before this point can be undone any more).
    pub fn forget(&mut self) {
        self.journal.clear();
        self.saved.clear();
        self.next_segment();
    }

    // ----- candidates -----

    /// Whether nonbasic column `j` would improve the objective, and which way.
    #[inline]
    fn attractive(&self, j: usize) -> Option<f64> {
        if self.pos_of[j] != NONE {
            return None;
        }
        let (l, u, x, d) = (self.lb[j], self.ub[j], self.x[j], self.d[j]);
        if l == u {
            return None;
        }
        if d < -DUAL_TOL && x < u {
            Some(1.0)
        } else if d > DUAL_TOL && x > l {
            Some(-1.0)
        } else {
            None
        }
    }

    #[inline]
    fn touch(&mut self, j: usize) {
        if !self.in_cand[j] && self.attractive(j).is_some() {
            self.in_cand[j] = true;
            self.cand.push(j as u32);
        }
    }

    fn rescan(&mut self) {
        self.cand.clear();
        for f in &mut self.in_cand {
            *f = false;
        }
        for j in 0..self.cols.len() {
            self.touch(j);
        }
        self.cand_complete = true;
    }

    /// The entering column: the largest `d²/w` (Devex, `w` the column's
    /// reference weight), or with `bland` the smallest index.
    fn choose_entering(&mut self, bland: bool) -> Option<(usize, f64)> {
        let mut best: Option<(usize, f64, f64)> = None;
        let mut k = 0;
        while k < self.cand.len() {
            let j = self.cand[k] as usize;
            match self.attractive(j) {
                None => {
                    self.in_cand[j] = false;
                    self.cand.swap_remove(k);
                }
                Some(dir) => {
                    let score = self.d[j] * self.d[j] / self.devex.weight(j);
                    let better = match best {
                        None => true,
                        Some((bj, _, bs)) => {
                            if bland {
                                j < bj
                            } else {
                                score > bs
                            }
                        }
                    };
                    if better {
                        best = Some((j, dir, score));
                    }
                    k += 1;
                }
            }
        }
        best.map(|b| (b.0, b.1))
    }

    /// The dual Devex update before the dual pivot at position `r` on
    /// `alpha_r` (`alpha` holds the entering column through the basis).
    fn dual_pivot_devex(&mut self, r: usize, alpha_r: f64) {
        let (idx, val) = (&self.alpha.idx, &self.alpha.val);
        self.dual_devex.update(idx, val, |_| false, r, r, alpha_r);
    }

    // ----- linear algebra -----

    fn load_col(&mut self, j: usize) {
        for k in 0..self.cols[j].len() {
            let (i, v) = self.cols[j][k];
            self.w_rows.add(i as usize, v);
        }
    }

    /// `alpha = B⁻¹ w_rows` (w_rows is consumed).
    fn solve_alpha(&mut self) {
        let mut a = std::mem::take(&mut self.w_rows);
        let mut x = std::mem::take(&mut self.alpha);
        self.factor.ftran(&mut a, &mut x);
        self.w_rows = a;
        self.alpha = x;
    }

    /// Refactorises the current basis; a singular basis has its dependent
    /// positions replaced by unit columns of the uncovered rows, and then the
    /// basic values, duals and reduced costs are recomputed.
    fn refactor(&mut self) -> bool {
        self.refactors += 1;
        let mut repaired = false;
        for _attempt in 0..3 {
            self.epoch += 1;
            let m = self.rows.len();
            let result = {
                let cols = &self.cols;
                let basis = &self.basis;
                Factor::factorize(m, |p| &cols[basis[p] as usize], self.epoch)
            };
            match result {
                Ok(f) => {
                    let old = std::mem::replace(&mut self.factor, f);
                    // Only a factor of the current state can serve an undo
                    // back into its epoch (and a one-off model never undoes).
                    if self.journaling && !self.needs_refactor {
                        if self.saved.len() == SAVED_FACTORS {
                            self.saved.remove(0);
                        }
                        self.saved.push(old);
                    }
                    self.needs_refactor = false;
                    return !repaired || self.recompute();
                }
                Err(s) => {
                    for (&p, &r) in s.positions.iter().zip(&s.rows) {
                        let old = self.basis[p as usize] as usize;
                        let u = self.unit[r as usize][0] as usize;
                        if self.is_basic(u) {
                            continue;
                        }
                        self.set_basis(p as usize, u);
                        let to = if self.lb[old].is_finite() {
                            self.lb[old]
                        } else if self.ub[old].is_finite() {
                            self.ub[old]
                        } else {
                            0.0
                        };
                        self.set_x(old, to);
                    }
                    repaired = true;
                }
            }
        }
        false
    }

    /// The periodic refactorisation: a fresh factor, and the duals and
    /// reduced costs recomputed from it (the updates' roundoff dropped).
    fn refresh(&mut self) -> bool {
        if !self.refactor() {
            return false;
        }
        self.reprice_all();
        true
    }

    /// The duals from the basic columns' costs (`y = B⁻ᵀ c_B`, from the
    /// current factor) and every reduced cost from them.
    fn reprice_all(&mut self) {
        let m = self.rows.len();
        for p in 0..m {
            let b = self.basis[p] as usize;
            if self.cost[b] != 0.0 {
                self.w_pos.set(p, self.cost[b]);
            }
        }
        let mut e = std::mem::take(&mut self.w_pos);
        let mut z = std::mem::take(&mut self.rho);
        self.factor.btran(&mut e, &mut z);
        for i in 0..m {
            if z.val[i] != self.y[i] {
                self.set_y(i, z.val[i]);
            }
        }
        z.clear();
        self.w_pos = e;
        self.rho = z;
        self.price_all();
    }

    /// Recomputes the basic values from the nonbasic ones, the duals and the
    /// reduced costs. Returns false when a basic value left its bounds.
    fn recompute(&mut self) -> bool {
        let m = self.rows.len();
        for i in 0..m {
            self.w_rows.set(i, self.rhs[i]);
        }
        for j in 0..self.cols.len() {
            if !self.is_basic(j) && self.x[j] != 0.0 {
                let xj = self.x[j];
                for k in 0..self.cols[j].len() {
                    let (i, v) = self.cols[j][k];
                    self.w_rows.add(i as usize, -v * xj);
                }
            }
        }
        self.solve_alpha();
        let mut feasible = true;
        for p in 0..m {
            let b = self.basis[p] as usize;
            let v = self.alpha.val[p];
            if v < self.lb[b] - PRIMAL_TOL || v > self.ub[b] + PRIMAL_TOL {
                feasible = false;
            }
            self.set_x(b, v);
        }
        self.alpha.clear();
        for p in 0..m {
            let b = self.basis[p] as usize;
            self.w_pos.set(p, self.cost[b]);
        }
        let mut e = std::mem::take(&mut self.w_pos);
        let mut z = std::mem::take(&mut self.rho);
        self.factor.btran(&mut e, &mut z);
        for i in 0..m {
            self.set_y(i, z.val[i]);
        }
        z.clear();
        self.w_pos = e;
        self.rho = z;
        self.price_all();
        feasible
    }

    /// Reduced costs of every column from the duals; candidates rescanned.
    fn price_all(&mut self) {
        for j in 0..self.cols.len() {
            let dj = if self.is_basic(j) {
                0.0
            } else {
                let s: f64 = self.cols[j]
                    .iter()
                    .map(|&(i, v)| self.y[i as usize] * v)
                    .sum();
                self.cost[j] - s
            };
            if dj != self.d[j] {
                self.set_d(j, dj);
            }
        }
        self.rescan();
    }

    /// Recomputes the duals of `rows` (the rows of one component) and the
    /// reduced costs of `cols` (its columns) after their costs changed.
    pub fn reprice(&mut self, rows: &[u32], cols: &[u32]) {
        if self.needs_refactor && !self.refactor() {
            return;
        }
        for &i in rows {
            let b = self.basis[i as usize] as usize;
            self.w_pos.set(i as usize, self.cost[b]);
        }
        let mut e = std::mem::take(&mut self.w_pos);
        let mut z = std::mem::take(&mut self.rho);
        self.factor.btran(&mut e, &mut z);
        for &i in rows {
            let v = z.val[i as usize];
            self.set_y(i as usize, v);
        }
        z.clear();
        self.w_pos = e;
        self.rho = z;
        for &j in cols {
            let j = j as usize;
            let dj = if self.is_basic(j) {
                0.0
            } else {
                let s: f64 = self.cols[j]
                    .iter()
                    .map(|&(i, v)| self.y[i as usize] * v)
                    .sum();
                self.cost[j] - s
            };
            self.set_d(j, dj);
            self.touch(j);
        }
    }

    /// The basic column of every position.
    pub fn basis(&self) -> &[u32] {
        &self.basis
    }

    /// Installs a whole basis (`cols[p]` basic at position `p`, every other
    /// column at its value-0 bound or fixed value), factorises it and
    /// computes the basic values, duals and reduced costs. The journal is
    /// dropped (a cold start is not undone). False when the basis had to be
    /// repaired and the repair left a basic value outside its bounds.
    pub fn install_basis(&mut self, cols: &[u32]) -> bool {
        debug_assert_eq!(cols.len(), self.rows.len());
        self.journal.clear();
        for p in &mut self.pos_of {
            *p = NONE;
        }
        for (p, &c) in cols.iter().enumerate() {
            // A column named twice is basic once: the later position gets
            // its row's own unit column instead.
            let c = if self.pos_of[c as usize] == NONE {
                c
            } else {
                self.unit[p][0]
            };
            debug_assert_eq!(self.pos_of[c as usize], NONE, "unit column placed twice");
            self.basis[p] = c;
            self.pos_of[c as usize] = p as u32;
        }
        for j in 0..self.cols.len() {
            if self.pos_of[j] == NONE {
                self.x[j] = if self.lb[j] > 0.0 {
                    self.lb[j]
                } else if self.ub[j] < 0.0 {
                    self.ub[j]
                } else {
                    0.0
                };
            }
        }
        self.needs_refactor = true;
        // A singular basis is repaired with unit columns (and may then be
        // infeasible): the bookkeeping below is needed either way.
        let repaired_feasible = self.refactor();
        if self.needs_refactor {
            return false;
        }
        let feasible = self.recompute() && repaired_feasible;
        self.infeasible.clear();
        self.in_infeasible.clear();
        self.in_infeasible.resize(self.rows.len(), false);
        for p in 0..self.rows.len() {
            self.note_infeasible(p);
        }
        self.journal.clear();
        self.next_segment();
        feasible
    }

    /// The all-unit basis: every other column at its value-0 bound (or its
    /// fixed value), each row's unit column of the right sign basic. Always
    /// feasible for rows that have both signs or a non-negative remainder.
    pub fn reset_to_units(&mut self) {
        let m = self.rows.len();
        for j in 0..self.cols.len() {
            if self.is_basic(j) {
                let to = if self.lb[j] > 0.0 {
                    self.lb[j]
                } else if self.ub[j] < 0.0 {
                    self.ub[j]
                } else {
                    0.0
                };
                if self.x[j] != to {
                    self.set_x(j, to);
                }
            }
        }
        for p in 0..m {
            let b = self.basis[p];
            if b != NONE {
                if self.journaling {
                    self.journal.push(Op::Basis {
                        pos: p as u32,
                        old: b,
                    });
                }
                self.pos_of[b as usize] = NONE;
                self.basis[p] = NONE;
            }
        }
        for i in 0..m {
            let [up, down] = self.unit[i];
            let rest: f64 = self.rows[i]
                .iter()
                .filter(|&&(j, _)| j != up && j != down)
                .map(|&(j, v)| v * self.x[j as usize])
                .sum();
            let v = self.rhs[i] - rest;
            let (u, val, other) = if v < 0.0 && down != NONE {
                (down as usize, -v, up)
            } else {
                (up as usize, v, down)
            };
            if self.journaling {
                self.journal.push(Op::Basis {
                    pos: i as u32,
                    old: NONE,
                });
            }
            self.basis[i] = u as u32;
            self.pos_of[u] = i as u32;
            self.set_x(u, val);
            if other != NONE && self.x[other as usize] != 0.0 {
                self.set_x(other as usize, 0.0);
            }
        }
        self.epoch += 1;
        self.needs_refactor = true;
        self.refactor();
        for i in 0..m {
            let u = self.basis[i] as usize;
            let coef = if self.unit[i][0] as usize == u {
                1.0
            } else {
                -1.0
            };
            let yi = self.cost[u] / coef;
            self.set_y(i, yi);
        }
        self.price_all();
    }

    /// A block pivot: the columns `entering` replace the basic columns at
    /// `positions` at once, the leaving ones going to their lower bounds.
    /// Made only when the new basis is non-singular and stays feasible (the
    /// entering values within their bounds, every other basic value within
    /// tolerance of its bounds); returns whether it was made.
    pub fn block_pivot(
        &mut self,
        entering: &[u32],
        positions: &[u32],
        require_feasible: bool,
    ) -> bool {
        let k = entering.len();
        debug_assert!(k == positions.len() && k <= MAX_BLOCK);
        if self.needs_refactor && !self.refactor() {
            return false;
        }
        let m = self.rows.len();
        while self.block.len() < k {
            self.block.push(SparseVec::default());
        }
        let mut alphas = std::mem::take(&mut self.block);
        for (c, &q) in entering.iter().enumerate() {
            alphas[c].resize(m);
            self.load_col(q as usize);
            let mut a = std::mem::take(&mut self.w_rows);
            self.factor.ftran(&mut a, &mut alphas[c]);
            self.w_rows = a;
        }
        let ok = self.try_block(entering, positions, &alphas[..k], require_feasible);
        for al in &mut alphas[..k] {
            al.clear();
        }
        self.block = alphas;
        ok
    }

    fn try_block(
        &mut self,
        entering: &[u32],
        positions: &[u32],
        alphas: &[SparseVec],
        require_feasible: bool,
    ) -> bool {
        let k = entering.len();
        // t = A_PP⁻¹ (x_P − l_P): the entering values that bring the leaving
        // columns to their lower bounds.
        let mut a = [0.0f64; MAX_BLOCK * MAX_BLOCK];
        let mut rhs = [0.0f64; MAX_BLOCK];
        for (i, &p) in positions.iter().enumerate() {
            let l = self.basis[p as usize] as usize;
            rhs[i] = self.x[l] - self.lb[l];
            for (c, al) in alphas.iter().enumerate() {
                a[i * k + c] = al.val[p as usize];
            }
        }
        let Some(t) = solve_dense(&mut a[..k * k], &mut rhs[..k], k) else {
            return false;
        };
        for (c, &q) in entering.iter().enumerate() {
            let v = self.x[q as usize] + t[c];
            if v < self.lb[q as usize] - PRIMAL_TOL || v > self.ub[q as usize] + PRIMAL_TOL {
                return false;
            }
        }
        // The other basic values, checked before anything changes.
        let w = &mut self.w_pos;
        for (c, al) in alphas.iter().enumerate() {
            for &p in &al.idx {
                if !positions.contains(&p) {
                    w.add(p as usize, -al.val[p as usize] * t[c]);
                }
            }
        }
        let feasible = w.idx.iter().all(|&p| {
            let b = self.basis[p as usize] as usize;
            let v = self.x[b] + w.val[p as usize];
            v >= self.lb[b] - PRIMAL_TOL && v <= self.ub[b] + PRIMAL_TOL
        });
        if !feasible && require_feasible {
            self.w_pos.clear();
            return false;
        }
        let mut factor = std::mem::take(&mut self.factor);
        let made = factor.push_block(positions, alphas);
        self.factor = factor;
        if !made {
            self.w_pos.clear();
            return false;
        }
        // Commit: values, basis, then duals and reduced costs.
        let idx = std::mem::take(&mut self.w_pos.idx);
        for &p in &idx {
            let b = self.basis[p as usize] as usize;
            let v = self.x[b] + self.w_pos.val[p as usize];
            self.set_x(b, v);
            self.note_infeasible(p as usize);
        }
        self.w_pos.idx = idx;
        self.w_pos.clear();
        // Δy = B′⁻ᵀ (c_B′ − Eᵀ c_B): at the block's positions that is the
        // entering columns' reduced costs (αᵀ c_B = c_q − d_q), elsewhere 0.
        let mut dq = [0.0f64; MAX_BLOCK];
        for (c, &q) in entering.iter().enumerate() {
            dq[c] = self.d[q as usize];
        }
        let mut leaving = [0u32; MAX_BLOCK];
        for (i, &p) in positions.iter().enumerate() {
            let l = self.basis[p as usize];
            leaving[i] = l;
            let lb = self.lb[l as usize];
            self.set_x(l as usize, lb);
        }
        for (c, &q) in entering.iter().enumerate() {
            let v = self.x[q as usize] + t[c];
            self.set_x(q as usize, v);
            self.set_basis(positions[c] as usize, q as usize);
            self.set_d(q as usize, 0.0);
        }
        self.pivots += k as u64;
        for (i, &p) in positions.iter().enumerate() {
            if dq[i] != 0.0 {
                self.w_pos.set(p as usize, dq[i]);
            }
        }
        let mut e = std::mem::take(&mut self.w_pos);
        let mut z = std::mem::take(&mut self.rho);
        self.factor.btran(&mut e, &mut z);
        self.w_pos = e;
        let zi = std::mem::take(&mut z.idx);
        for &r in &zi {
            let dv = z.val[r as usize];
            if dv == 0.0 {
                continue;
            }
            let yr = self.y[r as usize] + dv;
            self.set_y(r as usize, yr);
            for kk in 0..self.rows[r as usize].len() {
                let (j, a) = self.rows[r as usize][kk];
                let j = j as usize;
                if !self.is_basic(j) && !leaving[..k].contains(&(j as u32)) {
                    let dj = self.d[j] - dv * a;
                    self.set_d(j, dj);
                    self.touch(j);
                }
            }
        }
        z.idx = zi;
        z.clear();
        self.rho = z;
        for &l in &leaving[..k] {
            let l = l as usize;
            let s: f64 = self.cols[l]
                .iter()
                .map(|&(i, v)| self.y[i as usize] * v)
                .sum();
            let dl = self.cost[l] - s;
            self.set_d(l, dl);
            self.touch(l);
        }
        true
    }

    // ----- the simplex -----

    /// Runs primal simplex pivots from the current (feasible) basis until no
    /// column improves the objective, or `max_iter` pivots, or until `stop`
    /// (asked every [`INTERRUPT_EVERY`] pivots) says so.
    pub fn optimize(&mut self, max_iter: usize, stop: &Interrupt) -> Status {
        if self.needs_refactor && !self.refactor() {
            return Status::Numerical;
        }
        if !self.cand_complete {
            self.rescan();
        }
        self.devex.reset();
        let mut degenerate = 0usize;
        let mut bland = false;
        let mut trouble = 0usize;
        for it in 0..max_iter {
            if it % INTERRUPT_EVERY == INTERRUPT_EVERY - 1 && stop.now() {
                return Status::Interrupted;
            }
            let Some((q, dir)) = self.choose_entering(bland) else {
                return Status::Optimal;
            };
            match self.pivot(q, dir, bland) {
                Step::Moved => {
                    degenerate = 0;
                    bland = false;
                }
                Step::Degenerate => {
                    degenerate += 1;
                    if degenerate > STALL {
                        bland = true;
                    }
                }
                Step::Trouble => {
                    trouble += 1;
                    if trouble > 3 || !self.refactor() || !self.recompute() {
                        return Status::Numerical;
                    }
                }
            }
            if self.factor.etas() >= REFACTOR_ETAS && !self.refresh() {
                return Status::Numerical;
            }
        }
        Status::IterationLimit
    }

    /// One primal pivot with entering column `q` moving in direction `dir`.
    fn pivot(&mut self, q: usize, dir: f64, bland: bool) -> Step {
        self.load_col(q);
        self.solve_alpha();
        // Harris's ratio test, pass 1: the largest step within tolerances.
        let mut theta_max = f64::INFINITY;
        for &p in &self.alpha.idx {
            let a = self.alpha.val[p as usize];
            if a.abs() < PIVOT_TOL {
                continue;
            }
            let b = self.basis[p as usize] as usize;
            let delta = -dir * a;
            let t = if delta < 0.0 {
                if self.lb[b].is_finite() {
                    (self.x[b] - self.lb[b] + PRIMAL_TOL) / -delta
                } else {
                    continue;
                }
            } else if self.ub[b].is_finite() {
                (self.ub[b] - self.x[b] + PRIMAL_TOL) / delta
            } else {
                continue;
            };
            theta_max = theta_max.min(t);
        }
        let span = self.ub[q] - self.lb[q];
        // Pass 2: among the ratios within it, the largest |α| (Bland: the
        // smallest column index).
        let mut leave: Option<(usize, f64, f64)> = None;
        for &p in &self.alpha.idx {
            let a = self.alpha.val[p as usize];
            if a.abs() < PIVOT_TOL {
                continue;
            }
            let b = self.basis[p as usize] as usize;
            let delta = -dir * a;
            let t = if delta < 0.0 {
                if self.lb[b].is_finite() {
                    (self.x[b] - self.lb[b]) / -delta
                } else {
                    continue;
                }
            } else if self.ub[b].is_finite() {
                (self.ub[b] - self.x[b]) / delta
            } else {
                continue;
            };
            if t <= theta_max {
                let better = match leave {
                    None => true,
                    Some((lp, la, _)) => {
                        if bland {
                            b < self.basis[lp] as usize
                        } else {
                            a.abs() > la
                        }
                    }
                };
                if better {
                    leave = Some((p as usize, a.abs(), t.max(0.0)));
                }
            }
        }
        if span.is_finite() && leave.is_none_or(|l| span <= l.2) {
            // Bound flip: the entering column crosses to its other bound.
            let delta = dir * span;
            self.shift_basics(delta);
            let to = if dir > 0.0 { self.ub[q] } else { self.lb[q] };
            self.set_x(q, to);
            self.alpha.clear();
            self.touch(q);
            return if span > 0.0 {
                Step::Moved
            } else {
                Step::Degenerate
            };
        }
        let Some((r, _, theta)) = leave else {
            // Unbounded: impossible for StableLego's LP (every cost is
            // non-negative on non-negative columns), so numerical trouble.
            self.alpha.clear();
            return Step::Trouble;
        };
        let alpha_r = self.alpha.val[r];
        let leaving = self.basis[r] as usize;
        let to = if -dir * alpha_r < 0.0 {
            self.lb[leaving]
        } else {
            self.ub[leaving]
        };
        self.pivot_row(r);
        let theta_d = self.d[q] / alpha_r;
        let alpha_rq = self.prow.val[q];
        let basic = &self.pos_of;
        self.devex.update(
            &self.prow.idx,
            &self.prow.val,
            |j| basic[j] != NONE,
            q,
            leaving,
            alpha_r,
        );
        let ok = self.apply_pivot(q, r, dir * theta, to, theta_d, alpha_rq);
        if !ok {
            Step::Trouble
        } else if theta > 0.0 {
            Step::Moved
        } else {
            Step::Degenerate
        }
    }

    /// ρ = B⁻ᵀ e_r into `rho`.
    fn solve_rho(&mut self, r: usize) {
        self.w_pos.set(r, 1.0);
        let mut e = std::mem::take(&mut self.w_pos);
        let mut rho = std::mem::take(&mut self.rho);
        self.factor.btran(&mut e, &mut rho);
        self.w_pos = e;
        self.rho = rho;
    }

    /// ρ = B⁻ᵀ e_r into `rho`, and the pivot row ρᵀA into `prow`.
    fn pivot_row(&mut self, r: usize) {
        self.solve_rho(r);
        let rho = std::mem::take(&mut self.rho);
        for &i in &rho.idx {
            let ri = rho.val[i as usize];
            if ri.abs() <= 1e-14 {
                continue;
            }
            for &(j, a) in &self.rows[i as usize] {
                self.prow.add(j as usize, ri * a);
            }
        }
        self.rho = rho;
    }

    /// Basic values after the entering column moves by `delta` (`alpha` holds
    /// its column through the basis).
    fn shift_basics(&mut self, delta: f64) {
        if delta == 0.0 {
            return;
        }
        let idx = std::mem::take(&mut self.alpha.idx);
        for &p in &idx {
            let a = self.alpha.val[p as usize];
            let b = self.basis[p as usize] as usize;
            let v = self.x[b] - delta * a;
            self.set_x(b, v);
            self.note_infeasible(p as usize);
        }
        self.alpha.idx = idx;
    }

    /// Makes the pivot: column `q` (its column through the basis in `alpha`)
    /// enters at position `r` moving by `delta`, the leaving column lands on
    /// `to`; duals move by `theta_d · ρ` (`rho`, `prow` hold the pivot row).
    /// False when the pivot row and the column disagree on the pivot
    /// (numerical trouble: the caller refactorises).
    fn apply_pivot(
        &mut self,
        q: usize,
        r: usize,
        delta: f64,
        to: f64,
        theta_d: f64,
        alpha_rq: f64,
    ) -> bool {
        let alpha_r = self.alpha.val[r];
        let leaving = self.basis[r] as usize;
        let trouble = (alpha_rq - alpha_r).abs() > 1e-7 * (1.0 + alpha_r.abs());
        self.shift_basics(delta);
        let xq = self.x[q] + delta;
        self.set_x(q, xq);
        self.set_x(leaving, to);
        // Duals and reduced costs (nothing moves when θ_d = 0).
        let mut rho = std::mem::take(&mut self.rho);
        if theta_d != 0.0 {
            let ri_list = std::mem::take(&mut rho.idx);
            for &i in &ri_list {
                let v = self.y[i as usize] + theta_d * rho.val[i as usize];
                self.set_y(i as usize, v);
            }
            rho.idx = ri_list;
        }
        rho.clear();
        self.rho = rho;
        if theta_d != 0.0 {
            let pj = std::mem::take(&mut self.prow.idx);
            for &j in &pj {
                let j = j as usize;
                if j == q || (self.pos_of[j] != NONE && j != leaving) {
                    continue;
                }
                let a = self.prow.val[j];
                if a != 0.0 {
                    let v = self.d[j] - theta_d * a;
                    self.set_d(j, v);
                    self.touch(j);
                }
            }
            self.prow.idx = pj;
        }
        self.prow.clear();
        self.set_d(q, 0.0);
        if self.d[leaving] != -theta_d {
            self.set_d(leaving, -theta_d);
        }
        // Basis and factor.
        self.factor.push_eta(r, &self.alpha);
        self.alpha.clear();
        self.set_basis(r, q);
        self.note_infeasible(r);
        self.pivots += 1;
        self.touch(leaving);
        !trouble
    }

    // ----- the dual simplex -----

    /// How far the basic column at position `p` is outside its bounds
    /// (negative below, positive above, 0 inside the tolerance).
    #[inline]
    fn violation(&self, p: usize) -> f64 {
        let b = self.basis[p] as usize;
        let x = self.x[b];
        if x < self.lb[b] - PRIMAL_TOL {
            x - self.lb[b]
        } else if x > self.ub[b] + PRIMAL_TOL {
            x - self.ub[b]
        } else {
            0.0
        }
    }

    #[inline]
    fn note_infeasible(&mut self, p: usize) {
        if self.in_infeasible.len() <= p {
            self.in_infeasible.resize(self.rows.len().max(p + 1), false);
        }
        if !self.in_infeasible[p] && self.violation(p) != 0.0 {
            self.in_infeasible[p] = true;
            self.infeasible.push(p as u32);
        }
    }

    /// Whether some basic value is outside its bounds.
    pub fn primal_infeasible(&mut self) -> bool {
        while let Some(&p) = self.infeasible.last() {
            let p = p as usize;
            if p < self.rows.len() && self.violation(p) != 0.0 {
                return true;
            }
            if p < self.in_infeasible.len() {
                self.in_infeasible[p] = false;
            }
            self.infeasible.pop();
        }
        false
    }

    /// Whether some nonbasic column would improve the objective.
    pub fn dual_infeasible(&mut self) -> bool {
        if !self.cand_complete {
            self.rescan();
        }
        while let Some(&j) = self.cand.last() {
            let j = j as usize;
            if self.attractive(j).is_some() {
                return true;
            }
            self.in_cand[j] = false;
            self.cand.pop();
        }
        false
    }

    /// Dual simplex pivots from a dual feasible basis until every basic value
    /// is within its bounds, or `max_iter` pivots, or until `stop` says so.
    pub fn dual_optimize(&mut self, max_iter: usize, stop: &Interrupt) -> Status {
        if self.needs_refactor && !self.refactor() {
            return Status::Numerical;
        }
        let mut trouble = 0;
        self.dual_devex.reset();
        for it in 0..max_iter {
            if it % INTERRUPT_EVERY == INTERRUPT_EVERY - 1 && stop.now() {
                return Status::Interrupted;
            }
            // Leaving: the largest violation² over its Devex weight.
            let mut best: Option<(usize, f64, f64)> = None;
            let mut k = 0;
            while k < self.infeasible.len() {
                let p = self.infeasible[k] as usize;
                let v = if p < self.rows.len() {
                    self.violation(p)
                } else {
                    0.0
                };
                if v == 0.0 {
                    if p < self.in_infeasible.len() {
                        self.in_infeasible[p] = false;
                    }
                    self.infeasible.swap_remove(k);
                    continue;
                }
                let score = v * v / self.dual_devex.weight(p);
                if best.is_none_or(|b| score > b.2) {
                    best = Some((p, v, score));
                }
                k += 1;
            }
            let Some((r, viol, _)) = best else {
                return Status::Optimal;
            };
            let leaving = self.basis[r] as usize;
            // s = 1: the leaving value rises to its lower bound (θ_d ≤ 0).
            let s = if viol < 0.0 { 1.0 } else { -1.0 };
            let to = if viol < 0.0 {
                self.lb[leaving]
            } else {
                self.ub[leaving]
            };
            // A local pivot first: a column sharing a row with the leaving
            // one, with zero reduced cost and the right sign, is a minimum of
            // the ratio test (every ratio is ≥ 0), so θ_d = 0 and no dual
            // moves: no pivot row is needed.
            self.solve_rho(r);
            if let Some((q, alpha_rq)) = self.local_entering(leaving, s) {
                self.load_col(q);
                self.solve_alpha();
                let alpha_r = self.alpha.val[r];
                if alpha_r.abs() >= PIVOT_TOL {
                    let delta = (self.x[leaving] - to) / alpha_r;
                    self.dual_pivot_devex(r, alpha_r);
                    if !self.apply_pivot(q, r, delta, to, 0.0, alpha_rq) {
                        trouble += 1;
                        if trouble > 3 || !self.refactor() || !self.recompute() {
                            return Status::Numerical;
                        }
                    }
                    if self.factor.etas() >= REFACTOR_ETAS && !self.refresh() {
                        return Status::Numerical;
                    }
                    continue;
                }
                self.alpha.clear();
            }
            self.rho.clear();
            self.pivot_row(r);
            // Harris's dual ratio test over the pivot row.
            let mut t_max = f64::INFINITY;
            for &j in &self.prow.idx {
                let j = j as usize;
                if self.pos_of[j] != NONE {
                    continue;
                }
                let a = self.prow.val[j];
                if let Some(t) = self.dual_ratio(j, s * a, DUAL_TOL) {
                    t_max = t_max.min(t);
                }
            }
            let mut enter: Option<(usize, f64, f64)> = None;
            for &j in &self.prow.idx {
                let j = j as usize;
                if self.pos_of[j] != NONE {
                    continue;
                }
                let a = self.prow.val[j];
                if let Some(t) = self.dual_ratio(j, s * a, 0.0) {
                    if t <= t_max && enter.is_none_or(|e| a.abs() > e.1) {
                        enter = Some((j, a.abs(), t.max(0.0)));
                    }
                }
            }
            let Some((q, _, t)) = enter else {
                // No column can bring the value back: the LP would be
                // infeasible, which StableLego's never is (residuals balance
                // anything), so numerical trouble.
                self.prow.clear();
                self.rho.clear();
                return Status::Numerical;
            };
            self.load_col(q);
            self.solve_alpha();
            let alpha_r = self.alpha.val[r];
            if alpha_r.abs() < PIVOT_TOL {
                self.prow.clear();
                self.rho.clear();
                self.alpha.clear();
                trouble += 1;
                if trouble > 3 || !self.refactor() {
                    return Status::Numerical;
                }
                continue;
            }
            let delta = (self.x[leaving] - to) / alpha_r;
            // θ_d brings d_q to exactly zero (Harris may pick a column whose
            // d_q is within tolerance of the wrong sign).
            let _ = t;
            let alpha_rq = self.prow.val[q];
            let theta_d = self.d[q] / alpha_rq;
            self.dual_pivot_devex(r, alpha_r);
            if !self.apply_pivot(q, r, delta, to, theta_d, alpha_rq) {
                trouble += 1;
                if trouble > 3 || !self.refactor() || !self.recompute() {
                    return Status::Numerical;
                }
            }
            if self.factor.etas() >= REFACTOR_ETAS && !self.refresh() {
                return Status::Numerical;
            }
        }
        Status::IterationLimit
    }

    /// The best local entering column for a dual pivot at the leaving
    /// column `leaving` (ρ in `rho`, leaving direction `s`): a nonbasic
    /// column in one of its rows with zero reduced cost whose `α_rj` has the
    /// sign the ratio test needs, the largest `|α_rj|` (at least a thousandth
    /// of the largest seen, for stability); with its `α_rj`.
    fn local_entering(&self, leaving: usize, s: f64) -> Option<(usize, f64)> {
        let mut best: Option<(usize, f64)> = None;
        let mut largest: f64 = 0.0;
        for &(i, _) in &self.cols[leaving] {
            for &(j, _) in &self.rows[i as usize] {
                let j = j as usize;
                if self.pos_of[j] != NONE || self.d[j].abs() > LOCAL_DUAL_ZERO {
                    continue;
                }
                let a: f64 = self.cols[j]
                    .iter()
                    .map(|&(ii, v)| self.rho.val[ii as usize] * v)
                    .sum();
                largest = largest.max(a.abs());
                if self.dual_ratio(j, s * a, 0.0).is_some()
                    && best.is_none_or(|b| a.abs() > b.1.abs())
                {
                    best = Some((j, a));
                }
            }
        }
        best.filter(|b| b.1.abs() >= 1e-3 * largest && b.1.abs() >= 1e-7)
    }

    /// The dual ratio of nonbasic column `j` whose pivot-row entry, signed
    /// by the leaving direction, is `sa`: how far θ_d may go before `d_j`
    /// changes sign (with tolerance `tol`); `None` when it does not bound it.
    #[inline]
    fn dual_ratio(&self, j: usize, sa: f64, tol: f64) -> Option<f64> {
        if sa.abs() < PIVOT_TOL {
            return None;
        }
        let (l, u, x, d) = (self.lb[j], self.ub[j], self.x[j], self.d[j]);
        if l == u {
            return None;
        }
        let free = l.is_infinite() && u.is_infinite();
        // Column j can move up (at its lower bound, or free) when s·α < 0,
        // down (at its upper bound, or free) when s·α > 0.
        let up = sa < 0.0 && (x <= l || free);
        let down = sa > 0.0 && (x >= u || free);
        if !(up || down) {
            return None;
        }
        Some((d.abs() + tol) / sa.abs())
    }
}

/// Solves the `k`×`k` row-major system `a x = b` by Gaussian elimination
/// with partial pivoting (`a` and `b` destroyed); `None` when singular.
fn solve_dense(a: &mut [f64], b: &mut [f64], k: usize) -> Option<[f64; MAX_BLOCK]> {
    let scale = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for c in 0..k {
        let p = (c..k).max_by(|&i, &j| a[i * k + c].abs().total_cmp(&a[j * k + c].abs()))?;
        if a[p * k + c].abs() <= 1e-9 * scale.max(1e-300) {
            return None;
        }
        if p != c {
            for j in 0..k {
                a.swap(p * k + j, c * k + j);
            }
            b.swap(p, c);
        }
        for i in c + 1..k {
            let f = a[i * k + c] / a[c * k + c];
            if f != 0.0 {
                for j in c..k {
                    a[i * k + j] -= f * a[c * k + j];
                }
                b[i] -= f * b[c];
            }
        }
    }
    let mut x = [0.0; MAX_BLOCK];
    for i in (0..k).rev() {
        let s: f64 = (i + 1..k).map(|j| a[i * k + j] * x[j]).sum();
        x[i] = (b[i] - s) / a[i * k + i];
    }
    Some(x)
}

enum Step {
    Moved,
    Degenerate,
    Trouble,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Optimises as the force model does: the dual simplex while the basis
    /// is infeasible, then the primal.
    fn solve(lp: &mut Simplex) -> Status {
        let never = Interrupt::never();
        if lp.primal_infeasible() {
            let s = lp.dual_optimize(100, &never);
            if s != Status::Optimal {
                return s;
            }
        }
        lp.optimize(100, &never)
    }

    /// Two balance rows with residual pairs and two structural columns,
    /// solved.
    fn small_lp() -> (Simplex, u32) {
        let mut lp = Simplex::new();
        let (r0, _) = lp.add_row(1.0, 10.0, true, &[]);
        let (r1, _) = lp.add_row(2.0, 10.0, true, &[]);
        let (r0, r1) = (r0 as u32, r1 as u32);
        let x = lp.add_col(1.0, 0.0, f64::INFINITY, &[(r0, 1.0), (r1, 1.0)]) as u32;
        lp.add_col(1.0, 0.0, f64::INFINITY, &[(r0, 1.0), (r1, 2.0)]);
        assert_eq!(solve(&mut lp), Status::Optimal);
        (lp, x)
    }

    /// A row on `x` added and solved (a change to undo).
    fn grow(lp: &mut Simplex, x: u32) {
        lp.add_row(3.0, 10.0, true, &[(x, 1.0)]);
        assert_eq!(solve(lp), Status::Optimal);
    }

    fn exact(lp: &mut Simplex) {
        let (dx, dy, dd) = lp.drift();
        assert!(dx < 1e-12 && dy < 1e-9 && dd < 1e-9, "{dx} {dy} {dd}");
    }

    #[test]
    fn an_undo_across_a_refactorisation_takes_the_replaced_factor_back() {
        let (mut lp, x) = small_lp();
        let mark = lp.mark();
        let objective = lp.objective();
        grow(&mut lp, x);
        // The periodic refactorisation after the mark.
        assert!(lp.refactor());
        let refactors = lp.refactors;
        lp.undo(mark);
        assert!(!lp.needs_refactor, "the replaced factor is back");
        exact(&mut lp);
        assert_eq!(lp.refactors, refactors, "no factorisation");
        assert!((lp.objective() - objective).abs() < 1e-12);
        // And the restored factor serves the next change.
        grow(&mut lp, x);
        exact(&mut lp);
        assert_eq!(lp.refactors, refactors);
    }

    #[test]
    fn a_mark_after_a_stale_undo_records_a_fresh_factor() {
        let (mut lp, x) = small_lp();
        let mark = lp.mark();
        grow(&mut lp, x);
        // Two refactorisations: the factor of the mark's epoch is gone.
        assert!(lp.refactor());
        lp.saved.clear();
        assert!(lp.refactor());
        lp.undo(mark);
        assert!(lp.needs_refactor, "no factor of the mark's epoch is kept");
        // The next mark factorises the restored basis first, so an undo
        // back to it needs no factorisation (a mark of the stale factor
        // would need one at every undo).
        let again = lp.mark();
        assert!(!lp.needs_refactor);
        let refactors = lp.refactors;
        for _ in 0..3 {
            grow(&mut lp, x);
            lp.undo(again);
            assert!(!lp.needs_refactor);
        }
        exact(&mut lp);
        assert_eq!(lp.refactors, refactors);
    }

    #[test]
    fn a_singular_installed_basis_is_repaired_and_still_solved_exactly() {
        // x1 + 2 x2 + u0 − d0 = 1 and x1 + 2 x2 + u1 − d1 = −1: the two
        // structural columns are parallel, so a basis of both is singular;
        // either repair (a unit column in place of one) is infeasible.
        let mut lp = Simplex::new();
        let (r0, _) = lp.add_row(1.0, 10.0, true, &[]);
        let (r1, _) = lp.add_row(-1.0, 10.0, true, &[]);
        let (r0, r1) = (r0 as u32, r1 as u32);
        let x1 = lp.add_col(0.0, 0.0, f64::INFINITY, &[(r0, 1.0), (r1, 1.0)]) as u32;
        let x2 = lp.add_col(0.0, 0.0, f64::INFINITY, &[(r0, 2.0), (r1, 2.0)]) as u32;
        assert!(
            !lp.install_basis(&[x1, x2]),
            "the repaired basis is infeasible"
        );
        assert_eq!(solve(&mut lp), Status::Optimal);
        assert!(lp.infeasibility() < 1e-12, "{}", lp.infeasibility());
        assert!(lp.worst_reduced_cost() > -1e-12);
        // Every optimum moves 1 up in one row and 1 down in the other.
        assert!((lp.objective() - 20.0).abs() < 1e-12, "{}", lp.objective());
        // A column named twice is basic once.
        let mut twice = Simplex::new();
        let (r0, _) = twice.add_row(1.0, 10.0, true, &[]);
        let (r1, _) = twice.add_row(1.0, 10.0, true, &[]);
        let x = twice.add_col(
            1.0,
            0.0,
            f64::INFINITY,
            &[(r0 as u32, 1.0), (r1 as u32, 1.0)],
        ) as u32;
        twice.install_basis(&[x, x]);
        assert_eq!(solve(&mut twice), Status::Optimal);
        assert!(twice.infeasibility() < 1e-12);
        assert!(
            (twice.objective() - 1.0).abs() < 1e-12,
            "{}",
            twice.objective()
        );
    }
}
