//! What the 3D view draws, as a list of shaded boxes (independent of the GPU):
//! the base plate, the design's voxels while sculpting (painted ones in
//! their LEGO colour), or the bricks of a plan up to the shown step in their
//! kinds' colours or their LEGO colours, the current one highlighted, later
//! ones ghosted, optionally coloured by stress, with studs.

use brickplan_shared::brick::{Library, Rgb};
use brickplan_shared::colour::{brick_colour, by_ldraw};
use brickplan_shared::grid::Paint;
use brickplan_shared::grid::{Dims, VoxelSet};
use brickplan_shared::placement::Placement;

use crate::camera::LAYER_HEIGHT;
use crate::sculpt::Design;
use crate::stepper::Stepper;

/// What the drawn boxes depend on: the scene is built again when it
/// changes (the plate's size included, so a new workspace redraws even when
/// the voxels stay the same).
#[derive(Debug, Clone, PartialEq)]
pub struct SceneKey {
    /// Drawing the plan's bricks (else the design's voxels).
    pub build: bool,
    /// The workspace: the plate.
    pub dims: Dims,
    /// The design's voxels: how many, and a hash of them; a hash of their
    /// paint.
    pub voxels: (usize, u64, u64),
    /// The plan shown: its steps, the step shown, the bricks highlighted,
    /// a hash of its placements (another order of the same bricks, such as
    /// an audit's proposal, is another scene).
    pub plan: (usize, usize, usize, u64),
    /// Studs, ghosts, heat map (the plate's colour with it), LEGO colours.
    pub options: [bool; 4],
}

impl SceneKey {
    /// The key of what the view shows: the design, the plan (when `build`)
    /// and the view options; `instructions` highlights a whole instruction
    /// step.
    pub fn new(
        design: &Design,
        stepper: Option<&Stepper>,
        build: bool,
        options: [bool; 4],
        instructions: bool,
    ) -> SceneKey {
        let paint = design
            .paint()
            .iter()
            .map(|(c, code)| [c[0], c[1], c[2], code]);
        SceneKey {
            build,
            dims: design.dims(),
            voxels: (
                design.voxels().len(),
                hash_cells(design.voxels().iter()),
                hash_cells(paint),
            ),
            plan: stepper.map_or((0, 0, 0, 0), |s| {
                let order = s
                    .steps
                    .iter()
                    .map(|p| [p.kind as u32, p.x, p.y, p.z, u32::from(p.ori)]);
                (
                    s.len(),
                    s.step,
                    s.highlighted(instructions),
                    hash_cells(order),
                )
            }),
            options,
        }
    }
}

/// An FNV-1a hash of cells (or any rows of numbers), in order.
pub fn hash_cells<const N: usize>(cells: impl Iterator<Item = [u32; N]>) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for c in cells {
        for v in c {
            h = (h ^ u64::from(v)).wrapping_mul(0x0100_0000_01b3);
        }
    }
    h
}

/// One box: its lower corner and size in world units and its colour
/// (linear-ish RGBA, alpha < 1 is drawn as a ghost).
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct BoxInstance {
    /// Lower corner (x, y, z) in world space.
    pub min: [f32; 3],
    /// Extent along x, y, z.
    pub size: [f32; 3],
    /// RGBA in 0..1.
    pub colour: [f32; 4],
}

impl BoxInstance {
    /// Whether it is drawn see-through.
    pub fn is_ghost(&self) -> bool {
        self.colour[3] < 0.999
    }
}

/// Gap left between neighbouring boxes so that brick outlines show.
const GAP: f32 = 0.03;
/// Stud size and height, in studs.
const STUD: f32 = 0.5;
const STUD_H: f32 = 0.18;

fn rgba(c: Rgb, a: f32) -> [f32; 4] {
    [
        c[0] as f32 / 255.0,
        c[1] as f32 / 255.0,
        c[2] as f32 / 255.0,
        a,
    ]
}

/// Stress 0 → 1 as a colour: green, yellow, red.
pub fn heat(score: f64) -> [f32; 4] {
    let s = score.clamp(0.0, 1.0) as f32;
    if s < 0.5 {
        [2.0 * s, 0.8, 0.1, 1.0]
    } else {
        [1.0, 0.8 * (2.0 - 2.0 * s), 0.1, 1.0]
    }
}

