//! **S** — stable: after the step, every brick scores at most 0.99
//! ([`crate::stability::TIE_THRESHOLD`]) under StableLego's force model.
//!
//! [`check`] analyses the component the new brick joins. Searches revisit the
//! same components many times (after backtracking, across restarts, in
//! independent parts of a shape), so [`StabilityCache`] memoises the analysis
//! by the component's set of placements: the physics depends on nothing else,
//! so a hit is exact.

use std::collections::HashMap;

use super::Rejection;
use crate::env::BuildState;
use crate::placement::Placement;
use crate::stability::{small_component_of, Analysis, Analyzer, Failure};

/// Places `p` tentatively, analyses the component it joins, and takes it back.
/// Returns the analysis when the step passes. `p` must be collision-free.
pub fn check(
    state: &mut BuildState,
    p: &Placement,
    analyzer: &Analyzer,
) -> Result<Analysis, Rejection> {
    state.apply(*p);
    let new = state.assembly.len() - 1;
    let a = state.analyse_around(new, analyzer);
    state.undo();
    verdict(a, new)
}

fn verdict(a: Analysis, new: usize) -> Result<Analysis, Rejection> {
    if a.passes() {
        Ok(a)
    } else {
        let (brick, score) = a.weakest().unwrap_or((new, 1.0));
        Err(Rejection::Stability {
            brick,
            score,
            failure: a.failure_of(brick),
        })
    }
}

/// One memoised analysis, in the key's (sorted placement) order.
#[derive(Debug, Clone)]
struct Entry {
    scores: Vec<(f64, Option<Failure>)>,
    converged: bool,
    ties_broken: bool,
}

/// Memoised S checks, keyed by the placements of the component.
#[derive(Debug, Clone)]
pub struct StabilityCache {
    map: HashMap<Vec<Placement>, Entry>,
    /// Largest component memoised (larger ones are analysed every time).
    max_bricks: usize,
    /// Placements held by the keys.
    held: usize,
    /// Checks answered from the cache.
    pub hits: u64,
    /// Checks that ran the analysis.
    pub misses: u64,
}

/// Placements the keys may hold before the cache starts over (bounds its
/// memory: about 32 MB).
const CACHE_PLACEMENTS: usize = 2_000_000;

/// Components larger than this are not memoised: their key costs more to
/// build and hash than the warm re-solve it would save, and a growing model
/// rarely meets the same large component twice.
pub const MEMO_MAX_BRICKS: usize = 64;

impl Default for StabilityCache {
    fn default() -> Self {
        Self::with_max_bricks(MEMO_MAX_BRICKS)
    }
}

impl StabilityCache {
    /// An empty cache for components of up to [`MEMO_MAX_BRICKS`] bricks.
    pub fn new() -> Self {
        Self::default()
    }

    /// An empty cache for components of up to `max_bricks` bricks: for a
    /// caller that meets the same large structures again and again (the
    /// instruction steps' orders), where one analysis costs far more than
    /// the key.
    pub fn with_max_bricks(max_bricks: usize) -> Self {
        StabilityCache {
            map: HashMap::new(),
            max_bricks,
            held: 0,
            hits: 0,
            misses: 0,
        }
    }

