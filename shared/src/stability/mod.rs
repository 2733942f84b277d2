//! StableLego's stability analysis as a linear programme solved by Clarabel.
//!
//! `Analyzer::analyse(&Assembly) -> Analysis`: per brick a score `v ∈ [0, 1]`
//! (largest bottom drag over the capacity `T`, or 1 when the brick cannot be
//! balanced or a drag reaches `T`), the weakest brick and why it fails.
//!
//! The LP decomposes exactly into the connected components of the contact
//! graph (knob connections and side contacts; the base plate is not a node,
//! since it supplies any force), so each component is its own small LP, and
//! [`Analyzer::analyse_around`] re-solves only the component a new brick joins.
//! A component that lies wholly on the base plate needs no LP: every brick
//! rests on its own studs and scores 0. A component whose bricks all hang on
//! the plate through knob connections is first solved without residual
//! columns (the *balanced* LP, a third smaller); the duals of its balance rows
//! certify whether that optimum is also the full LP's, and only when they do
//! not is the full LP solved.

mod model;
mod solve;

pub use model::{Constants, FOUR_POINTS, THREE_POINTS};
pub use solve::TIE_THRESHOLD;

use crate::assembly::Assembly;

/// Residuals larger than this (in units of `T`, and `T`·stud for torques)
/// count as non-zero: the brick cannot be balanced.
pub const RESIDUAL_TOLERANCE: f64 = 1e-6;

/// A drag within this fraction of the capacity reaches it (StableLego's
/// `T − f ≤ 0`, with room for the solver's tolerance: a drag of exactly `T` is
/// a common optimum, e.g. a 200 g weight cantilevered over two studs).
pub const CAPACITY_TOLERANCE: f64 = 1e-6;

/// Why a brick scores 1 (or above the tie threshold).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Failure {
    /// Forces and torques cannot balance: the largest residual, in N (or N·m
    /// for a torque).
    Unbalanced {
        /// Largest absolute residual.
        residual: f64,
        /// Which balance: `"Fx"`, `"Fy"`, `"Fz"`, `"Tx"` or `"Ty"`.
        equation: &'static str,
    },
    /// A bottom contact drags with this force (N), at or above the tie threshold of `T`.
    DragAtCapacity {
        /// The largest drag, N.
        drag_n: f64,
    },
    /// The solver did not reach an optimum for this brick's component.
    NotConverged,
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Failure::Unbalanced { residual, equation } => {
                write!(f, "unbalanced ({equation} residual {residual:.3e})")
            }
            Failure::DragAtCapacity { drag_n } => {
                write!(f, "drag {drag_n:.4} N at the knob capacity")
            }
            Failure::NotConverged => write!(f, "the solver did not converge"),
        }
    }
}

/// The result of an analysis, for the bricks it covers.
#[derive(Debug, Clone, PartialEq)]
pub struct Analysis {
    /// Indices (into the assembly) of the bricks analysed, ascending.
    pub bricks: Vec<usize>,
    /// Score per analysed brick, aligned with `bricks`.
    pub scores: Vec<f64>,
    /// Why a brick fails, aligned with `bricks`; `None` for a brick below the tie threshold.
    pub failures: Vec<Option<Failure>>,
    /// Whether every LP reached an optimum.
    pub converged: bool,
    /// Whether the ties rule replaced a failing optimum by a passing one.
    pub ties_broken: bool,
    /// Number of LPs solved.
    pub lp_solves: usize,
}

impl Analysis {
    /// The largest score (0 for an empty assembly).
    pub fn max_score(&self) -> f64 {
        self.scores.iter().copied().fold(0.0, f64::max)
    }

    /// The weakest brick (assembly index) and its score.
    pub fn weakest(&self) -> Option<(usize, f64)> {
        let mut best: Option<(usize, f64)> = None;
        for (&b, &s) in self.bricks.iter().zip(&self.scores) {
            if best.is_none_or(|(_, bs)| s > bs) {
                best = Some((b, s));
            }
        }
        best
    }

    /// Score of assembly brick `b`, if it was analysed.
    pub fn score_of(&self, b: usize) -> Option<f64> {
        self.bricks.binary_search(&b).ok().map(|i| self.scores[i])
    }

    /// Failure of assembly brick `b`, if any.
    pub fn failure_of(&self, b: usize) -> Option<Failure> {
        self.bricks
            .binary_search(&b)
            .ok()
            .and_then(|i| self.failures[i])
    }

    /// StableLego's verdict: every score below 1 and the solver converged.
    pub fn stable(&self) -> bool {
        self.converged && self.max_score() < 1.0
    }

    /// The mask's verdict: every score at most [`TIE_THRESHOLD`] and the solver converged.
    pub fn passes(&self) -> bool {
        self.converged && self.max_score() <= TIE_THRESHOLD
    }
}

/// Runs the analysis with a set of physical constants.
#[derive(Debug, Clone, Default)]
pub struct Analyzer {
    /// The model's constants.
    pub constants: Constants,
}

impl Analyzer {
    /// An analyzer with StableLego's constants.
    pub fn new() -> Self {
        Analyzer::default()
    }

    /// Analyses every brick of `asm`.
    pub fn analyse(&self, asm: &Assembly) -> Analysis {
        let comps = components(asm);
        self.analyse_components(asm, comps)
    }

    /// Analyses only the component that contains brick `b` (the rest of the
    /// assembly does not feel it). Used by the mask after each placement.
    pub fn analyse_around(&self, asm: &Assembly, b: usize) -> Analysis {
        let comp = component_of(asm, b);
        self.analyse_components(asm, vec![comp])
    }