/// The base plate under `dims` (a thin slab below z = 0), with its studs
/// when `studs` is set.
/// The base plate of `dims`, with studs when asked; grey under the heat
/// map (`neutral`), whose green would blend into a green plate.
pub fn plate(dims: Dims, studs: bool, neutral: bool, out: &mut Vec<BoxInstance>) {
    let (colour, stud_colour) = if neutral {
        ([0.45, 0.46, 0.48, 1.0], [0.5, 0.51, 0.53, 1.0])
    } else {
        ([0.16, 0.42, 0.2, 1.0], [0.2, 0.5, 0.24, 1.0])
    };
    out.push(BoxInstance {
        min: [-0.5, -0.5, -0.3],
        size: [dims.x as f32 + 1.0, dims.y as f32 + 1.0, 0.3],
        colour,
    });
    if studs {
        for x in 0..dims.x {
            for y in 0..dims.y {
                out.push(stud(x as f32, y as f32, 0.0, stud_colour));
            }
        }
    }
}

fn stud(x: f32, y: f32, top: f32, colour: [f32; 4]) -> BoxInstance {
    BoxInstance {
        min: [x + (1.0 - STUD) / 2.0, y + (1.0 - STUD) / 2.0, top],
        size: [STUD, STUD, STUD_H],
        colour,
    }
}

/// Whether every face of voxel `c` touches a filled neighbour (or the plate).
fn hidden(v: &VoxelSet, c: [u32; 3]) -> bool {
    let d = v.dims();
    let [x, y, z] = c;
    x > 0
        && y > 0
        && x + 1 < d.x
        && y + 1 < d.y
        && z + 1 < d.z
        && v.contains([x - 1, y, z])
        && v.contains([x + 1, y, z])
        && v.contains([x, y - 1, z])
        && v.contains([x, y + 1, z])
        && v.contains([x, y, z + 1])
        && (z == 0 || v.contains([x, y, z - 1]))
}

/// The colour of an unpainted voxel.
const VOXEL: [f32; 4] = [0.62, 0.68, 0.78, 1.0];

/// The design's voxels while sculpting (one box each, painted ones in their
/// LEGO colour; voxels hidden on all sides are left out).
pub fn voxels(v: &VoxelSet, paint: &Paint, out: &mut Vec<BoxInstance>) {
    for c in v.iter().filter(|&c| !hidden(v, c)) {
        let colour = paint
            .get(c)
            .and_then(by_ldraw)
            .map_or(VOXEL, |l| rgba(l.rgb, 1.0));
        let shade = if c[2] % 2 == 0 { 1.0 } else { 0.9 };
        out.push(BoxInstance {
            min: [
                c[0] as f32 + GAP,
                c[1] as f32 + GAP,
                c[2] as f32 * LAYER_HEIGHT,
            ],
            size: [1.0 - 2.0 * GAP, 1.0 - 2.0 * GAP, LAYER_HEIGHT - GAP],
            colour: [colour[0] * shade, colour[1] * shade, colour[2] * shade, 1.0],
        });
    }
}

/// How the bricks of a plan are coloured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BuildLook<'a> {
    /// Steps built.
    pub step: usize,
    /// The last bricks built that are the shown step's (lightened): one, or
    /// an instruction step's.
    pub current: usize,
    /// Per built brick, its stress score (colours by stress when given).
    pub stress: Option<&'a [f64]>,
    /// Draw the bricks not built yet as ghosts.
    pub ghosts: bool,
    /// Draw studs on top of the bricks.
    pub studs: bool,
    /// Draw each brick in its LEGO colour: these painted colours (an LDraw
    /// code per step; empty: none painted), else its kind's catalogue
    /// colour. `None`: the kinds' own colours.
    pub lego: Option<&'a [Option<u32>]>,
}

