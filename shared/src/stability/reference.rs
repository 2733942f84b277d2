//! The previous formulation, kept for the tests and the benchmarks' baseline
//! (feature `reference`) only: StableLego's force model
//! for one connected component as Clarabel's conic form (every non-negative
//! variable an inequality row), solved by Clarabel's interior-point method. It
//! is an independent second solution of the same LP for the cross-checks.
//!
//! The rest of this header describes the formulation.
//!
//!
//! Units are chosen so that the numbers stay near 1: forces are measured in
//! units of the knob capacity `T` and lever arms in studs (`L`). The objective
//! is StableLego's `Σ|residual| + α·Σ max drag + β·Σ drag` in newtons and
//! newton-metres, divided by `α·T`, so its minimisers are exactly StableLego's.
//!
//! Per brick, five balance rows (Fx, Fy, Fz, τx, τy) each have a residual split
//! into two non-negative parts. Variables that StableLego keeps in pairs tied by
//! equalities are merged: the two knob presses of one stud along an axis act
//! with opposite columns, so they become one free variable; each side contact
//! and each contact point appears once however many bricks it touches.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus,
    SupportedConeT::{NonnegativeConeT, ZeroConeT},
};

use super::model::{Constants, FOUR_POINTS, THREE_POINTS};
use crate::assembly::Assembly;

/// Row offsets of the five balance equations of a brick.
const FX: usize = 0;
const FY: usize = 1;
const FZ: usize = 2;
const TX: usize = 3;
const TY: usize = 4;

/// A knob connection of one stud: `upper` rests on `lower` (`None`: the base plate).
#[derive(Debug, Clone, Copy)]
pub(crate) struct StudLink {
    pub lower: Option<usize>,
    pub upper: usize,
    pub i: u32,
    pub j: u32,
    pub four_point: bool,
}

/// The LP of one component, in Clarabel's form
/// `min qᵀx  s.t.  A x + s = b,  s ∈ {0}^eq × R₊^ineq`.
#[derive(Debug, Clone, Default)]
pub(crate) struct Lp {
    pub n: usize,
    pub n_eq: usize,
    pub n_ineq: usize,
    /// Per column, its (row, value) entries (unsorted; sorted when converted to CSC).
    pub a_cols: Vec<Vec<(usize, f64)>>,
    pub b: Vec<f64>,
    pub q: Vec<f64>,
    /// Per local brick: columns of its bottom drags.
    pub drags: Vec<Vec<usize>>,
    /// Per local brick: first residual column (5 positive parts, then 5
    /// negative); `None` in a balanced LP (residuals fixed at zero).
    pub residual_col: Vec<Option<usize>>,
    /// Per balance row: the cost of a unit of its residual (the bound on its
    /// dual at an optimum that needs no residual).
    pub row_cost: Vec<f64>,
    /// Per local brick: its max-drag column, if it has bottom contacts.
    pub max_col: Vec<Option<usize>>,
}

