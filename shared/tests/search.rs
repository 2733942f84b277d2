//! The search planner on benchmark shapes whose stability decides the
//! decomposition of a lower layer: a cantilever added late overloads a brick
//! placed many steps earlier. Chronological backtracking spent millions of
//! nodes on these without a plan; backjumping to the overloaded brick finds
//! one in a few hundred. Every plan is replayed against the full mask.

use std::path::PathBuf;

use brickplan_shared::brick::{Inventory, Library};
use brickplan_shared::env::BuildState;
use brickplan_shared::format::parse;
use brickplan_shared::format::shape::read_shape;
use brickplan_shared::mask::{check_plan, Mask};
use brickplan_shared::plan::{search::SearchPlanner, NodeBudget, Planner};
use brickplan_shared::stability::Analyzer;

fn state(set: &str, name: &str) -> BuildState {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../assets/benchmarks")
        .join(set)
        .join(format!("{name}.shape.json"));
    let lib = Library::standard();
    let text = std::fs::read_to_string(&path).unwrap();
    let shape = read_shape(&parse(&text).unwrap(), &lib).unwrap();
    BuildState::new(lib.clone(), shape, Inventory::paper(&lib), 60)
}

fn plans_within(set: &str, name: &str, nodes: u64) {
    let start = state(set, name);
    let outcome = SearchPlanner::new(Mask::Full, 0)
        .plan(start.clone(), &mut NodeBudget(nodes))
        .unwrap_or_else(|e| panic!("{name}: {e}"));
    let check = check_plan(start, &outcome.steps, Mask::Full, &Analyzer::new());
    assert!(check.fault.is_none(), "{name}: {:?}", check.fault);
    // The scores the planner reports are those of the replay.
    assert_eq!(outcome.step_scores.len(), outcome.steps.len(), "{name}");
    for (s, c) in outcome.step_scores.iter().zip(&check.steps) {
        let (a, b) = (s.unwrap(), c.max_score.unwrap());
        assert!((a - b).abs() < 1e-6, "{name}: {a} vs {b}");
    }
    // S ran lazily: fewer LPs than search nodes.
    assert!(
        outcome.lp_solves < outcome.nodes.max(1) + outcome.steps.len() as u64,
        "{name}: {} LPs for {} nodes",
        outcome.lp_solves,
        outcome.nodes
    );
}

#[test]
fn cantilever_on_a_weak_root_backjumps_to_the_root() {
    plans_within("selfsup", "selfsup_112", 5_000);
}

/// Found by backjumping or by the restarts' ranking noise (each alone suffices).
#[test]
fn overloaded_column_plans_within_a_small_budget() {
    plans_within("selfsup", "selfsup_069", 5_000);
}

/// The underside of a top-layer cantilever has one brick that reaches it from
/// below and several that hang from the layer above: deferring it first
/// finds a plan at once, where trying that one brick first spent a million
/// nodes in its subtree.
#[test]
fn a_cantilever_underside_is_left_for_the_layer_above() {
    plans_within("selfsup", "selfsup_125", 5_000);
}

/// A prior orders the candidates instead of the hand-made rank (which
/// prefers large bricks): one that scores small bricks highest yields a
/// plan of more, smaller bricks, and the plan still passes the full mask.
#[test]
fn a_learnt_prior_orders_the_candidates() {
    use brickplan_shared::learn::features::FEATURES;
    use brickplan_shared::learn::network::{GeneralistNet, GENERALIST_HIDDEN};
    let start = state("selfsup", "selfsup_045");
    let plain = SearchPlanner::new(Mask::Full, 0)
        .plan(start.clone(), &mut NodeBudget(100_000))
        .unwrap();
    // logit = 10·tanh(2·tanh(−4·area/16)): the smaller, the better.
    let mut net = GeneralistNet::new(0);
    net.fc1.w.w.iter_mut().for_each(|w| *w = 0.0);
    net.fc2.w.w.iter_mut().for_each(|w| *w = 0.0);
    net.pi.w.w.iter_mut().for_each(|w| *w = 0.0);
    net.fc1.w.w[2] = -4.0;
    net.fc2.w.w[0] = 2.0;
    net.pi.w.w[0] = 10.0;
    assert_eq!(net.fc1.inputs, FEATURES);
    assert_eq!(net.fc2.inputs, GENERALIST_HIDDEN[0]);
    let mut planner = SearchPlanner::new(Mask::Full, 0);
    planner.prior = Some(std::sync::Arc::new(net));
    let small = planner
        .plan(start.clone(), &mut NodeBudget(100_000))
        .unwrap();
    let check = check_plan(start, &small.steps, Mask::Full, &Analyzer::new());
    assert!(check.fault.is_none(), "{:?}", check.fault);
    assert!(
        small.steps.len() > plain.steps.len(),
        "{} bricks with the prior, {} without",
        small.steps.len(),
        plain.steps.len()
    );
}