/// The bricks of `steps` as `look` says: built ones solid (the current one
/// lightened), later ones as ghosts.
pub fn bricks(
    steps: &[Placement],
    library: &Library,
    look: BuildLook<'_>,
    out: &mut Vec<BoxInstance>,
) {
    for (i, p) in steps.iter().enumerate() {
        let built = i < look.step;
        if !built && !look.ghosts {
            continue;
        }
        let f = p.footprint(library);
        let kind = library.kind(p.kind);
        let mut colour = match (look.stress, look.lego) {
            (Some(s), _) if built => heat(s.get(i).copied().unwrap_or(0.0)),
            (_, Some(paint)) => rgba(brick_colour(kind, paint.get(i).copied().flatten()).rgb, 1.0),
            _ => rgba(kind.colour, 1.0),
        };
        if !built {
            colour[3] = 0.18;
        } else if i + look.current >= look.step {
            // The current bricks: lightened towards white.
            for c in &mut colour[..3] {
                *c = *c * 0.55 + 0.45;
            }
        }
        let z0 = f.z as f32 * LAYER_HEIGHT;
        out.push(BoxInstance {
            min: [f.x0 as f32 + GAP, f.y0 as f32 + GAP, z0],
            size: [
                (f.x1 - f.x0) as f32 - 2.0 * GAP,
                (f.y1 - f.y0) as f32 - 2.0 * GAP,
                LAYER_HEIGHT - GAP,
            ],
            colour,
        });
        if look.studs && built {
            let dark = [colour[0] * 0.9, colour[1] * 0.9, colour[2] * 0.9, 1.0];
            for x in f.x0..f.x1 {
                for y in f.y0..f.y1 {
                    out.push(stud(x as f32, y as f32, z0 + LAYER_HEIGHT - GAP, dark));
                }
            }
        }
    }
}

/// The twelve edges of each brick's box (world space), for an outline the
/// view draws over everything: the current brick(s), the most loaded one.
pub fn outline_edges(bricks: &[Placement], library: &Library) -> Vec<([f32; 3], [f32; 3])> {
    let mut out = Vec::with_capacity(12 * bricks.len());
    for p in bricks {
        let f = p.footprint(library);
        out.extend(box_edges(
            [f.x0 as f32, f.y0 as f32, f.z as f32 * LAYER_HEIGHT],
            [f.x1 as f32, f.y1 as f32, (f.z + 1) as f32 * LAYER_HEIGHT],
        ));
    }
    out
}

/// The twelve edges of the workspace (what a design may fill), for the
/// sculpt view.
pub fn workspace_edges(dims: Dims) -> Vec<([f32; 3], [f32; 3])> {
    box_edges(
        [0.0; 3],
        [dims.x as f32, dims.y as f32, dims.z as f32 * LAYER_HEIGHT],
    )
}

/// The twelve edges of the box from `lo` to `hi`.
fn box_edges(lo: [f32; 3], hi: [f32; 3]) -> Vec<([f32; 3], [f32; 3])> {
    let c = |i: usize| {
        [
            if i & 1 == 0 { lo[0] } else { hi[0] },
            if i & 2 == 0 { lo[1] } else { hi[1] },
            if i & 4 == 0 { lo[2] } else { hi[2] },
        ]
    };
    // Corners differing in one coordinate bit.
    let mut out = Vec::with_capacity(12);
    for a in 0..8 {
        for bit in [1, 2, 4] {
            if a & bit == 0 {
                out.push((c(a), c(a | bit)));
            }
        }
    }
    out
}

/// The centre of a brick's box (world space), for keeping it in view.
pub fn centre(p: &Placement, library: &Library) -> [f32; 3] {
    let f = p.footprint(library);
    [
        (f.x0 + f.x1) as f32 / 2.0,
        (f.y0 + f.y1) as f32 / 2.0,
        (f.z as f32 + 0.5) * LAYER_HEIGHT,
    ]
}

/// Opaque boxes first, then ghosts (drawn without writing depth).
pub fn order(instances: &mut [BoxInstance]) -> usize {
    instances.sort_by_key(|b| b.is_ghost());
    instances.iter().take_while(|b| !b.is_ghost()).count()
}

#[cfg(test)]
mod tests {
    use super::*;
    use brickplan_shared::grid::Dims;

