//! The workspace grid: dimensions, cells, voxel sets and the target shape.

use std::collections::BTreeMap;

use crate::error::{Error, Result};

/// The largest workspace side the model accepts, on every axis.
pub const MAX_SIDE: u32 = 128;

/// A cell `(x, y, z)`: studs along x and y, brick layers along z.
pub type Cell = [u32; 3];

/// Workspace size `X × Y × Z`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Dims {
    /// Studs along x.
    pub x: u32,
    /// Studs along y.
    pub y: u32,
    /// Layers along z.
    pub z: u32,
}

/// A workspace side outside `1..=MAX_SIDE`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("expected 1..={MAX_SIDE}, got {value}")]
pub struct SideOutOfRange {
    /// The axis: 0 = x, 1 = y, 2 = z.
    pub axis: usize,
    /// The side that was asked for.
    pub value: u32,
}

impl SideOutOfRange {
    /// The error of a document whose `path` holds the size (`size` → `size[2]`).
    pub fn at(self, path: &str) -> Error {
        Error::range(format!("{path}[{}]", self.axis), self.to_string())
    }
}

impl Dims {
    /// Checked dimensions.
    pub fn new(x: u32, y: u32, z: u32) -> Result<Self, SideOutOfRange> {
        for (value, axis) in [(x, 0), (y, 1), (z, 2)] {
            if value == 0 || value > MAX_SIDE {
                return Err(SideOutOfRange { axis, value });
            }
        }
        Ok(Dims { x, y, z })
    }

    /// Number of cells.
    pub fn volume(&self) -> usize {
        self.x as usize * self.y as usize * self.z as usize
    }

    /// Whether `c` lies inside.
    pub fn contains(&self, c: Cell) -> bool {
        c[0] < self.x && c[1] < self.y && c[2] < self.z
    }

    /// Flat index of a cell that lies inside (x fastest).
    #[inline]
    pub fn index(&self, c: Cell) -> usize {
        (c[2] as usize * self.y as usize + c[1] as usize) * self.x as usize + c[0] as usize
    }

    /// The cell of a flat index.
    pub fn cell(&self, i: usize) -> Cell {
        let x = (i % self.x as usize) as u32;
        let r = i / self.x as usize;
        let y = (r % self.y as usize) as u32;
        let z = (r / self.y as usize) as u32;
        [x, y, z]
    }
}

/// A set of cells of a workspace, stored as a bitset.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct VoxelSet {
    dims: Dims,
    words: Vec<u64>,
    len: usize,
}

impl VoxelSet {
    /// The empty set.
    pub fn new(dims: Dims) -> Self {
        VoxelSet {
            dims,
            words: vec![0; dims.volume().div_ceil(64)],
            len: 0,
        }
    }

    /// The workspace.
    pub fn dims(&self) -> Dims {
        self.dims
    }

    /// Number of cells in the set.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the set is empty.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Whether `c` is in the set (cells outside the workspace never are).
    #[inline]
    pub fn contains(&self, c: Cell) -> bool {
        self.dims.contains(c) && self.contains_index(self.dims.index(c))
    }

    /// Whether flat index `i` is in the set.
    #[inline]
    pub fn contains_index(&self, i: usize) -> bool {
        self.words[i / 64] >> (i % 64) & 1 == 1
    }

    /// Adds `c` (inside the workspace); returns whether it was new.
    pub fn insert(&mut self, c: Cell) -> bool {
        let i = self.dims.index(c);
        let (w, b) = (i / 64, 1u64 << (i % 64));
        let new = self.words[w] & b == 0;
        self.words[w] |= b;
        self.len += new as usize;
        new
    }

    /// Removes `c`; returns whether it was present.
    pub fn remove(&mut self, c: Cell) -> bool {
        if !self.dims.contains(c) {
            return false;
        }
        let i = self.dims.index(c);
        let (w, b) = (i / 64, 1u64 << (i % 64));
        let had = self.words[w] & b != 0;
        self.words[w] &= !b;
        self.len -= had as usize;
        had
    }

