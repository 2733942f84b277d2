//! Sculpting the target shape: voxels added and erased one at a time, by box
//! or by painting one layer, coloured with LEGO colours, mirrored in x and y
//! when asked, with undo and redo. Independent of the GUI (tested natively).

use brickplan_shared::grid::Paint;
use brickplan_shared::grid::{Cell, Dims, Shape, VoxelSet};

/// Largest workspace side the editor offers: the largest the planners take.
pub const MAX_WORKSPACE: u32 = brickplan_shared::limits::SOLVE_SIDE;

/// Undo steps kept.
const HISTORY: usize = 200;

/// Which mirror planes apply to every edit.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Mirror {
    /// Mirror across the plane x = (dims.x − 1) / 2.
    pub x: bool,
    /// Mirror across the plane y = (dims.y − 1) / 2.
    pub y: bool,
}

/// A stroke of the layer view: the cells of layer `z` the pointer crossed
/// while a button was held, all filled or all erased (as the stroke began),
/// applied as one edit when the button is released.
#[derive(Debug, Clone, PartialEq)]
pub struct Stroke {
    /// The layer.
    pub z: u32,
    /// Fill (else erase).
    pub fill: bool,
    /// The cells, in the order crossed, each once.
    pub cells: Vec<(u32, u32)>,
}

impl Stroke {
    /// A stroke on layer `z` that fills (or erases) what it crosses.
    pub fn begin(z: u32, fill: bool) -> Stroke {
        Stroke {
            z,
            fill,
            cells: Vec::new(),
        }
    }

    /// The pointer crossed `(x, y)`.
    pub fn cross(&mut self, x: u32, y: u32) {
        if !self.cells.contains(&(x, y)) {
            self.cells.push((x, y));
        }
    }

    /// Whether the stroke has crossed `(x, y)` (the view shows it as done).
    pub fn crossed(&self, x: u32, y: u32) -> bool {
        self.cells.contains(&(x, y))
    }
}

/// A design as it was: its name, voxels (the workspace with them) and
/// their colours.
#[derive(Debug, Clone, PartialEq)]
struct Snapshot {
    name: String,
    voxels: VoxelSet,
    paint: Paint,
}

/// The shape being sculpted, with its history.
#[derive(Debug, Clone)]
pub struct Design {
    /// The design's name (the shape's name when planned or saved).
    pub name: String,
    voxels: VoxelSet,
    paint: Paint,
    undo: Vec<Snapshot>,
    redo: Vec<Snapshot>,
    /// Mirror planes applied to edits.
    pub mirror: Mirror,
}

impl Design {
    /// An empty design of `dims`.
    pub fn empty(name: impl Into<String>, dims: Dims) -> Self {
        Design {
            name: name.into(),
            voxels: VoxelSet::new(dims),
            paint: Paint::new(),
            undo: Vec::new(),
            redo: Vec::new(),
            mirror: Mirror::default(),
        }
    }

    /// A design holding `shape`'s voxels.
    pub fn from_shape(shape: &Shape) -> Self {
        Design {
            name: shape.name.clone(),
            voxels: shape.voxels.clone(),
            paint: shape.paint.clone(),
            undo: Vec::new(),
            redo: Vec::new(),
            mirror: Mirror::default(),
        }
    }

    /// The voxels.
    pub fn voxels(&self) -> &VoxelSet {
        &self.voxels
    }

    /// The colours painted on the voxels.
    pub fn paint(&self) -> &Paint {
        &self.paint
    }

    /// The workspace.
    pub fn dims(&self) -> Dims {
        self.voxels.dims()
    }

    /// The design as a shape, painted (an error if it is empty).
    pub fn shape(&self) -> Result<Shape, String> {
        if self.voxels.is_empty() {
            return Err("the shape is empty: add voxels first".into());
        }
        let cells: Vec<Cell> = self.voxels.iter().collect();
        let mut shape =
            Shape::new(self.name.clone(), self.dims(), &cells).map_err(|e| e.to_string())?;
        shape.paint = self.paint.clone();
        Ok(shape)
    }