    /// [`check`] through the cache.
    pub fn check(
        &mut self,
        state: &mut BuildState,
        p: &Placement,
        analyzer: &Analyzer,
    ) -> Result<Analysis, Rejection> {
        state.apply(*p);
        let new = state.assembly.len() - 1;
        let Some(comp) = small_component_of(&state.assembly, new, self.max_bricks) else {
            self.misses += 1;
            let a = state.analyse_around(new, analyzer);
            state.undo();
            return verdict(a, new);
        };
        let bricks = state.assembly.bricks();
        let mut keyed: Vec<(Placement, usize)> =
            comp.iter().map(|&b| (bricks[b].placement, b)).collect();
        keyed.sort_unstable();
        let key: Vec<Placement> = keyed.iter().map(|k| k.0).collect();
        let a = if let Some(e) = self.map.get(&key) {
            self.hits += 1;
            let mut rows: Vec<(usize, f64, Option<Failure>)> = keyed
                .iter()
                .zip(&e.scores)
                .map(|(&(_, b), &(s, f))| (b, s, f))
                .collect();
            rows.sort_unstable_by_key(|r| r.0);
            Analysis {
                bricks: rows.iter().map(|r| r.0).collect(),
                scores: rows.iter().map(|r| r.1).collect(),
                failures: rows.iter().map(|r| r.2).collect(),
                converged: e.converged,
                ties_broken: e.ties_broken,
                lp_solves: 0,
            }
        } else {
            self.misses += 1;
            let a = state.analyse_around(new, analyzer);
            if a.interrupted() {
                // No verdict to remember.
                state.undo();
                return verdict(a, new);
            }
            let scores = keyed
                .iter()
                .map(|&(_, b)| {
                    let i = a.bricks.binary_search(&b).unwrap_or(0);
                    (a.scores[i], a.failures[i])
                })
                .collect();
            if self.held + key.len() > CACHE_PLACEMENTS {
                self.map.clear();
                self.held = 0;
            }
            self.held += key.len();
            self.map.insert(
                key,
                Entry {
                    scores,
                    converged: a.converged,
                    ties_broken: a.ties_broken,
                },
            );
            a
        };
        state.undo();
        verdict(a, new)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::brick::{Inventory, Library};
    use crate::grid::{Dims, Shape};

    /// A 6×2×3 block to build with a 1x1 on the plate at its corner; the
    /// library and the 1x1's kind.
    fn a_1x1_on_the_plate() -> (Library, BuildState, usize) {
        let lib = Library::standard();
        let d = Dims::new(6, 2, 3).unwrap();
        let cells: Vec<_> = (0..6)
            .flat_map(|x| (0..2).flat_map(move |y| (0..3).map(move |z| [x, y, z])))
            .collect();
        let shape = Shape::new("s", d, &cells).unwrap();
        let mut state = BuildState::new(lib.clone(), shape, Inventory::paper(&lib), 60);
        let k11 = lib.index_of(10).unwrap();
        state.apply(Placement::new(&lib, k11, 0, 0, 0, 0));
        (lib, state, k11)
    }

    #[test]
    fn cached_checks_agree_with_fresh_ones() {
        let (lib, mut state, k11) = a_1x1_on_the_plate();
        let an = Analyzer::new();
        let k14 = lib.index_of(5).unwrap();
        let mut cache = StabilityCache::new();
        // A cantilever that fails and a stacked brick that passes, each twice.
        let bad = Placement::new(&lib, k14, 0, 0, 1, 1);
        let good = Placement::new(&lib, k11, 0, 0, 1, 0);
        for p in [bad, good, bad, good] {
            let fresh = check(&mut state, &p, &an);
            let cached = cache.check(&mut state, &p, &an);
            match (fresh, cached) {
                (Ok(a), Ok(b)) => {
                    assert_eq!(a.bricks, b.bricks);
                    assert_eq!(a.scores, b.scores);
                }
                (Err(a), Err(b)) => assert_eq!(a, b),
                (a, b) => panic!("{a:?} vs {b:?}"),
            }
        }
        assert_eq!((cache.hits, cache.misses), (2, 2));
    }

    #[test]
    fn an_analysis_cut_short_is_not_remembered() {
        let (lib, mut state, k11) = a_1x1_on_the_plate();
        let good = Placement::new(&lib, k11, 0, 0, 1, 0);
        let mut cache = StabilityCache::new();
        let stopped = Analyzer::new().interrupted_by(crate::stability::Interrupt::when(|| true));
        let cut = cache.check(&mut state, &good, &stopped).unwrap_err();
        assert!(cut.cut_short(), "{cut:?}");
        // Asked again without the limit: analysed (a miss), and it passes.
        assert!(cache.check(&mut state, &good, &Analyzer::new()).is_ok());
        assert_eq!((cache.hits, cache.misses), (0, 2));
        assert!(cache.check(&mut state, &good, &Analyzer::new()).is_ok());
        assert_eq!((cache.hits, cache.misses), (1, 2));
    }
}
