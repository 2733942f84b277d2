//! The Clarabel call, and brickplan's rule for ties between optimal force
//! distributions.
//!
//! **Ties rule.** The optimum of StableLego's LP is often not unique. When the
//! returned optimum fails (a score above [`TIE_THRESHOLD`]), a second LP
//! searches the optimal face (objective within a small tolerance of the
//! optimum) for the distribution with the smallest largest drag, residuals
//! penalised. If that distribution passes, the structure stands and its scores
//! are reported: a verdict never hangs on an arbitrary choice among equally
//! optimal distributions.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus,
    SupportedConeT::{NonnegativeConeT, ZeroConeT},
};

use super::model::Lp;

/// Weight of residuals (units of T, or T·stud) against the largest drag (units
/// of T) in the second LP: a residual fails a brick outright, so it must go
/// first wherever the optimal face allows.
const RESIDUAL_PENALTY: f64 = 1e4;

/// Scores above this trigger the ties rule (the mask's rejection threshold).
pub const TIE_THRESHOLD: f64 = 0.99;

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