    /// Replaces the design by `shape`, name, paint and all (undoable: undo
    /// brings back the previous design with its own name).
    pub fn load(&mut self, shape: &Shape) {
        self.commit_snapshot(Snapshot {
            name: shape.name.clone(),
            voxels: shape.voxels.clone(),
            paint: shape.paint.clone(),
        });
    }

    fn commit(&mut self, next: VoxelSet) {
        self.commit_as(self.name.clone(), next);
    }

    fn snapshot(&self) -> Snapshot {
        Snapshot {
            name: self.name.clone(),
            voxels: self.voxels.clone(),
            paint: self.paint.clone(),
        }
    }

    fn restore(&mut self, s: Snapshot) -> Snapshot {
        let cur = self.snapshot();
        self.name = s.name;
        self.voxels = s.voxels;
        self.paint = s.paint;
        cur
    }

    /// `next` voxels under `name`; an erased voxel loses its colour.
    fn commit_as(&mut self, name: String, next: VoxelSet) {
        let mut paint = self.paint.clone();
        paint.keep_on(&next);
        self.commit_snapshot(Snapshot {
            name,
            voxels: next,
            paint,
        });
    }

    fn commit_snapshot(&mut self, next: Snapshot) {
        if next == self.snapshot() {
            return;
        }
        let prev = self.restore(next);
        self.undo.push(prev);
        if self.undo.len() > HISTORY {
            self.undo.remove(0);
        }
        self.redo.clear();
    }

    /// The cells an edit of `c` touches with the mirror planes on.
    fn mirrored(&self, c: Cell) -> Vec<Cell> {
        let d = self.dims();
        let mut out = vec![c];
        if self.mirror.x {
            out.push([d.x - 1 - c[0], c[1], c[2]]);
        }
        if self.mirror.y {
            let n = out.len();
            for i in 0..n {
                let m = out[i];
                out.push([m[0], d.y - 1 - m[1], m[2]]);
            }
        }
        out.sort_unstable();
        out.dedup();
        out
    }

    fn edit(&mut self, cells: impl IntoIterator<Item = Cell>, fill: bool) -> bool {
        let mut next = self.voxels.clone();
        let dims = self.dims();
        for c in cells {
            if !dims.contains(c) {
                continue;
            }
            for m in self.mirrored(c) {
                if fill {
                    next.insert(m);
                } else {
                    next.remove(m);
                }
            }
        }
        let changed = next != self.voxels;
        self.commit(next);
        changed
    }

    /// Adds the voxel `c` (and its mirror images); whether anything changed.
    pub fn add(&mut self, c: Cell) -> bool {
        self.edit([c], true)
    }

    /// Erases the voxel `c` (and its mirror images).
    pub fn erase(&mut self, c: Cell) -> bool {
        self.edit([c], false)
    }

    /// Fills (or, with `fill` false, erases) the box spanned by corners `a`
    /// and `b`, both included.
    pub fn fill_box(&mut self, a: Cell, b: Cell, fill: bool) -> bool {
        let lo = [a[0].min(b[0]), a[1].min(b[1]), a[2].min(b[2])];
        let hi = [a[0].max(b[0]), a[1].max(b[1]), a[2].max(b[2])];
        let mut cells = Vec::new();
        for z in lo[2]..=hi[2] {
            for y in lo[1]..=hi[1] {
                for x in lo[0]..=hi[0] {
                    cells.push([x, y, z]);
                }
            }
        }
        self.edit(cells, fill)
    }

    /// Paints the cells `(x, y)` of layer `z` (filled or erased) as one edit.
    pub fn paint_layer(&mut self, z: u32, cells: &[(u32, u32)], fill: bool) -> bool {
        self.edit(cells.iter().map(|&(x, y)| [x, y, z]), fill)
    }

    /// Applies a finished stroke as one edit (one undo step); whether
    /// anything changed.
    pub fn apply_stroke(&mut self, stroke: &Stroke) -> bool {
        self.paint_layer(stroke.z, &stroke.cells, stroke.fill)
    }