    /// The cells in flat-index order (z, then y, then x).
    pub fn iter(&self) -> impl Iterator<Item = Cell> + '_ {
        self.words.iter().enumerate().flat_map(move |(w, &bits)| {
            let mut bits = bits;
            std::iter::from_fn(move || {
                if bits == 0 {
                    return None;
                }
                let t = bits.trailing_zeros() as usize;
                bits &= bits - 1;
                Some(self.dims.cell(w * 64 + t))
            })
        })
    }
}

/// The target: a named voxel set in a workspace.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Shape {
    /// Name, carried into plans.
    pub name: String,
    /// The cells to fill.
    pub voxels: VoxelSet,
    /// Colours painted on its voxels (none by default): they colour the
    /// plan's bricks and its exports, never what can be built.
    pub paint: Paint,
}

impl Shape {
    /// A shape from a list of cells; errors name `voxels[i]` for cells outside
    /// the workspace or listed twice, and reject an empty list.
    pub fn new(name: impl Into<String>, dims: Dims, cells: &[Cell]) -> Result<Self> {
        if cells.is_empty() {
            return Err(Error::format("voxels", "the shape has no voxels"));
        }
        let mut voxels = VoxelSet::new(dims);
        for (i, &c) in cells.iter().enumerate() {
            if !dims.contains(c) {
                return Err(Error::range(
                    format!("voxels[{i}]"),
                    format!(
                        "cell {c:?} lies outside the workspace [{}, {}, {}]",
                        dims.x, dims.y, dims.z
                    ),
                ));
            }
            if !voxels.insert(c) {
                return Err(Error::format(
                    format!("voxels[{i}]"),
                    format!("cell {c:?} is listed twice"),
                ));
            }
        }
        Ok(Shape {
            name: name.into(),
            voxels,
            paint: Paint::new(),
        })
    }

    /// The workspace.
    pub fn dims(&self) -> Dims {
        self.voxels.dims()
    }

    /// Paints the voxel `cell` with LDraw colour `code` (of
    /// [`crate::colour::CATALOGUE`]); errors name an unknown code at
    /// `code_path`, a cell that is not a voxel or one painted twice at
    /// `cell_path`.
    pub fn paint_cell(
        &mut self,
        cell: Cell,
        code: u32,
        code_path: &str,
        cell_path: &str,
    ) -> Result<()> {
        crate::colour::require(code, code_path)?;
        if !self.voxels.contains(cell) {
            return Err(Error::format(
                cell_path,
                format!("cell {cell:?} is not a voxel of the shape"),
            ));
        }
        if self.paint.get(cell).is_some() {
            return Err(Error::format(
                cell_path,
                format!("cell {cell:?} is painted twice"),
            ));
        }
        self.paint.set(cell, Some(code));
        Ok(())
    }
}

/// Colours painted on a shape's voxels: cell → LDraw colour code (of the
/// [`crate::colour::CATALOGUE`]). Colour does not change what can be built: the planner
/// never reads it; plans, pictures and exports do.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Paint {
    cells: BTreeMap<Cell, u32>,
}

impl Paint {
    /// No paint.
    pub fn new() -> Paint {
        Paint::default()
    }