/// Builds the LP of the component `bricks` (indices into `asm`). With
/// `residuals = false` the balance equations are hard (the *balanced* LP).
pub(crate) fn build(asm: &Assembly, bricks: &[usize], k: &Constants, residuals: bool) -> Lp {
    let nb = bricks.len();
    let mut local_of = vec![usize::MAX; asm.len()];
    for (l, &g) in bricks.iter().enumerate() {
        local_of[g] = l;
    }
    let to_local = |g: usize| local_of[g];

    let l = k.stud_pitch_m;
    // Press lever in studs.
    let h = k.brick_height_m / 2.0 / l;
    // Objective scale: divide StableLego's objective by α·T.
    let cost_force = 1.0 / k.alpha;
    let cost_torque = l / k.alpha;
    let cost_max = 1.0;
    let cost_drag = k.beta / k.alpha;

    let mut lp = Lp {
        n_eq: 5 * nb,
        ..Lp::default()
    };
    let mut cols = Columns::default();

    // Residuals and max-drag columns.
    let mut centres = Vec::with_capacity(nb);
    let mut rhs = vec![0.0; 5 * nb];
    for (lb, &g) in bricks.iter().enumerate() {
        let b = &asm.bricks()[g];
        let f = b.footprint;
        centres.push((
            f.x0 as f64 + (f.x1 - f.x0 - 1) as f64 / 2.0,
            f.y0 as f64 + (f.y1 - f.y0 - 1) as f64 / 2.0,
        ));
        rhs[5 * lb + FZ] = b.mass_kg * k.g / k.capacity_n;
        for r in 0..5 {
            lp.row_cost
                .push(if r < 3 { cost_force } else { cost_torque });
        }
        lp.residual_col.push(residuals.then_some(cols.len()));
        if residuals {
            for sign in [-1.0, 1.0] {
                for r in 0..5 {
                    cols.push(vec![(5 * lb + r, sign)], lp.row_cost[5 * lb + r], true);
                }
            }
        }
        let has_bottom = f.z == 0 || f.cells().any(|c| asm.occupied([c[0], c[1], c[2] - 1]));
        lp.max_col
            .push(has_bottom.then(|| cols.push(Vec::new(), cost_max, true)));
    }
    lp.drags = vec![Vec::new(); nb];

    // Knob connections, seen from the upper brick.
    let mut links = Vec::new();
    for (lb, &g) in bricks.iter().enumerate() {
        let b = &asm.bricks()[g];
        for c in b.footprint.cells() {
            let lower = if c[2] == 0 {
                None
            } else {
                match asm.occupant([c[0], c[1], c[2] - 1]) {
                    Some(o) => Some(to_local(o)),
                    None => continue,
                }
            };
            links.push(StudLink {
                lower,
                upper: lb,
                i: c[0],
                j: c[1],
                four_point: b.four_point,
            });
        }
    }
    let lever = |lb: usize, px: f64, py: f64| (px - centres[lb].0, py - centres[lb].1);
    for s in &links {
        let pts: &[(f64, f64)] = if s.four_point {
            &FOUR_POINTS
        } else {
            &THREE_POINTS
        };
        for &(dx, dy) in pts {
            let (px, py) = (s.i as f64 + dx, s.j as f64 + dy);
            // Support n pushes the upper brick up and the lower one down; the
            // drag f pulls the other way.
            let mut n_col = Vec::with_capacity(6);
            let mut f_col = Vec::with_capacity(6);
            let (lx, ly) = lever(s.upper, px, py);
            push_vertical(&mut n_col, 5 * s.upper, 1.0, lx, ly);
            push_vertical(&mut f_col, 5 * s.upper, -1.0, lx, ly);
            if let Some(lo) = s.lower {
                let (lx, ly) = lever(lo, px, py);
                push_vertical(&mut n_col, 5 * lo, -1.0, lx, ly);
                push_vertical(&mut f_col, 5 * lo, 1.0, lx, ly);
            }
            cols.push(n_col, 0.0, true);
            let fc = cols.push(f_col, cost_drag, true);
            lp.drags[s.upper].push(fc);
        }
        // Knob presses: one free variable per axis (positive: pushes the lower
        // brick towards +x / +y at its top face).
        let mut px_col = vec![(5 * s.upper + FX, -1.0), (5 * s.upper + TY, h)];
        let mut py_col = vec![(5 * s.upper + FY, -1.0), (5 * s.upper + TX, -h)];
        if let Some(lo) = s.lower {
            px_col.extend([(5 * lo + FX, 1.0), (5 * lo + TY, h)]);
            py_col.extend([(5 * lo + FY, 1.0), (5 * lo + TX, -h)]);
        }
        cols.push(px_col, 0.0, false);
        cols.push(py_col, 0.0, false);
    }

    // Side contacts between neighbours in a layer (compressive only).
    for (la, &g) in bricks.iter().enumerate() {
        let b = &asm.bricks()[g];
        for c in b.footprint.cells() {
            if let Some(o) = asm.occupant([c[0] + 1, c[1], c[2]]).filter(|&o| o != g) {
                let lo = to_local(o);
                cols.push(
                    vec![
                        (5 * lo + FX, 1.0),
                        (5 * lo + TY, -h),
                        (5 * la + FX, -1.0),
                        (5 * la + TY, h),
                    ],
                    0.0,
                    true,
                );
            }
            if let Some(o) = asm.occupant([c[0], c[1] + 1, c[2]]).filter(|&o| o != g) {
                let lo = to_local(o);
                cols.push(
                    vec![
                        (5 * lo + FY, 1.0),
                        (5 * lo + TX, h),
                        (5 * la + FY, -1.0),
                        (5 * la + TX, -h),
                    ],
                    0.0,
                    true,
                );
            }
        }
    }

    // Inequalities: every non-negative variable, then drag ≤ max drag.
    let n_eq = 5 * nb;
    let mut row = n_eq;
    for &c in &cols.nonneg {
        cols.entries[c].push((row, -1.0));
        row += 1;
    }
    for (lb, drags) in lp.drags.iter().enumerate() {
        if let Some(m) = lp.max_col[lb] {
            for &f in drags {
                cols.entries[f].push((row, 1.0));
                cols.entries[m].push((row, -1.0));
                row += 1;
            }
        }
    }
    lp.n = cols.len();
    lp.n_ineq = row - n_eq;
    let mut b = rhs;
    b.resize(row, 0.0);
    lp.b = b;
    lp.q = cols.cost;
    lp.a_cols = cols.entries;
    lp
}