    /// Paints the voxels among `cells` (and their mirror images) with LEGO
    /// colour `code` (an LDraw code; `None` wipes the colour off) as one
    /// edit; cells that are not voxels are left alone. Whether anything
    /// changed.
    pub fn colour(&mut self, cells: impl IntoIterator<Item = Cell>, code: Option<u32>) -> bool {
        let mut paint = self.paint.clone();
        for c in cells {
            for m in self.mirrored(c) {
                if self.voxels.contains(m) {
                    paint.set(m, code);
                }
            }
        }
        let changed = paint != self.paint;
        self.commit_snapshot(Snapshot {
            name: self.name.clone(),
            voxels: self.voxels.clone(),
            paint,
        });
        changed
    }

    /// Erases everything (undoable).
    pub fn clear(&mut self) {
        self.commit(VoxelSet::new(self.dims()));
    }

    /// Changes the workspace to `dims`, dropping voxels outside it (undoable
    /// only through the voxels: the old size comes back with them).
    pub fn resize(&mut self, dims: Dims) {
        let mut next = VoxelSet::new(dims);
        for c in self.voxels.iter().filter(|&c| dims.contains(c)) {
            next.insert(c);
        }
        self.commit(next);
    }

    /// Whether there is something to undo.
    pub fn can_undo(&self) -> bool {
        !self.undo.is_empty()
    }

    /// Whether there is something to redo.
    pub fn can_redo(&self) -> bool {
        !self.redo.is_empty()
    }

    /// Undoes the last edit.
    pub fn undo(&mut self) -> bool {
        match self.undo.pop() {
            Some(prev) => {
                let cur = self.restore(prev);
                self.redo.push(cur);
                true
            }
            None => false,
        }
    }

