//! StableLego's force model for one connected component, as LP rows and columns.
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