    /// Whether nothing is painted.
    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }

    /// Cells painted.
    pub fn len(&self) -> usize {
        self.cells.len()
    }

    /// The colour painted on `cell`.
    pub fn get(&self, cell: Cell) -> Option<u32> {
        self.cells.get(&cell).copied()
    }

    /// Paints `cell` with `code` (`None`: wipes it). The caller checks the
    /// code ([`require`]) and that `cell` is a voxel of the shape.
    pub fn set(&mut self, cell: Cell, code: Option<u32>) {
        match code {
            Some(c) => {
                self.cells.insert(cell, c);
            }
            None => {
                self.cells.remove(&cell);
            }
        }
    }

    /// Painted cells and their codes, in cell order.
    pub fn iter(&self) -> impl Iterator<Item = (Cell, u32)> + '_ {
        self.cells.iter().map(|(c, k)| (*c, *k))
    }

    /// The painted cells grouped by colour, by code; cells in order.
    pub fn groups(&self) -> BTreeMap<u32, Vec<Cell>> {
        let mut g: BTreeMap<u32, Vec<Cell>> = BTreeMap::new();
        for (cell, code) in self.iter() {
            g.entry(code).or_default().push(cell);
        }
        g
    }

    /// Keeps only the paint on `voxels` (an erased voxel loses its colour).
    pub fn keep_on(&mut self, voxels: &VoxelSet) {
        self.cells.retain(|c, _| voxels.contains(*c));
    }

    /// The colour of a brick over `cells`: the colour painted on most of
    /// them (ties: the colour of the first such cell in `cells`' order);
    /// `None` when none is painted.
    pub fn brick(&self, cells: impl IntoIterator<Item = Cell>) -> Option<u32> {
        let mut votes: Vec<(u32, usize)> = Vec::new();
        for code in cells.into_iter().filter_map(|c| self.get(c)) {
            match votes.iter_mut().find(|v| v.0 == code) {
                Some(v) => v.1 += 1,
                None => votes.push((code, 1)),
            }
        }
        // `max_by_key` keeps the last maximum; the first is wanted.
        let most = votes.iter().map(|v| v.1).max()?;
        votes.iter().find(|v| v.1 == most).map(|v| v.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn voxel_set_insert_remove_iter() {
        let d = Dims::new(3, 4, 5).unwrap();
        let mut s = VoxelSet::new(d);
        assert!(s.insert([2, 3, 4]));
        assert!(!s.insert([2, 3, 4]));
        assert!(s.insert([0, 0, 0]));
        assert_eq!(s.len(), 2);
        assert_eq!(s.iter().collect::<Vec<_>>(), vec![[0, 0, 0], [2, 3, 4]]);
        assert!(s.remove([0, 0, 0]));
        assert!(!s.contains([0, 0, 0]));
        assert!(!s.contains([3, 0, 0]));
        assert_eq!(s.len(), 1);
    }

    #[test]
    fn shape_errors_name_the_voxel() {
        let d = Dims::new(2, 2, 2).unwrap();
        let e = Shape::new("s", d, &[[0, 0, 0], [2, 0, 0]]).unwrap_err();
        assert!(e
            .to_string()
            .starts_with("voxels[1]: cell [2, 0, 0] lies outside"));
        let e = Shape::new("s", d, &[[0, 0, 0], [0, 0, 0]]).unwrap_err();
        assert!(e.to_string().contains("listed twice"));
        assert!(Shape::new("s", d, &[]).is_err());
        assert!(Dims::new(129, 1, 1).is_err());
        // The document's reader says where the size sits; Dims names the axis.
        let e = Dims::new(4, 0, 2).unwrap_err();
        assert_eq!(e, SideOutOfRange { axis: 1, value: 0 });
        assert_eq!(
            e.at("models[0].size").to_string(),
            "models[0].size[1]: expected 1..=128, got 0"
        );
    }

    #[test]
    fn a_brick_takes_the_colour_painted_on_most_of_its_cells() {
        let mut p = Paint::new();
        assert_eq!(p.brick([[0, 0, 0], [1, 0, 0]]), None);
        p.set([1, 0, 0], Some(4));
        assert_eq!(p.brick([[0, 0, 0], [1, 0, 0]]), Some(4));
        p.set([2, 0, 0], Some(1));
        p.set([3, 0, 0], Some(1));
        assert_eq!(
            p.brick([[0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0]]),
            Some(1)
        );
        // A tie: the first painted cell's colour.
        assert_eq!(p.brick([[1, 0, 0], [2, 0, 0]]), Some(4));
        assert_eq!(p.brick([[2, 0, 0], [1, 0, 0]]), Some(1));
        p.set([2, 0, 0], None);
        assert_eq!(p.get([2, 0, 0]), None);
        assert_eq!(p.groups().get(&1), Some(&vec![[3, 0, 0]]));
        let mut voxels = VoxelSet::new(crate::grid::Dims::new(4, 1, 1).unwrap());
        voxels.insert([3, 0, 0]);
        p.keep_on(&voxels);
        assert_eq!(p.len(), 1);
    }
}