    /// Redoes the last undone edit.
    pub fn redo(&mut self) -> bool {
        match self.redo.pop() {
            Some(next) => {
                let cur = self.restore(next);
                self.undo.push(cur);
                true
            }
            None => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stroke_is_one_edit_with_one_action_and_a_click_paints_a_cell() {
        let mut d = Design::empty("d", Dims::new(4, 4, 2).unwrap());
        // A slow drag over three cells, crossing the first again at the end
        // (as the pointer rests on release): all three filled, one undo.
        let mut s = Stroke::begin(0, true);
        for (x, y) in [(0, 0), (1, 0), (2, 0), (2, 0), (0, 0)] {
            s.cross(x, y);
        }
        assert_eq!(s.cells, vec![(0, 0), (1, 0), (2, 0)]);
        assert!(d.apply_stroke(&s));
        assert_eq!(d.voxels().len(), 3);
        assert!(d.undo());
        assert!(d.voxels().is_empty(), "one stroke, one undo");
        assert!(d.redo());
        // A quick click: a stroke of one cell.
        let mut click = Stroke::begin(1, true);
        click.cross(3, 3);
        assert!(d.apply_stroke(&click));
        assert!(d.voxels().contains([3, 3, 1]));
        // An erasing stroke erases only.
        let mut e = Stroke::begin(0, false);
        e.cross(1, 0);
        e.cross(3, 0);
        assert!(d.apply_stroke(&e));
        assert!(!d.voxels().contains([1, 0, 0]) && !d.voxels().contains([3, 0, 0]));
        assert!(d.voxels().contains([0, 0, 0]));
    }

    fn design() -> Design {
        Design::empty("t", Dims::new(6, 4, 3).unwrap())
    }

    #[test]
    fn add_erase_undo_redo() {
        let mut d = design();
        assert!(d.add([1, 1, 0]));
        assert!(!d.add([1, 1, 0]), "adding a filled voxel changes nothing");
        assert!(d.add([1, 1, 1]));
        assert!(d.erase([1, 1, 0]));
        assert_eq!(d.voxels().len(), 1);
        assert!(d.undo());
        assert_eq!(d.voxels().len(), 2);
        assert!(d.undo() && d.undo());
        assert!(d.voxels().is_empty());
        assert!(!d.undo(), "nothing left to undo");
        assert!(d.redo() && d.redo());
        assert_eq!(d.voxels().len(), 2);
        // A new edit drops the redo branch.
        d.add([0, 0, 0]);
        assert!(!d.can_redo());
        // Cells outside the workspace are ignored.
        assert!(!d.add([6, 0, 0]));
    }

    #[test]
    fn mirrors_apply_to_every_edit() {
        let mut d = design();
        d.mirror = Mirror { x: true, y: true };
        d.add([0, 0, 0]);
        let cells: Vec<Cell> = d.voxels().iter().collect();
        assert_eq!(cells.len(), 4);
        for c in [[0, 0, 0], [5, 0, 0], [0, 3, 0], [5, 3, 0]] {
            assert!(d.voxels().contains(c), "{c:?} in {cells:?}");
        }
        // One undo takes back all four.
        d.undo();
        assert!(d.voxels().is_empty());
        // On the mirror plane of an odd side the image is the cell itself.
        let mut odd = Design::empty("o", Dims::new(5, 1, 1).unwrap());
        odd.mirror.x = true;
        odd.add([2, 0, 0]);
        assert_eq!(odd.voxels().len(), 1);
    }

    #[test]
    fn box_fill_and_erase_and_layer_painting() {
        let mut d = design();
        assert!(d.fill_box([4, 3, 2], [1, 1, 0], true));
        assert_eq!(d.voxels().len(), 4 * 3 * 3);
        assert!(d.fill_box([1, 1, 1], [4, 3, 2], false));
        assert_eq!(d.voxels().len(), 4 * 3);
        assert!(d.paint_layer(2, &[(0, 0), (5, 3)], true));
        assert!(d.voxels().contains([5, 3, 2]));
        d.clear();
        assert!(d.voxels().is_empty());
        assert!(d.shape().is_err(), "an empty design is no shape");
        d.undo();
        assert_eq!(d.voxels().len(), 14);
        let s = d.shape().unwrap();
        assert_eq!(s.voxels.len(), 14);
    }

    #[test]
    fn colours_are_painted_on_voxels_undone_and_erased_with_them() {
        let mut d = design();
        d.fill_box([0, 0, 0], [3, 0, 0], true);
        assert!(
            !d.colour([[5, 3, 2]], Some(4)),
            "not a voxel: nothing to paint"
        );
        assert!(d.colour([[0, 0, 0], [1, 0, 0]], Some(4)));
        assert!(!d.colour([[0, 0, 0]], Some(4)), "already that colour");
        assert_eq!(d.paint().get([1, 0, 0]), Some(4));
        // The design's shape carries the paint into plans and files.
        assert_eq!(d.shape().unwrap().paint.len(), 2);
        // One stroke of paint, one undo; redo brings it back.
        assert!(d.undo());
        assert!(d.paint().is_empty());
        assert!(d.redo());
        // Mirrored like every edit.
        d.mirror.x = true;
        assert!(d.colour([[0, 0, 0]], Some(15)));
        assert_eq!(d.paint().get([5, 0, 0]), None, "no voxel there");
        d.add([5, 0, 0]);
        assert!(d.colour([[0, 0, 0]], Some(15)));
        assert_eq!(d.paint().get([5, 0, 0]), Some(15));
        d.mirror.x = false;
        // Wiping and erasing take the colour off.
        assert!(d.colour([[1, 0, 0]], None));
        assert_eq!(d.paint().get([1, 0, 0]), None);
        d.erase([0, 0, 0]);
        assert_eq!(d.paint().get([0, 0, 0]), None);
        d.add([0, 0, 0]);
        assert_eq!(d.paint().get([0, 0, 0]), None, "a new voxel is unpainted");
        // Loading a painted shape brings its paint; undo takes it away.
        let mut other = design();
        other.add([2, 2, 0]);
        other.colour([[2, 2, 0]], Some(1));
        let shape = other.shape().unwrap();
        let before = d.paint().clone();
        d.load(&shape);
        assert_eq!(d.paint().get([2, 2, 0]), Some(1));
        d.undo();
        assert_eq!(d.paint(), &before);
    }

    #[test]
    fn resizing_drops_what_falls_outside() {
        let mut d = design();
        d.add([5, 3, 2]);
        d.add([0, 0, 0]);
        d.resize(Dims::new(3, 3, 3).unwrap());
        assert_eq!(d.voxels().len(), 1);
        assert_eq!(d.dims().x, 3);
        d.undo();
        assert_eq!(d.voxels().len(), 2);
        assert_eq!(d.dims().x, 6);
    }
}