    #[test]
    fn built_bricks_are_solid_later_ones_ghosts_and_the_current_one_lighter() {
        let lib = Library::standard();
        let two_by_four = lib.bricks.iter().position(|b| b.size == [2, 4]).unwrap();
        let steps = vec![
            Placement::new(&lib, two_by_four, 0, 0, 0, 0),
            Placement::new(&lib, two_by_four, 0, 0, 1, 1),
            Placement::new(&lib, two_by_four, 0, 0, 2, 0),
        ];
        let mut out = Vec::new();
        let look = BuildLook {
            step: 2,
            current: 1,
            stress: None,
            ghosts: true,
            studs: false,
            lego: None,
        };
        bricks(&steps, &lib, look, &mut out);
        assert_eq!(out.len(), 3);
        let base = rgba(lib.kind(two_by_four).colour, 1.0);
        assert_eq!(out[0].colour, base);
        assert!(
            out[1].colour[0] > base[0] || base[0] >= 1.0,
            "current is lighter"
        );
        assert!(out[2].is_ghost());
        // Orientation 1 swaps the extent.
        assert!(out[0].size[0] < out[0].size[1]);
        assert!(out[1].size[0] > out[1].size[1]);
        assert!((out[2].min[2] - 2.0 * LAYER_HEIGHT).abs() < 1e-6);
        // Without ghosts, studs on the built ones: 8 studs each.
        out.clear();
        bricks(
            &steps,
            &lib,
            BuildLook {
                ghosts: false,
                studs: true,
                ..look
            },
            &mut out,
        );
        assert_eq!(out.len(), 2 + 16);
        let solid = order(&mut out);
        assert_eq!(solid, out.len());
        // An instruction step of two bricks: both lightened.
        out.clear();
        bricks(&steps, &lib, BuildLook { current: 2, ..look }, &mut out);
        assert_eq!(out[0].colour, out[1].colour);
        assert_ne!(out[0].colour, base);
    }

    #[test]
    fn lego_colours_draw_painted_bricks_in_their_paint_and_the_rest_as_bought() {
        let lib = Library::standard();
        let two_by_four = lib.bricks.iter().position(|b| b.size == [2, 4]).unwrap();
        let steps = vec![
            Placement::new(&lib, two_by_four, 0, 0, 0, 0),
            Placement::new(&lib, two_by_four, 2, 0, 0, 0),
        ];
        let paint = [Some(15), None];
        let mut out = Vec::new();
        let look = BuildLook {
            step: 2,
            current: 0,
            stress: None,
            ghosts: false,
            studs: false,
            lego: Some(&paint),
        };
        bricks(&steps, &lib, look, &mut out);
        assert_eq!(out[0].colour, [1.0, 1.0, 1.0, 1.0], "white");
        let bought = brickplan_shared::colour::part_colour(lib.kind(two_by_four)).rgb;
        assert_eq!(out[1].colour, rgba(bought, 1.0), "black, as bought");
        // The kinds' colours ignore the paint.
        out.clear();
        bricks(&steps, &lib, BuildLook { lego: None, ..look }, &mut out);
        assert_eq!(out[0].colour, rgba(lib.kind(two_by_four).colour, 1.0));
        // Painted voxels show their colour while sculpting.
        let d = Dims::new(2, 1, 1).unwrap();
        let mut v = VoxelSet::new(d);
        v.insert([0, 0, 0]);
        v.insert([1, 0, 0]);
        let mut p = Paint::new();
        p.set([1, 0, 0], Some(4));
        out.clear();
        voxels(&v, &p, &mut out);
        assert_eq!(out[0].colour, VOXEL);
        let red = by_ldraw(4).unwrap().rgb;
        assert_eq!(out[1].colour, rgba(red, 1.0));
    }

    #[test]
    fn the_scene_key_changes_with_the_workspace_the_voxels_and_the_step() {
        let mut d = Design::empty("d", Dims::new(8, 2, 4).unwrap());
        let opts = [true, true, false, false];
        let key = |d: &Design| SceneKey::new(d, None, false, opts, false);
        let k0 = key(&d);
        assert_eq!(k0, key(&d));
        // A new workspace with the same (no) voxels: the plate changes.
        d.resize(Dims::new(6, 6, 4).unwrap());
        assert!(d.voxels().is_empty());
        assert_ne!(key(&d), k0);
        let k1 = key(&d);
        d.add([1, 1, 0]);
        assert_ne!(key(&d), k1);
        assert_ne!(SceneKey::new(&d, None, false, [false; 4], false), key(&d));
        // Paint changes the key too.
        let k2 = key(&d);
        assert!(d.colour([[1, 1, 0]], Some(4)));
        assert_ne!(key(&d), k2);
    }

