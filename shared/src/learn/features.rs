//! Features of a candidate action, independent of the workspace's size: what
//! the generalist network scores. Each candidate placement of a state gets
//! [`FEATURES`] numbers, most of them shares in [0, 1]:
//!
//! - the brick: short and long side, area;
//! - its layer: height in the target, lowest unfinished layer, how much of
//!   its layer and of the layer below is built;
//! - under and over its footprint: built (or the plate), target still to
//!   build, empty air;
//! - around it in its layer: target still to build, built, outside the
//!   target, and cells it would leave isolated;
//! - operability dead ends: open target cells it would shut in between
//!   itself and a brick (or the plate) below, or a brick above;
//! - physics proxies: bricks it connects to below and above, and how far the
//!   footprint's centre lies from the studs that hold it (a lever arm);
//! - the state: share built, number of candidates, bricks of the kind left;
//! - for vanilla RL, whose candidates are every placement: the share of the
//!   footprint inside the target and already occupied.
//!
//! S's margin per candidate is not a feature: it costs an LP per candidate,
//! which is what the lazy mask avoids. The connection counts and the lever
//! arm stand in for it; S itself still masks every action taken.

use crate::env::BuildState;
use crate::grid::Dims;
use crate::placement::Placement;

/// Numbers per candidate.
pub const FEATURES: usize = 27;

/// What the features of one state share: occupancy and target grids and
/// per-layer counts.
#[derive(Debug, Clone)]
pub struct Context {
    dims: Dims,
    occupied: Vec<bool>,
    target: Vec<bool>,
    layer_target: Vec<u32>,
    layer_built: Vec<u32>,
    lowest_open: u32,
    top: u32,
    built_share: f32,
}

impl Context {
    /// The context of `state`.
    pub fn new(state: &BuildState) -> Self {
        let dims = state.target.dims();
        let mut occupied = vec![false; dims.volume()];
        for b in state.assembly.bricks() {
            for c in b.footprint.cells() {
                occupied[dims.index(c)] = true;
            }
        }
        let mut target = vec![false; dims.volume()];
        let mut layer_target = vec![0u32; dims.z as usize];
        let mut layer_built = vec![0u32; dims.z as usize];
        let mut top = 0;
        for c in state.target.voxels.iter() {
            target[dims.index(c)] = true;
            layer_target[c[2] as usize] += 1;
            top = top.max(c[2]);
            if state.built.contains(c) {
                layer_built[c[2] as usize] += 1;
            }
        }
        let lowest_open = (0..dims.z)
            .find(|&z| layer_built[z as usize] < layer_target[z as usize])
            .unwrap_or(dims.z);
        let total = state.target.voxels.len().max(1);
        Context {
            dims,
            occupied,
            target,
            layer_target,
            layer_built,
            lowest_open,
            top,
            built_share: state.built.len() as f32 / total as f32,
        }
    }

    fn at(&self, grid: &[bool], x: i64, y: i64, z: i64) -> bool {
        let d = self.dims;
        if x < 0 || y < 0 || z < 0 || x >= d.x as i64 || y >= d.y as i64 || z >= d.z as i64 {
            return false;
        }
        grid[self.dims.index([x as u32, y as u32, z as u32])]
    }

    fn occupied(&self, x: i64, y: i64, z: i64) -> bool {
        self.at(&self.occupied, x, y, z)
    }

    /// Target and not yet built.
    fn open(&self, x: i64, y: i64, z: i64) -> bool {
        self.at(&self.target, x, y, z) && !self.occupied(x, y, z)
    }

    fn layer_share(&self, z: i64) -> f32 {
        if z < 0 {
            return 1.0;
        }
        let t = self.layer_target.get(z as usize).copied().unwrap_or(0);
        if t == 0 {
            return 1.0;
        }
        self.layer_built[z as usize] as f32 / t as f32
    }
}