/// The LP's columns as they are built: entries (row, value), costs, and
/// which columns are non-negative.
#[derive(Default)]
struct Columns {
    entries: Vec<Vec<(usize, f64)>>,
    cost: Vec<f64>,
    nonneg: Vec<usize>,
}

impl Columns {
    /// Adds a column; returns its index.
    fn push(&mut self, entries: Vec<(usize, f64)>, cost: f64, nonneg: bool) -> usize {
        let c = self.entries.len();
        self.entries.push(entries);
        self.cost.push(cost);
        if nonneg {
            self.nonneg.push(c);
        }
        c
    }

    fn len(&self) -> usize {
        self.entries.len()
    }
}

/// Adds an upward (`dir = 1`) or downward (`dir = -1`) unit force at lever
/// `(lx, ly)` studs to the balance rows starting at `base`.
fn push_vertical(col: &mut Vec<(usize, f64)>, base: usize, dir: f64, lx: f64, ly: f64) {
    col.push((base + FZ, dir));
    if ly != 0.0 {
        col.push((base + TX, dir * ly));
    }
    if lx != 0.0 {
        col.push((base + TY, -dir * lx));
    }
}

/// Weight of residuals (units of T, or T·stud) against the largest drag (units
/// of T) in the second LP: a residual fails a brick outright, so it must go
/// first wherever the optimal face allows.
const RESIDUAL_PENALTY: f64 = 1e4;

/// Solver outcome for one LP.
#[derive(Debug, Clone)]
pub(crate) struct LpSolution {
    pub x: Vec<f64>,
    pub obj: f64,
    /// Duals of the balance rows.
    pub z_eq: Vec<f64>,
}

fn settings() -> DefaultSettings<f64> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(200)
        // Refinement steps dominated the solve time; the golden cases and the
        // conformance suite hold without them.
        .iterative_refinement_enable(false)
        .build()
        .expect("static solver settings are valid")
}