    #[test]
    fn an_outline_has_twelve_edges_per_brick_along_its_box() {
        let lib = Library::standard();
        let two_by_four = lib.bricks.iter().position(|b| b.size == [2, 4]).unwrap();
        let p = Placement::new(&lib, two_by_four, 1, 2, 3, 1);
        let edges = outline_edges(&[p, p], &lib);
        assert_eq!(edges.len(), 24);
        let len = |(a, b): &([f32; 3], [f32; 3])| {
            ((0..3).map(|k| (b[k] - a[k]).powi(2)).sum::<f32>()).sqrt()
        };
        let mut lengths: Vec<f32> = edges[..12].iter().map(len).collect();
        lengths.sort_by(f32::total_cmp);
        let f = p.footprint(&lib);
        let (dx, dy) = ((f.x1 - f.x0) as f32, (f.y1 - f.y0) as f32);
        let mut want = [[LAYER_HEIGHT; 4], [dx.min(dy); 4], [dx.max(dy); 4]].concat();
        want.sort_by(f32::total_cmp);
        assert_eq!(lengths, want);
        let w = workspace_edges(Dims::new(8, 2, 5).unwrap());
        assert_eq!(w.len(), 12);
        let top = 5.0 * LAYER_HEIGHT;
        assert!(w.iter().any(|e| e.0[2] == top && e.1[2] == top));
        let c = centre(&p, &lib);
        assert_eq!(c, [1.0 + dx / 2.0, 2.0 + dy / 2.0, 3.5 * LAYER_HEIGHT]);
    }

    #[test]
    fn stress_colours_run_from_green_to_red() {
        assert!(heat(0.0)[1] > heat(0.0)[0]);
        assert!(heat(1.0)[0] > heat(1.0)[1]);
        let lib = Library::standard();
        let p = Placement::new(&lib, 0, 0, 0, 0, 0);
        let mut out = Vec::new();
        let scores = [0.95];
        bricks(
            &[p],
            &lib,
            BuildLook {
                step: 1,
                current: 1,
                stress: Some(&scores),
                ghosts: false,
                studs: false,
                lego: None,
            },
            &mut out,
        );
        // The current brick is lightened, but red still dominates.
        assert!(out[0].colour[0] > out[0].colour[1]);
    }

    #[test]
    fn plate_and_voxels() {
        let d = Dims::new(3, 2, 2).unwrap();
        let mut out = Vec::new();
        plate(d, true, false, &mut out);
        assert_eq!(out.len(), 1 + 6);
        // Under the heat map the plate is grey, not the heat scale's green.
        let mut grey = Vec::new();
        plate(d, false, true, &mut grey);
        let c = grey[0].colour;
        assert!(
            (c[0] - c[1]).abs() < 0.05 && (c[1] - c[2]).abs() < 0.05,
            "{c:?}"
        );
        assert!(
            heat(0.0)[1] - heat(0.0)[0] > 0.2,
            "the heat scale starts green"
        );
        let mut v = VoxelSet::new(d);
        v.insert([1, 1, 1]);
        out.clear();
        voxels(&v, &Paint::new(), &mut out);
        assert_eq!(out.len(), 1);
        assert!((out[0].min[2] - LAYER_HEIGHT).abs() < 1e-6);
        // A solid 5×5×5 block shows only its shell.
        let b = Dims::new(5, 5, 5).unwrap();
        let mut solid = VoxelSet::new(b);
        for i in 0..b.volume() {
            solid.insert(b.cell(i));
        }
        out.clear();
        voxels(&solid, &Paint::new(), &mut out);
        // Hidden: x, y in 1..4, z in 0..4 (the plate covers z = 0 from below).
        assert_eq!(out.len(), 125 - 3 * 3 * 4);
    }
}