/// Appends the features of every placement of `cands` (in order) to `out`,
/// [`FEATURES`] per candidate.
pub fn features(state: &BuildState, cands: &[Placement], out: &mut Vec<f32>) {
    out.clear();
    out.reserve(cands.len() * FEATURES);
    let ctx = Context::new(state);
    let many = ((1 + cands.len()) as f32).ln() / 8.0;
    for p in cands {
        candidate(state, &ctx, p, many, out);
    }
}

fn candidate(state: &BuildState, ctx: &Context, p: &Placement, many: f32, out: &mut Vec<f32>) {
    let f = p.footprint(&state.library);
    let (x0, y0, x1, y1) = (f.x0 as i64, f.y0 as i64, f.x1 as i64, f.y1 as i64);
    let z = f.z as i64;
    let (dx, dy) = (x1 - x0, y1 - y0);
    let area = (dx * dy) as f32;
    let (short, long) = (dx.min(dy) as f32, dx.max(dy) as f32);
    let mut below_held = 0u32;
    let mut below_open = 0u32;
    let mut below_air = 0u32;
    let mut shut_below = 0u32;
    let mut shut_above = 0u32;
    let mut above_held = 0u32;
    let mut above_open = 0u32;
    let mut in_target = 0u32;
    let mut taken = 0u32;
    let mut below_bricks: Vec<usize> = Vec::new();
    let mut above_bricks: Vec<usize> = Vec::new();
    let (mut sx, mut sy, mut held) = (0.0f32, 0.0f32, 0u32);
    for y in y0..y1 {
        for x in x0..x1 {
            let cell = [x as u32, y as u32, z as u32];
            in_target += u32::from(ctx.at(&ctx.target, x, y, z));
            taken += u32::from(ctx.occupied(x, y, z));
            let mut holds = false;
            if z == 0 || ctx.occupied(x, y, z - 1) {
                below_held += 1;
                holds = true;
                if z > 0 {
                    if let Some(b) = state.assembly.occupant([cell[0], cell[1], cell[2] - 1]) {
                        if !below_bricks.contains(&b) {
                            below_bricks.push(b);
                        }
                    }
                }
            } else if ctx.open(x, y, z - 1) {
                below_open += 1;
                // The open cell below could then only be pressed on from
                // below: shut in if that is built or the plate.
                if z - 1 == 0 || ctx.occupied(x, y, z - 2) {
                    shut_below += 1;
                }
            } else {
                below_air += 1;
            }
            if ctx.occupied(x, y, z + 1) {
                above_held += 1;
                holds = true;
                if let Some(b) = state.assembly.occupant([cell[0], cell[1], cell[2] + 1]) {
                    if !above_bricks.contains(&b) {
                        above_bricks.push(b);
                    }
                }
            } else if ctx.open(x, y, z + 1) {
                above_open += 1;
                if ctx.occupied(x, y, z + 2) {
                    shut_above += 1;
                }
            }
            if holds {
                sx += x as f32 + 0.5;
                sy += y as f32 + 0.5;
                held += 1;
            }
        }
    }
    // The ring of in-layer neighbours around the footprint.
    let mut ring = 0u32;
    let mut ring_open = 0u32;
    let mut ring_built = 0u32;
    let mut orphans = 0u32;
    let inside = |x: i64, y: i64| x >= x0 && x < x1 && y >= y0 && y < y1;
    let mut visit = |x: i64, y: i64| {
        ring += 1;
        if ctx.occupied(x, y, z) {
            ring_built += 1;
        } else if ctx.open(x, y, z) {
            ring_open += 1;
            let alone = [(1, 0), (-1, 0), (0, 1), (0, -1)]
                .iter()
                .all(|&(ex, ey)| inside(x + ex, y + ey) || !ctx.open(x + ex, y + ey, z));
            orphans += u32::from(alone);
        }
    };
    for x in x0..x1 {
        visit(x, y0 - 1);
        visit(x, y1);
    }
    for y in y0..y1 {
        visit(x0 - 1, y);
        visit(x1, y);
    }
    let lever = if held == 0 {
        1.0
    } else {
        let cx = (x0 + x1) as f32 / 2.0;
        let cy = (y0 + y1) as f32 / 2.0;
        let (hx, hy) = (sx / held as f32, sy / held as f32);
        ((cx - hx).powi(2) + (cy - hy).powi(2)).sqrt() / long
    };
    let top = ctx.top.max(1) as f32;
    let ring_n = ring.max(1) as f32;
    out.extend_from_slice(&[
        short / 2.0,
        long / 8.0,
        area / 16.0,
        z as f32 / top,
        f32::from(u8::from(z == 0)),
        ((z - ctx.lowest_open as i64) as f32 / 4.0).clamp(-1.0, 1.0),
        ctx.layer_share(z),
        ctx.layer_share(z - 1),
        below_held as f32 / area,
        below_open as f32 / area,
        below_air as f32 / area,
        above_held as f32 / area,
        above_open as f32 / area,
        ring_open as f32 / ring_n,
        ring_built as f32 / ring_n,
        (ring - ring_open - ring_built) as f32 / ring_n,
        orphans as f32 / 4.0,
        below_bricks.len() as f32 / 4.0,
        above_bricks.len() as f32 / 4.0,
        lever,
        ctx.built_share,
        many,
        state.inventory.count(p.kind).min(20) as f32 / 20.0,
        in_target as f32 / area,
        taken as f32 / area,
        shut_below as f32 / area,
        shut_above as f32 / area,
    ]);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::brick::{Inventory, Library};
    use crate::grid::Shape;

    #[test]
    fn features_describe_support_neighbours_and_orphans() {
        let lib = Library::standard();
        let d = Dims::new(4, 1, 2).unwrap();
        // A 4×1 bar two layers high.
        let cells: Vec<[u32; 3]> = (0..2)
            .flat_map(|z| (0..4).map(move |x| [x, 0, z]))
            .collect();
        let mut s = BuildState::new(
            lib.clone(),
            Shape::new("bar", d, &cells).unwrap(),
            Inventory::paper(&lib),
            10,
        );
        let one = lib.index_of(10).unwrap();
        let two = lib.index_of(9).unwrap();
        s.apply(Placement::new(&lib, two, 0, 0, 0, 1));
        // A 1×1 at x = 3 on the plate; a 1×2 across x = 1..3 on top of the
        // first brick and hanging over the open x = 2.
        let single = Placement::new(&lib, one, 3, 0, 0, 0);
        let bridge = Placement::new(&lib, two, 1, 0, 1, 1);
        let mut f = Vec::new();
        features(&s, &[single, bridge], &mut f);
        assert_eq!(f.len(), 2 * FEATURES);
        let (a, b) = (&f[..FEATURES], &f[FEATURES..]);
        assert_eq!(a[4], 1.0, "on the plate");
        assert_eq!(a[8], 1.0, "the plate holds it");
        // x = 2 is left open with the built x = 1 and the new brick as its
        // neighbours: an orphan.
        assert_eq!(a[16], 0.25);
        assert_eq!(a[6], 0.5, "half of layer 0 is built");
        assert_eq!(b[3], 1.0, "the top layer");
        assert_eq!(b[8], 0.5, "one of two studs on a brick");
        assert_eq!(b[9], 0.5, "one over the open x = 2");
        assert_eq!(b[17], 0.25, "one brick below");
        assert!(b[19] > 0.2, "its centre lies off the held stud: {}", b[19]);
        assert_eq!((b[23], b[24]), (1.0, 0.0));
        assert_eq!(b[25], 0.5, "x = 2 on the plate would be shut in below it");
        assert_eq!(a[25], 0.0);
        assert!(f.iter().all(|v| v.is_finite()));
    }
}