    /// Analyses one component (sorted brick indices, as [`component_of`] returns).
    pub fn analyse_component(&self, asm: &Assembly, comp: Vec<usize>) -> Analysis {
        self.analyse_components(asm, vec![comp])
    }

    fn analyse_components(&self, asm: &Assembly, comps: Vec<Vec<usize>>) -> Analysis {
        let mut out = Analysis {
            bricks: Vec::new(),
            scores: Vec::new(),
            failures: Vec::new(),
            converged: true,
            ties_broken: false,
            lp_solves: 0,
        };
        let mut rows: Vec<(usize, f64, Option<Failure>)> = Vec::new();
        let grounded = asm.grounded();
        for comp in comps {
            if comp.iter().all(|&b| asm.on_base(b)) {
                rows.extend(comp.iter().map(|&b| (b, 0.0, None)));
                continue;
            }
            let on_plate = comp.iter().any(|&b| asm.on_base(b));
            // When every brick hangs on the plate through knob connections,
            // every brick can be balanced (3 or 4 contact points and two
            // presses per stud transmit any wrench), so the balanced LP, without
            // residual columns, is feasible. Its optimum is the full LP's when
            // no balance row's dual exceeds its residual cost; otherwise, and
            // for components that do not hang on the plate, solve the full LP.
            let mut solved = None;
            if comp.iter().all(|&b| grounded[b]) {
                let lp = model::build(asm, &comp, &self.constants, false);
                out.lp_solves += 1;
                if let Some(sol) = solve::solve(&lp) {
                    if solve::residuals_not_needed(&lp, &sol) {
                        solved = Some((lp, sol));
                    }
                }
            }
            if solved.is_none() {
                let lp = model::build(asm, &comp, &self.constants, true);
                out.lp_solves += 1;
                solved = solve::solve(&lp).map(|sol| (lp, sol));
            }
            let Some((lp, sol)) = solved else {
                out.converged = false;
                rows.extend(comp.iter().map(|&b| (b, 1.0, Some(Failure::NotConverged))));
                continue;
            };
            let worst = |s: &[(f64, Option<Failure>)]| s.iter().map(|s| s.0).fold(0.0, f64::max);
            let mut scored = self.score(&lp, &sol.x);
            if worst(&scored) > TIE_THRESHOLD && on_plate {
                out.lp_solves += 1;
                if let Some(tied) = solve::min_max_drag(&lp, sol.obj) {
                    let rescored = self.score(&lp, &tied.x);
                    if worst(&rescored) <= TIE_THRESHOLD {
                        scored = rescored;
                        out.ties_broken = true;
                    }
                }
            }
            rows.extend(comp.iter().zip(scored).map(|(&b, (s, f))| (b, s, f)));
        }
        rows.sort_unstable_by_key(|r| r.0);
        for (b, s, f) in rows {
            out.bricks.push(b);
            out.scores.push(s);
            out.failures.push(f);
        }
        out
    }

    /// Scores of the component's bricks (local order) from an LP solution.
    fn score(&self, lp: &model::Lp, x: &[f64]) -> Vec<(f64, Option<Failure>)> {
        const NAMES: [&str; 5] = ["Fx", "Fy", "Fz", "Tx", "Ty"];
        let k = &self.constants;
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
                    let unit = if worst.1 < 3 {
                        k.capacity_n
                    } else {
                        k.capacity_n * k.stud_pitch_m
                    };
                    let f = Failure::Unbalanced {
                        residual: worst.0 * unit,
                        equation: NAMES[worst.1],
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
}

/// Neighbours of brick `b` in the contact graph: bricks above, below and beside.
fn contact_neighbours(asm: &Assembly, b: usize, out: &mut Vec<usize>) {
    out.clear();
    let f = asm.bricks()[b].footprint;
    for c in f.cells() {
        if c[2] > 0 {
            out.extend(asm.occupant([c[0], c[1], c[2] - 1]));
        }
        out.extend(asm.occupant([c[0], c[1], c[2] + 1]));
        if c[0] > 0 {
            out.extend(asm.occupant([c[0] - 1, c[1], c[2]]));
        }
        if c[1] > 0 {
            out.extend(asm.occupant([c[0], c[1] - 1, c[2]]));
        }
        out.extend(asm.occupant([c[0] + 1, c[1], c[2]]));
        out.extend(asm.occupant([c[0], c[1] + 1, c[2]]));
    }
    out.retain(|&o| o != b);
}

fn flood(asm: &Assembly, start: usize, seen: &mut [bool]) -> Vec<usize> {
    let mut comp = vec![start];
    seen[start] = true;
    let mut stack = vec![start];
    let mut nb = Vec::new();
    while let Some(b) = stack.pop() {
        contact_neighbours(asm, b, &mut nb);
        for &o in &nb {
            if !seen[o] {
                seen[o] = true;
                comp.push(o);
                stack.push(o);
            }
        }
    }
    comp.sort_unstable();
    comp
}

/// The connected components of the contact graph, each sorted.
pub fn components(asm: &Assembly) -> Vec<Vec<usize>> {
    let mut seen = vec![false; asm.len()];
    let mut out = Vec::new();
    for b in 0..asm.len() {
        if !seen[b] {
            out.push(flood(asm, b, &mut seen));
        }
    }
    out
}

/// The component containing brick `b`, sorted.
pub fn component_of(asm: &Assembly, b: usize) -> Vec<usize> {
    let mut seen = vec![false; asm.len()];
    flood(asm, b, &mut seen)
}
