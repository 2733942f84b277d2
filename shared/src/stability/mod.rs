//! StableLego's stability analysis as a linear programme, solved exactly by
//! brickplan's own warm-started simplex (pure Rust, so the page runs it too).
//!
//! `Analyzer::analyse(&Assembly) -> Analysis`: per brick a score `v ∈ [0, 1]`
//! (largest bottom drag over the capacity `T`, or 1 when the brick cannot be
//! balanced or a drag reaches `T`), the weakest brick and why it fails.
//!
//! - [`model`]: the LP of an assembly ([`ForceModel`]), which grows and
//!   shrinks brick by brick; pushing a brick re-optimises from the previous
//!   optimum (a physical start for the new brick, then dual and primal
//!   simplex pivots), popping one restores the previous optimum exactly.
//!   [`Analyzer`] is a one-off cold analysis over a fresh model (a physical
//!   basis for the whole structure, factorised once).
//! - `simplex`: the bounded primal and dual simplex over a growable LP, with
//!   an undo journal; `lu`: the sparse LU of its basis, product-form updates
//!   and hypersparse solves.
//! - The ties rule (in [`model`]): when an optimum fails, the optimal face
//!   (every column of positive reduced cost held at its bound) is searched
//!   for the least residual and then the smallest largest drag.
//!
//! The LP decomposes exactly into the connected components of the contact
//! graph (knob connections and side contacts; the base plate is not a node,
//! since it supplies any force): an analysis reads the component of a brick.

#[cfg(test)]
mod cross_check;
mod lu;
mod model;
#[cfg(any(test, feature = "reference"))]
#[doc(hidden)]
pub mod reference;
mod simplex;

pub use model::{Constants, ForceModel, FOUR_POINTS, THREE_POINTS};

/// Scores above this fail the mask (and trigger the ties rule).
pub const TIE_THRESHOLD: f64 = 0.99;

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
    /// The analysis was cut short by its [`Interrupt`] (a time limit or a
    /// cancel) before it reached an optimum: no verdict.
    TimeLimit,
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
            Failure::TimeLimit => write!(f, "the analysis was cut short by the time limit"),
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
    /// An analysis of no bricks, to be filled component by component.
    pub(crate) fn empty() -> Self {
        Analysis {
            bricks: Vec::new(),
            scores: Vec::new(),
            failures: Vec::new(),
            converged: true,
            ties_broken: false,
            lp_solves: 0,
        }
    }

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

    /// Whether the analysis was cut short by its interrupt (no verdict: it
    /// neither passes nor may be remembered as failing).
    pub fn interrupted(&self) -> bool {
        self.failures
            .iter()
            .any(|f| matches!(f, Some(Failure::TimeLimit)))
    }
}

/// What an analysis asks, every few simplex pivots, to know whether it must
/// stop: a time limit or a cancel reaches inside a long LP this way (see
/// [`crate::plan::Budget::interrupt`]). The default never interrupts. The
/// shared crate has no clock: the edge that owns the deadline supplies the
/// test.
#[derive(Clone, Default)]
pub struct Interrupt(Option<std::sync::Arc<dyn Fn() -> bool + Send + Sync>>);

impl Interrupt {
    /// Never interrupts.
    pub fn never() -> Self {
        Interrupt(None)
    }

    /// Interrupts once `stop` answers true (it is asked every few pivots, so
    /// it must be cheap: a clock read, an atomic flag).
    pub fn when(stop: impl Fn() -> bool + Send + Sync + 'static) -> Self {
        Interrupt(Some(std::sync::Arc::new(stop)))
    }

    /// Whether the analysis must stop now.
    pub fn now(&self) -> bool {
        self.0.as_ref().is_some_and(|f| f())
    }

    /// Whether this interrupt can ever stop anything.
    pub fn is_never(&self) -> bool {
        self.0.is_none()
    }
}

impl std::fmt::Debug for Interrupt {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(if self.0.is_some() {
            "Interrupt(when)"
        } else {
            "Interrupt(never)"
        })
    }
}

/// Runs the analysis with a set of physical constants.
#[derive(Debug, Clone, Default)]
pub struct Analyzer {
    /// The model's constants.
    pub constants: Constants,
    /// Asked inside the simplex: an analysis it stops answers
    /// [`Failure::TimeLimit`] for the bricks it did not finish.
    pub interrupt: Interrupt,
}

impl Analyzer {
    /// An analyzer with StableLego's constants.
    pub fn new() -> Self {
        Analyzer::default()
    }

    /// The same analyzer, interrupted by `interrupt` (a planner's budget).
    pub fn interrupted_by(&self, interrupt: Interrupt) -> Self {
        Analyzer {
            constants: self.constants,
            interrupt,
        }
    }

    /// Analyses every brick of `asm` (a cold solve: the bricks are added to
    /// a fresh model and the LP is optimised once).
    pub fn analyse(&self, asm: &Assembly) -> Analysis {
        let mut m = ForceModel::new(self.constants, false);
        m.set_interrupt(self.interrupt.clone());
        for b in 0..asm.len() {
            m.push(b);
        }
        m.analyse_all(asm)
    }

    /// Analyses only the component that contains brick `b` (the rest of the
    /// assembly does not feel it).
    pub fn analyse_around(&self, asm: &Assembly, b: usize) -> Analysis {
        self.analyse_component(asm, component_of(asm, b))
    }

    /// Analyses one component (sorted brick indices, as [`component_of`] returns).
    pub fn analyse_component(&self, asm: &Assembly, comp: Vec<usize>) -> Analysis {
        if comp.iter().all(|&b| asm.on_base(b)) {
            // Every brick rests on its own studs on the plate.
            let n = comp.len();
            return Analysis {
                bricks: comp,
                scores: vec![0.0; n],
                failures: vec![None; n],
                converged: true,
                ties_broken: false,
                lp_solves: 0,
            };
        }
        let mut m = ForceModel::new(self.constants, false);
        m.set_interrupt(self.interrupt.clone());
        for &b in &comp {
            m.push(b);
        }
        m.analyse_all(asm)
    }
}

fn flood(asm: &Assembly, start: usize, seen: &mut [bool]) -> Vec<usize> {
    let mut comp = vec![start];
    seen[start] = true;
    let mut stack = vec![start];
    while let Some(b) = stack.pop() {
        for &o in asm.contacts(b) {
            let o = o as usize;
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

/// The component containing brick `b`, sorted, when it has at most `limit`
/// bricks (the search stops as soon as it finds more).
pub fn small_component_of(asm: &Assembly, b: usize, limit: usize) -> Option<Vec<usize>> {
    // Membership by a linear scan while the component is small (no
    // allocation the size of the assembly for the planner's many small
    // components), by a bit per brick once it is not (the scan would make
    // a large component quadratic).
    const SCAN: usize = 32;
    let mut comp = vec![b];
    let mut seen: Vec<bool> = Vec::new();
    let mut stack = vec![b];
    while let Some(c) = stack.pop() {
        for &o in asm.contacts(c) {
            let o = o as usize;
            let known = if seen.is_empty() {
                comp.contains(&o)
            } else {
                seen[o]
            };
            if !known {
                if comp.len() == limit {
                    return None;
                }
                comp.push(o);
                stack.push(o);
                if !seen.is_empty() {
                    seen[o] = true;
                } else if comp.len() > SCAN {
                    seen = vec![false; asm.len()];
                    for &m in &comp {
                        seen[m] = true;
                    }
                }
            }
        }
    }
    comp.sort_unstable();
    Some(comp)
}
