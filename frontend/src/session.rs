//! What the app shows, independent of the GUI toolkit (so it is tested
//! natively): the embedded example shapes, a plan made in the page with the
//! shared crate, and the bricks visible at a given step and layer.

use brickplan_shared::brick::{Inventory, Library, Rgb};
use brickplan_shared::env::{State, DEFAULT_MAX_STEPS};
use brickplan_shared::format::{parse, shape::read_shape};
use brickplan_shared::grid::Shape;
use brickplan_shared::mask::Mask;
use brickplan_shared::placement::Placement;
use brickplan_shared::plan::search::SearchPlanner;
use brickplan_shared::plan::{NodeBudget, Planner};

/// The example shapes compiled into the app.
pub const EXAMPLES: [(&str, &str); 6] = [
    ("stairs", include_str!("../../assets/shapes/stairs.json")),
    ("arch", include_str!("../../assets/shapes/arch.json")),
    ("bridge", include_str!("../../assets/shapes/bridge.json")),
    (
        "mushroom",
        include_str!("../../assets/shapes/mushroom.json"),
    ),
    ("gate", include_str!("../../assets/shapes/gate.json")),
    ("table", include_str!("../../assets/shapes/table.json")),
];

/// Search nodes the in-page planner may expand (the browser has no clock in the core).
pub const NODE_BUDGET: u64 = 20_000;

/// One cell of a layer view.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CellView {
    /// A target voxel not built yet.
    Todo,
    /// Built by the brick of this step, drawn in its kind's colour.
    Brick {
        /// Step index.
        step: usize,
        /// Display colour.
        colour: Rgb,
    },
}

/// The app's state.
#[derive(Debug, Clone)]
pub struct Session {
    /// The library (standard kinds).
    pub library: Library,
    /// The example shapes.
    pub shapes: Vec<Shape>,
    /// Index of the shape shown.
    pub current: usize,
    /// The mask the planner uses.
    pub mask: Mask,
    /// The plan of the current shape, once made.
    pub plan: Option<Vec<Placement>>,
    /// The weakest brick's score after each step.
    pub scores: Vec<Option<f64>>,
    /// Why planning failed, if it did.
    pub error: Option<String>,
}

impl Default for Session {
    fn default() -> Self {
        Session::new()
    }
}

impl Session {
    /// Loads the embedded shapes.
    pub fn new() -> Self {
        let library = Library::standard();
        let shapes = EXAMPLES
            .iter()
            .filter_map(|(_, text)| read_shape(&parse(text).ok()?, &library).ok())
            .collect();
        Session {
            library,
            shapes,
            current: 0,
            mask: Mask::Full,
            plan: None,
            scores: Vec::new(),
            error: None,
        }
    }

    /// The shape shown.
    pub fn shape(&self) -> &Shape {
        &self.shapes[self.current]
    }

    /// Shows shape `i` (forgetting the plan).
    pub fn select(&mut self, i: usize) {
        if i < self.shapes.len() && i != self.current {
            self.current = i;
            self.plan = None;
            self.scores.clear();
            self.error = None;
        }
    }

    /// Plans the current shape in the page.
    pub fn plan(&mut self) {
        let state = State::new(
            self.library.clone(),
            self.shape().clone(),
            Inventory::paper(&self.library),
            DEFAULT_MAX_STEPS,
        );
        let mut planner = SearchPlanner::new(self.mask, 0);
        match planner.plan(state, &mut NodeBudget(NODE_BUDGET)) {
            Ok(o) => {
                self.plan = Some(o.steps);
                self.scores = o.step_scores;
                self.error = None;
            }
            Err(e) => {
                self.plan = None;
                self.scores.clear();
                self.error = Some(e.to_string());
            }
        }
    }

    /// Layer `z` after the first `steps` steps, row by row (y outer, x inner).
    pub fn layer(&self, z: u32, steps: usize) -> Vec<Vec<Option<CellView>>> {
        let d = self.shape().dims();
        let mut grid = vec![vec![None; d.x as usize]; d.y as usize];
        for c in self.shape().voxels.iter().filter(|c| c[2] == z) {
            grid[c[1] as usize][c[0] as usize] = Some(CellView::Todo);
        }
        for (step, p) in self.plan.iter().flatten().take(steps).enumerate() {
            let f = p.footprint(&self.library);
            if f.z != z {
                continue;
            }
            let colour = self.library.kind(p.kind).colour;
            for c in f.cells() {
                grid[c[1] as usize][c[0] as usize] = Some(CellView::Brick { step, colour });
            }
        }
        grid
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plans_an_embedded_shape_and_shows_its_layers() {
        let mut s = Session::new();
        assert_eq!(s.shapes.len(), EXAMPLES.len());
        s.select(1);
        s.plan();
        let steps = s.plan.as_ref().expect("the arch plans in the page").len();
        let top = s.shape().dims().z - 1;
        let before = s.layer(top, 0);
        assert!(before
            .iter()
            .flatten()
            .all(|c| !matches!(c, Some(CellView::Brick { .. }))));
        let after = s.layer(top, steps);
        assert!(after
            .iter()
            .flatten()
            .all(|c| !matches!(c, Some(CellView::Todo))));
    }
}