/// Solves `lp`; `None` when Clarabel does not reach an optimum.
pub(crate) fn solve(lp: &Lp) -> Option<LpSolution> {
    let a = to_csc(&lp.a_cols, lp.n_eq + lp.n_ineq);
    let p = CscMatrix::zeros((lp.n, lp.n));
    let cones = [ZeroConeT(lp.n_eq), NonnegativeConeT(lp.n_ineq)];
    let mut solver = DefaultSolver::new(&p, &lp.q, &a, &lp.b, &cones, settings()).ok()?;
    solver.solve();
    match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => Some(LpSolution {
            x: solver.solution.x.clone(),
            obj: solver.solution.obj_val,
            z_eq: solver.solution.z[..lp.n_eq].to_vec(),
        }),
        _ => None,
    }
}

/// The second LP of the ties rule: over the optimal face of `lp` (whose
/// optimum is `opt`), minimise the largest drag, with residuals penalised.
pub(crate) fn min_max_drag(lp: &Lp, opt: f64) -> Option<LpSolution> {
    let mut tied = lp.clone();
    let t = tied.n;
    tied.n += 1;
    tied.a_cols.push(Vec::new());
    // Objective row: qᵀx ≤ opt + tolerance.
    let mut row = lp.n_eq + lp.n_ineq;
    for (c, &qc) in lp.q.iter().enumerate() {
        if qc != 0.0 {
            tied.a_cols[c].push((row, qc));
        }
    }
    tied.b.push(opt + 1e-7 * opt.abs().max(1e-3));
    row += 1;
    // Every drag ≤ t.
    for drags in &lp.drags {
        for &f in drags {
            tied.a_cols[f].push((row, 1.0));
            tied.a_cols[t].push((row, -1.0));
            tied.b.push(0.0);
            row += 1;
        }
    }
    tied.n_ineq = row - lp.n_eq;
    tied.q = vec![0.0; tied.n];
    tied.q[t] = 1.0;
    for &r in lp.residual_col.iter().flatten() {
        for c in r..r + 10 {
            tied.q[c] = RESIDUAL_PENALTY;
        }
    }
    let mut sol = solve(&tied)?;
    sol.x.truncate(lp.n);
    Some(sol)
}

/// Whether the optimum of a balanced LP (no residual columns) is also optimal
/// for the LP with residuals: every residual column's reduced cost is
/// non-negative, i.e. each balance row's dual is within its residual cost.
pub(crate) fn residuals_not_needed(lp: &Lp, sol: &LpSolution) -> bool {
    sol.z_eq
        .iter()
        .zip(&lp.row_cost)
        .all(|(z, c)| z.abs() <= c * (1.0 - 1e-6))
}

fn to_csc(cols: &[Vec<(usize, f64)>], m: usize) -> CscMatrix<f64> {
    let nnz: usize = cols.iter().map(Vec::len).sum();
    let mut colptr = Vec::with_capacity(cols.len() + 1);
    let mut rowval = Vec::with_capacity(nnz);
    let mut nzval = Vec::with_capacity(nnz);
    let mut buf: Vec<(usize, f64)> = Vec::new();
    colptr.push(0);
    for col in cols {
        buf.clear();
        buf.extend_from_slice(col);
        buf.sort_unstable_by_key(|e| e.0);
        for &(r, v) in &buf {
            rowval.push(r);
            nzval.push(v);
        }
        colptr.push(rowval.len());
    }
    CscMatrix::new(m, cols.len(), colptr, rowval, nzval)
}

