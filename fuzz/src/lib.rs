//! What the planner-driven targets share: a node budget and a tiny shape
//! read from fuzz bytes.

use brickplan_shared::grid::{Dims, Shape};
use brickplan_shared::plan::Budget;

/// A budget of search nodes.
pub struct Nodes(pub u32);

impl Budget for Nodes {
    fn exhausted(&mut self) -> bool {
        self.0 = self.0.saturating_sub(1);
        self.0 == 0
    }
}

/// A workspace of at most 4×4×3 picked by `a` and `b`, its voxels one bit
/// each of `bits` (cell-index order); `None` when no voxel is set.
pub fn tiny_shape(a: u8, b: u8, bits: &[u8]) -> Option<Shape> {
    let (x, y, z) = (
        u32::from(a % 4) + 1,
        u32::from(a / 4 % 4) + 1,
        u32::from(b % 3) + 1,
    );
    let dims = Dims::new(x, y, z).ok()?;
    let cells: Vec<[u32; 3]> = (0..x * y * z)
        .map(|i| [i % x, i / x % y, i / (x * y)])
        .enumerate()
        .filter(|(i, _)| bits.get(i / 8).is_some_and(|byte| byte >> (i % 8) & 1 == 1))
        .map(|(_, c)| c)
        .collect();
    if cells.is_empty() {
        return None;
    }
    Shape::new("fuzz", dims, &cells).ok()
}