/// The previous analysis (Clarabel, the balanced LP first, the ties rule as a
/// second LP over `cᵀx ≤ opt + 1e-7·|opt|`), kept to count how often its
/// verdict differs from the exact one.
pub fn previous_analysis(asm: &Assembly, k: &Constants) -> super::Analysis {
    use super::{Failure, CAPACITY_TOLERANCE, RESIDUAL_TOLERANCE, TIE_THRESHOLD};
    const NAMES: [&str; 5] = ["Fx", "Fy", "Fz", "Tx", "Ty"];
    let score = |lp: &Lp, x: &[f64]| -> Vec<(f64, Option<Failure>)> {
        (0..lp.residual_col.len())
            .map(|lb| {
                let mut worst = (0.0, 0usize);
                if let Some(r0) = lp.residual_col[lb] {
                    for r in 0..5 {
                        let v = (x[r0 + r] - x[r0 + 5 + r]).abs();
                        if v > worst.0 {
                            worst = (v, r);
                        }
                    }
                }
                let drag = lp.drags[lb].iter().map(|&c| x[c]).fold(0.0, f64::max);
                if worst.0 > RESIDUAL_TOLERANCE {
                    let f = Failure::Unbalanced {
                        residual: worst.0,
                        equation: NAMES[worst.1],
                    };
                    (1.0, Some(f))
                } else if drag >= 1.0 - CAPACITY_TOLERANCE {
                    (1.0, Some(Failure::DragAtCapacity { drag_n: drag }))
                } else {
                    (drag.max(0.0), None)
                }
            })
            .collect()
    };
    let mut out = super::Analysis::empty();
    let grounded = asm.grounded();
    for comp in super::components(asm) {
        if comp.iter().all(|&b| asm.on_base(b)) {
            for &b in &comp {
                out.bricks.push(b);
                out.scores.push(0.0);
                out.failures.push(None);
            }
            continue;
        }
        let on_plate = comp.iter().any(|&b| asm.on_base(b));
        let mut solved = None;
        if comp.iter().all(|&b| grounded[b]) {
            let lp = build(asm, &comp, k, false);
            if let Some(sol) = solve(&lp) {
                if residuals_not_needed(&lp, &sol) {
                    solved = Some((lp, sol));
                }
            }
        }
        if solved.is_none() {
            let lp = build(asm, &comp, k, true);
            solved = solve(&lp).map(|sol| (lp, sol));
        }
        let Some((lp, sol)) = solved else {
            out.converged = false;
            for &b in &comp {
                out.bricks.push(b);
                out.scores.push(1.0);
                out.failures.push(Some(Failure::NotConverged));
            }
            continue;
        };
        let worst = |s: &[(f64, Option<Failure>)]| s.iter().map(|s| s.0).fold(0.0, f64::max);
        let mut scored = score(&lp, &sol.x);
        if worst(&scored) > TIE_THRESHOLD && on_plate {
            if let Some(tied) = min_max_drag(&lp, sol.obj) {
                let rescored = score(&lp, &tied.x);
                if worst(&rescored) <= TIE_THRESHOLD {
                    scored = rescored;
                    out.ties_broken = true;
                }
            }
        }
        for (&b, (s, f)) in comp.iter().zip(scored) {
            out.bricks.push(b);
            out.scores.push(s);
            out.failures.push(f);
        }
    }
    out
}

/// Clarabel's optimum of the full LP (residuals allowed), summed over the
/// components, in the LP's units; `None` when Clarabel does not converge.
#[cfg(test)]
pub(crate) fn optimum(asm: &Assembly, k: &Constants) -> Option<f64> {
    let precise = DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(500)
        .tol_gap_abs(1e-11)
        .tol_gap_rel(1e-11)
        .tol_feas(1e-11)
        .build()
        .expect("static solver settings are valid");
    let mut total = 0.0;
    for comp in super::components(asm) {
        let lp = build(asm, &comp, k, true);
        let a = to_csc(&lp.a_cols, lp.n_eq + lp.n_ineq);
        let p = CscMatrix::zeros((lp.n, lp.n));
        let cones = [ZeroConeT(lp.n_eq), NonnegativeConeT(lp.n_ineq)];
        let mut solver = DefaultSolver::new(&p, &lp.q, &a, &lp.b, &cones, precise.clone()).ok()?;
        solver.solve();
        if !matches!(solver.solution.status, SolverStatus::Solved) {
            return None;
        }
        total += solver.solution.obj_val;
    }
    Some(total)
}
