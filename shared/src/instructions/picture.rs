//! Pictures of a build, drawn without a GPU or a browser: a three-quarter
//! view (from the +x, +y side, above) of the bricks placed so far, as vector
//! shapes — filled faces, brick edges, studs — that [`Picture::svg`] writes
//! as SVG (the HTML booklet) and a PDF writer can draw as paths.
//!
//! Bricks are drawn cell by cell (a stud × a layer), only the faces no other
//! cell covers (top, +x and +y), in order of depth along the view direction
//! (nearer cells later): a painter's order of equal cells. Edges are drawn
//! where a face meets another brick or the air, so bricks stay apart even in
//! one colour. The step's new bricks are drawn in full colour with dark
//! edges; earlier bricks are washed out. A new brick with nothing under it
//! and a built brick over it is pressed on from below: an arrow points up at
//! it.

use std::collections::HashMap;
use std::fmt::Write as _;

use crate::brick::{BrickKind, Library, Rgb};
use crate::colour::brick_colour;
use crate::placement::Placement;
use smallvec::SmallVec;

/// A layer's height in studs (a brick is 9.6 mm tall, a stud pitch 8 mm).
const LAYER: f64 = 1.2;
/// cos 30°, sin 30°.
const COS: f64 = 0.866_025_403_784_438_6;
const SIN: f64 = 0.5;

/// A filled polygon with an optional outline.
#[derive(Debug, Clone, PartialEq)]
pub struct Face {
    /// Corners, screen units (studs), y down.
    pub points: Vec<[f64; 2]>,
    /// Fill.
    pub fill: Rgb,
    /// Whether it belongs to a brick the step adds.
    pub new: bool,
    /// The brick it belongs to (an index into the placements drawn).
    pub brick: usize,
}

/// A line segment.
#[derive(Debug, Clone, PartialEq)]
pub struct Edge {
    /// From, to.
    pub ends: [[f64; 2]; 2],
    /// Colour.
    pub colour: Rgb,
    /// Width, screen units.
    pub width: f64,
}

/// Something drawn, in order.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// A face.
    Face(Face),
    /// An edge.
    Edge(Edge),
    /// A stud's top: an ellipse (centre, radii, fill).
    Stud([f64; 2], [f64; 2], Rgb),
}

/// A drawn picture: shapes in painter's order and their bounds.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Picture {
    /// In order, back to front.
    pub shapes: Vec<Shape>,
    /// `[min_x, min_y, max_x, max_y]`.
    pub bounds: [f64; 4],
    /// Quarter turns the model is shown turned (0: the usual view, from
    /// the +x, +y side).
    pub turns: u8,
}

fn project(x: f64, y: f64, z: f64) -> [f64; 2] {
    [(x - y) * COS, (x + y) * SIN - z * LAYER]
}

/// `c` washed out towards white (earlier bricks).
fn washed(c: Rgb) -> Rgb {
    c.map(|v| (v as f64 * 0.35 + 255.0 * 0.65).round() as u8)
}

fn shade(c: Rgb, f: f64) -> Rgb {
    c.map(|v| (v as f64 * f).round().clamp(0.0, 255.0) as u8)
}

/// The colours bricks are drawn in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Palette {
    /// Each kind's own display colour (the paper's figure colours for the
    /// standard kinds), as the web app shows them.
    #[default]
    Kind,
    /// Each brick's LEGO colour: the colour painted on it, else the
    /// catalogue colour its kind is bought in (the parts list's and the
    /// BrickLink list's colour: [`crate::colour::brick_colour`]).
    Lego,
}

impl Palette {
    /// The names, as `--colours` and `?colours=` take them.
    pub const NAMES: [&'static str; 2] = ["kind", "lego"];

    /// By name: `kind` or `lego`.
    pub fn parse(s: &str) -> Result<Palette, String> {
        match s {
            "kind" => Ok(Palette::Kind),
            "lego" => Ok(Palette::Lego),
            _ => Err(format!("expected kind or lego, got {s:?}")),
        }
    }

    /// The colour a brick of `kind` painted `painted` (an LDraw code) is
    /// drawn in.
    pub fn colour(self, kind: &BrickKind, painted: Option<u32>) -> Rgb {
        match self {
            Palette::Kind => kind.colour,
            Palette::Lego => brick_colour(kind, painted).rgb,
        }
    }
}

/// How the bricks of a picture are coloured: the palette, and the plan's
/// paint (an LDraw code per placement, as [`crate::format::plan::Plan`]'s
/// `colours`; empty: none painted).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Colouring<'a> {
    /// The palette.
    pub palette: Palette,
    /// Per placement, its painted colour.
    pub paint: &'a [Option<u32>],
}

impl Colouring<'_> {
    /// The colour placement `i`, of `kind`, is drawn in.
    pub fn colour(&self, i: usize, kind: &BrickKind) -> Rgb {
        self.palette
            .colour(kind, self.paint.get(i).copied().flatten())
    }
}

impl From<Palette> for Colouring<'static> {
    fn from(palette: Palette) -> Self {
        Colouring {
            palette,
            paint: &[],
        }
    }
}

/// The build of `placed` (in order) with `new` (indices into `placed`)
/// highlighted, from the usual side, in the kinds' colours.
pub fn draw(placed: &[Placement], new: &[usize], library: &Library) -> Picture {
    draw_turned(placed, new, library, Palette::Kind.into(), 0)
}

/// A point `(x, y)` of the plate after the model is turned `turns` quarter
/// turns anticlockwise (seen from above) about the vertical: the camera
/// moved round the model the other way.
fn turn_point(turns: u8, x: f64, y: f64) -> (f64, f64) {
    (0..turns % 4).fold((x, y), |(x, y), _| (-y, x))
}

/// The cell `(x, y)` (a unit square from its corner) after `turns` quarter
/// turns: the square's new lower corner.
fn turn_cell(turns: u8, x: i64, y: i64) -> (i64, i64) {
    (0..turns % 4).fold((x, y), |(x, y), _| (-y - 1, x))
}

/// [`draw`] with the model turned `turns` quarter turns about the vertical
/// (0 to 3; the three-quarter view then shows other sides).
pub fn draw_turned(
    placed: &[Placement],
    new: &[usize],
    library: &Library,
    colouring: Colouring<'_>,
    turns: u8,
) -> Picture {
    // Cell (turned) → brick index.
    let mut owner: HashMap<(i64, i64, i64), usize> = HashMap::new();
    for (i, p) in placed.iter().enumerate() {
        for c in p.footprint(library).cells() {
            let (x, y) = turn_cell(turns, c[0] as i64, c[1] as i64);
            owner.insert((x, y, c[2] as i64), i);
        }
    }
    let is_new = |i: usize| new.contains(&i);
    let mut cells: Vec<((i64, i64, i64), usize)> = owner.iter().map(|(c, b)| (*c, *b)).collect();
    // Depth along the view direction (1, 1, 2 sin 30° / LAYER) = (1, 1, 5/6).
    cells.sort_by_key(|((x, y, z), _)| (6 * (x + y) + 5 * z, *z, *x));
    let mut shapes = Vec::new();
    for ((x, y, z), b) in cells {
        let colour = colouring.colour(b, library.kind(placed[b].kind));
        let base = if is_new(b) { colour } else { washed(colour) };
        let edge_colour = if is_new(b) {
            [20, 20, 20]
        } else {
            [150, 150, 150]
        };
        let width = if is_new(b) { 0.06 } else { 0.03 };
        let other = |dx: i64, dy: i64, dz: i64| owner.get(&(x + dx, y + dy, z + dz)) != Some(&b);
        let empty = |dx: i64, dy: i64, dz: i64| !owner.contains_key(&(x + dx, y + dy, z + dz));
        let (fx, fy, fz) = (x as f64, y as f64, z as f64);
        let mut face = |corners: [[f64; 3]; 4], fill: Rgb, edges: [bool; 4]| {
            let pts: Vec<[f64; 2]> = corners.iter().map(|c| project(c[0], c[1], c[2])).collect();
            shapes.push(Shape::Face(Face {
                points: pts.clone(),
                fill,
                new: is_new(b),
                brick: b,
            }));
            for k in 0..4 {
                if edges[k] {
                    shapes.push(Shape::Edge(Edge {
                        ends: [pts[k], pts[(k + 1) % 4]],
                        colour: edge_colour,
                        width,
                    }));
                }
            }
        };
        // +x face (x + 1), +y face (y + 1), then the top.
        if empty(1, 0, 0) {
            let xx = fx + 1.0;
            face(
                [
                    [xx, fy, fz],
                    [xx, fy + 1.0, fz],
                    [xx, fy + 1.0, fz + 1.0],
                    [xx, fy, fz + 1.0],
                ],
                shade(base, 0.78),
                [true, other(0, 1, 0), true, other(0, -1, 0)],
            );
        }
        if empty(0, 1, 0) {
            let yy = fy + 1.0;
            face(
                [
                    [fx, yy, fz],
                    [fx + 1.0, yy, fz],
                    [fx + 1.0, yy, fz + 1.0],
                    [fx, yy, fz + 1.0],
                ],
                shade(base, 0.62),
                [true, other(1, 0, 0), true, other(-1, 0, 0)],
            );
        }
        if empty(0, 0, 1) {
            let zz = fz + 1.0;
            face(
                [
                    [fx, fy, zz],
                    [fx + 1.0, fy, zz],
                    [fx + 1.0, fy + 1.0, zz],
                    [fx, fy + 1.0, zz],
                ],
                base,
                [
                    other(0, -1, 0),
                    other(1, 0, 0),
                    other(0, 1, 0),
                    other(-1, 0, 0),
                ],
            );
            let c = project(fx + 0.5, fy + 0.5, zz);
            shapes.push(Shape::Stud(
                [c[0], c[1] - 0.1],
                [0.3 * COS * 1.2, 0.3 * SIN * 1.2],
                shade(base, 1.12),
            ));
        }
    }
    // Pressed on from below: nothing under it, a built brick over it.
    for &i in new {
        let f = placed[i].footprint(library);
        if super::pressed_from_below(placed, i, library) {
            let (cx, cy) = turn_point(
                turns,
                (f.x0 + f.x1) as f64 / 2.0,
                (f.y0 + f.y1) as f64 / 2.0,
            );
            let tip = project(cx, cy, f.z as f64);
            let tail = [tip[0], tip[1] + 2.2];
            let red = [200, 30, 30];
            let w = 0.12;
            for ends in [
                [tail, [tip[0], tip[1] + 0.2]],
                [[tip[0] - 0.35, tip[1] + 0.6], [tip[0], tip[1] + 0.2]],
                [[tip[0] + 0.35, tip[1] + 0.6], [tip[0], tip[1] + 0.2]],
            ] {
                shapes.push(Shape::Edge(Edge {
                    ends,
                    colour: red,
                    width: w,
                }));
            }
        }
    }
    let mut b = [f64::MAX, f64::MAX, f64::MIN, f64::MIN];
    let mut grow = |p: &[f64; 2]| {
        b[0] = b[0].min(p[0]);
        b[1] = b[1].min(p[1]);
        b[2] = b[2].max(p[0]);
        b[3] = b[3].max(p[1]);
    };
    for s in &shapes {
        match s {
            Shape::Face(f) => f.points.iter().for_each(&mut grow),
            Shape::Edge(e) => e.ends.iter().for_each(&mut grow),
            Shape::Stud(c, r, _) => {
                grow(&[c[0] - r[0], c[1] - r[1]]);
                grow(&[c[0] + r[0], c[1] + r[1]]);
            }
        }
    }
    if shapes.is_empty() {
        b = [0.0, 0.0, 1.0, 1.0];
    }
    Picture {
        shapes,
        bounds: b,
        turns: turns % 4,
    }
}

/// A new brick counts as seen when at least this share of the faces drawn
/// for it shows in the picture (the rest hidden behind nearer bricks).
pub const SEEN_SHARE: f64 = 0.2;

/// Pixels per stud of the coverage test.
const COVERAGE_SCALE: f64 = 6.0;

/// For each of `new` (indices into the bricks drawn), the share of its
/// drawn faces' area that shows in `pic` (0 when none of its faces is
/// drawn at all: it is walled in), by drawing brick ids, nearer over
/// farther, at a coarse scale.
pub fn seen_shares(pic: &Picture, new: &[usize]) -> Vec<f64> {
    const NONE: u32 = u32::MAX;
    let [x0, y0, x1, y1] = pic.bounds;
    let (w, h) = (
        ((x1 - x0) * COVERAGE_SCALE).ceil() as usize + 1,
        ((y1 - y0) * COVERAGE_SCALE).ceil() as usize + 1,
    );
    let mut canvas = Canvas::blank(w, h, NONE, [x0, y0], COVERAGE_SCALE);
    let mut alone = vec![0usize; new.len()];
    let mut own = Canvas::blank(w, h, false, [x0, y0], COVERAGE_SCALE);
    for (k, &b) in new.iter().enumerate() {
        own.px.fill(false);
        for s in &pic.shapes {
            if let Shape::Face(f) = s {
                if f.brick == b {
                    let pts: Vec<[f64; 2]> = f.points.iter().map(|p| own.at(*p)).collect();
                    own.fill_convex(&pts, true);
                }
            }
        }
        alone[k] = own.px.iter().filter(|&&v| v).count();
    }
    for s in &pic.shapes {
        if let Shape::Face(f) = s {
            let pts: Vec<[f64; 2]> = f.points.iter().map(|p| canvas.at(*p)).collect();
            canvas.fill_convex(&pts, f.brick as u32);
        }
    }
    new.iter()
        .zip(&alone)
        .map(|(&b, &total)| {
            if total == 0 {
                return 0.0;
            }
            let seen = canvas.px.iter().filter(|&&v| v == b as u32).count();
            seen as f64 / total as f64
        })
        .collect()
}

/// The build after a step, from the usual side unless a new brick would
/// hide there (less than [`SEEN_SHARE`] of it showing): then turned the
/// quarter turns that show the most new bricks (ties: the fewest turns,
/// then the most shown in all), with a turn mark.
pub fn draw_step(
    placed: &[Placement],
    new: &[usize],
    library: &Library,
    colouring: Colouring<'_>,
) -> Picture {
    let usual = draw_turned(placed, new, library, colouring, 0);
    let score = |pic: &Picture| {
        let shares = seen_shares(pic, new);
        let seen = shares.iter().filter(|&&s| s >= SEEN_SHARE).count();
        (seen, shares.iter().sum::<f64>())
    };
    let (seen, _) = score(&usual);
    if seen == new.len() {
        return usual;
    }
    let mut best = (usual, score_key(seen, 0.0));
    for turns in [1, 3, 2] {
        let pic = draw_turned(placed, new, library, colouring, turns);
        let (seen, sum) = score(&pic);
        let key = score_key(seen, sum);
        if key > best.1 {
            best = (pic, key);
        }
        if seen == new.len() {
            break;
        }
    }
    let mut pic = best.0;
    if pic.turns != 0 {
        pic.mark_turn();
    }
    pic
}

/// What a step's picture says of its view when it is turned: the sides of
/// the model it shows (the usual view shows the +x and +y sides).
pub fn view_note(turns: u8) -> Option<&'static str> {
    match turns % 4 {
        1 => Some("turned: seen from the +x, -y side"),
        2 => Some("turned: seen from the -x, -y side"),
        3 => Some("turned: seen from the -x, +y side"),
        _ => None,
    }
}

/// Orders views: more new bricks seen, then more seen in all (in
/// thousandths, so that the usual view keeps a tie).
fn score_key(seen: usize, sum: f64) -> (usize, u64) {
    (seen, (sum * 1000.0).round() as u64)
}

impl Picture {
    /// Adds the turn mark, a round arrow at the top right: the model is
    /// shown turned (the booklet says by how much).
    fn mark_turn(&mut self) {
        let [_, y0, x1, _] = self.bounds;
        let (cx, cy, r) = (x1 + 0.9, y0 + 0.9, 0.7);
        let colour = [30, 90, 200];
        let n = 10;
        let pt = |k: usize| {
            let t = std::f64::consts::PI * (0.2 + 1.4 * k as f64 / n as f64);
            [cx + r * t.cos(), cy - r * t.sin()]
        };
        for k in 0..n {
            self.shapes.push(Shape::Edge(Edge {
                ends: [pt(k), pt(k + 1)],
                colour,
                width: 0.14,
            }));
        }
        // The arrowhead at the arc's end.
        let tip = pt(n);
        for d in [[0.45, -0.1], [0.05, -0.45]] {
            self.shapes.push(Shape::Edge(Edge {
                ends: [tip, [tip[0] + d[0], tip[1] + d[1]]],
                colour,
                width: 0.14,
            }));
        }
        self.bounds[2] = self.bounds[2].max(cx + r + 0.2);
        self.bounds[1] = self.bounds[1].min(cy - r - 0.2);
    }
}

/// The outline of a stud's top of fill `c`.
pub(crate) fn stud_rim(c: Rgb) -> Rgb {
    shade(c, 0.8)
}

fn hex(c: Rgb) -> String {
    format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2])
}

impl Picture {
    /// The picture as an SVG element `width` CSS pixels wide (height to
    /// scale), with a small margin.
    pub fn svg(&self, width: f64) -> String {
        let [x0, y0, x1, y1] = self.bounds;
        let m = 0.3;
        let (w, h) = (x1 - x0 + 2.0 * m, y1 - y0 + 2.0 * m);
        let height = width * h / w;
        let mut out = String::new();
        let _ = write!(
            out,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0}" height="{height:.0}" viewBox="{:.3} {:.3} {w:.3} {h:.3}" stroke-linejoin="round">"#,
            x0 - m,
            y0 - m
        );
        for s in &self.shapes {
            match s {
                Shape::Face(f) => {
                    let pts: Vec<String> = f
                        .points
                        .iter()
                        .map(|p| format!("{:.3},{:.3}", p[0], p[1]))
                        .collect();
                    let c = hex(f.fill);
                    let _ = write!(
                        out,
                        r#"<polygon points="{}" fill="{c}" stroke="{c}" stroke-width="0.02"/>"#,
                        pts.join(" ")
                    );
                }
                Shape::Edge(e) => {
                    let _ = write!(
                        out,
                        r#"<line x1="{:.3}" y1="{:.3}" x2="{:.3}" y2="{:.3}" stroke="{}" stroke-width="{:.3}" stroke-linecap="round"/>"#,
                        e.ends[0][0],
                        e.ends[0][1],
                        e.ends[1][0],
                        e.ends[1][1],
                        hex(e.colour),
                        e.width
                    );
                }
                Shape::Stud(c, r, fill) => {
                    let _ = write!(
                        out,
                        r#"<ellipse cx="{:.3}" cy="{:.3}" rx="{:.3}" ry="{:.3}" fill="{}" stroke="{}" stroke-width="0.02"/>"#,
                        c[0],
                        c[1],
                        r[0],
                        r[1],
                        hex(*fill),
                        hex(stud_rim(*fill))
                    );
                }
            }
        }
        out.push_str("</svg>");
        out
    }
}

/// An RGB image.
#[derive(Debug, Clone, PartialEq)]
pub struct Raster {
    /// Pixels across.
    pub width: u32,
    /// Pixels down.
    pub height: u32,
    /// Row-major RGB.
    pub rgb: Vec<u8>,
}

impl Raster {
    /// The pixel at `(x, y)`.
    pub fn pixel(&self, x: u32, y: u32) -> Rgb {
        let i = 3 * (y as usize * self.width as usize + x as usize);
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
    }

    /// As a PNG file.
    pub fn png(&self) -> Vec<u8> {
        let mut out = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut out, self.width, self.height);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            enc.set_deflate_compression(png::DeflateCompression::Level(PNG_LEVEL));
            // Of the row filters, Sub gives the smallest files on the
            // pictures (flat faces, a pixel much like the one before it).
            enc.set_filter(png::Filter::Sub);
            if let Ok(mut w) = enc.write_header() {
                let _ = w.write_image_data(&self.rgb);
            }
        }
        out
    }
}

/// The pictures' zlib level: 1, the fastest of miniz's matching levels.
/// Against the default 6 on the tower's 253 step pictures (`cargo bench
/// --bench instructions -- pictures`) it encodes in a quarter of the time
/// for files 44 % larger; the booklet's pictures come after its grouping, so
/// their time is past any time limit given.
const PNG_LEVEL: u8 = 1;

/// Supersampling per axis: 2 × 2 samples a pixel (3 × 3 drew a pixel's
/// edges in 10 shades instead of 5, for 2.25 times the samples to fill and
/// average, and 20 % larger PNGs at [`PNG_LEVEL`]).
const SUPER: usize = 2;

/// The first pixel whose centre (`k + 0.5`) is at or past `v`, at least 0:
/// `ceil(v - 0.5)` without a call to `ceil` (not inlined without SSE4.1).
fn first_centre(v: f64) -> usize {
    let t = v - 0.5;
    if t <= 0.0 {
        return 0;
    }
    let k = t as usize;
    k + usize::from((k as f64) < t)
}

/// The first pixel whose centre is past `v`, at least 0: `floor(v - 0.5) + 1`.
fn first_centre_past(v: f64) -> usize {
    let t = v - 0.5;
    if t < 0.0 {
        0
    } else {
        t as usize + 1
    }
}

/// A white canvas drawn at `SUPER`× and averaged down.
struct Canvas<P = Rgb> {
    w: usize,
    h: usize,
    px: Vec<P>,
    /// Screen units → canvas pixels: `(p - origin) * scale`.
    origin: [f64; 2],
    scale: f64,
}

impl<P: Copy> Canvas<P> {
    /// A `w × h` canvas of `fill`; screen units map to it by `origin`, `scale`.
    fn blank(w: usize, h: usize, fill: P, origin: [f64; 2], scale: f64) -> Self {
        Canvas {
            w,
            h,
            px: vec![fill; w * h],
            origin,
            scale,
        }
    }

    fn at(&self, p: [f64; 2]) -> [f64; 2] {
        [
            (p[0] - self.origin[0]) * self.scale,
            (p[1] - self.origin[1]) * self.scale,
        ]
    }

    /// Fills a convex polygon (canvas pixels), pixel centres inside.
    fn fill_convex(&mut self, pts: &[[f64; 2]], c: P) {
        if pts.len() < 3 {
            return;
        }
        // The edges that are not level, each over the rows `[lo, hi)` of its
        // ends' heights: its lower end and its run per unit of height.
        let mut edges: SmallVec<[[f64; 4]; 8]> = SmallVec::new();
        let (mut y0, mut y1) = (f64::MAX, f64::MIN);
        for (k, &a) in pts.iter().enumerate() {
            let b = pts[if k + 1 == pts.len() { 0 } else { k + 1 }];
            y0 = y0.min(a[1]);
            y1 = y1.max(a[1]);
            if a[1] != b[1] {
                let (lo, hi) = if a[1] < b[1] { (a, b) } else { (b, a) };
                edges.push([lo[1], hi[1], lo[0], (hi[0] - lo[0]) / (hi[1] - lo[1])]);
            }
        }
        for row in first_centre(y0)..first_centre_past(y1).min(self.h) {
            let y = row as f64 + 0.5;
            let (mut lo, mut hi) = (f64::MAX, f64::MIN);
            for e in &edges {
                if e[0] <= y && y < e[1] {
                    let x = e[2] + (y - e[0]) * e[3];
                    lo = lo.min(x);
                    hi = hi.max(x);
                }
            }
            self.span(row, lo, hi, c);
        }
    }

    /// Fills the pixels of `row` whose centres lie in `[lo, hi]`.
    fn span(&mut self, row: usize, lo: f64, hi: f64, c: P) {
        if lo > hi {
            return;
        }
        let (from, to) = (first_centre(lo), first_centre_past(hi).min(self.w));
        if from < to {
            self.px[row * self.w + from..row * self.w + to].fill(c);
        }
    }

    fn line(&mut self, a: [f64; 2], b: [f64; 2], width: f64, c: P) {
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let len = (dx * dx + dy * dy).sqrt().max(1e-9);
        let (nx, ny) = (-dy / len * width / 2.0, dx / len * width / 2.0);
        let (ex, ey) = (dx / len * width / 2.0, dy / len * width / 2.0);
        self.fill_convex(
            &[
                [a[0] + nx - ex, a[1] + ny - ey],
                [b[0] + nx + ex, b[1] + ny + ey],
                [b[0] - nx + ex, b[1] - ny + ey],
                [a[0] - nx - ex, a[1] - ny - ey],
            ],
            c,
        );
    }

    /// Fills the ellipse of `centre` and radii `r` (canvas pixels), pixel
    /// centres inside.
    fn ellipse(&mut self, centre: [f64; 2], r: [f64; 2], c: P) {
        if r[0] <= 0.0 || r[1] <= 0.0 {
            return;
        }
        for row in first_centre(centre[1] - r[1])..first_centre_past(centre[1] + r[1]).min(self.h) {
            let t = (row as f64 + 0.5 - centre[1]) / r[1];
            let half = r[0] * (1.0 - t * t).max(0.0).sqrt();
            self.span(row, centre[0] - half, centre[0] + half, c);
        }
    }
}

impl Picture {
    /// The picture as an image `width` pixels wide (height to scale, at
    /// most `width`), antialiased by supersampling.
    pub fn raster(&self, width: u32) -> Raster {
        let [x0, y0, x1, y1] = self.bounds;
        let m = 0.3;
        let (w, h) = (x1 - x0 + 2.0 * m, y1 - y0 + 2.0 * m);
        let width = width.max(8);
        let scale = (width as f64 / w).min(width as f64 / h);
        let out_w = ((w * scale).ceil() as u32).max(1);
        let out_h = ((h * scale).ceil() as u32).max(1);
        let (cw, ch) = (out_w as usize * SUPER, out_h as usize * SUPER);
        // Pixels as 0xRRGGBB: a span is filled a word at a time.
        let pack = |c: Rgb| (c[0] as u32) << 16 | (c[1] as u32) << 8 | c[2] as u32;
        let mut canvas = Canvas::blank(
            cw,
            ch,
            pack([255, 255, 255]),
            [x0 - m, y0 - m],
            scale * SUPER as f64,
        );
        for s in &self.shapes {
            match s {
                Shape::Face(f) => {
                    let pts: SmallVec<[[f64; 2]; 4]> =
                        f.points.iter().map(|p| canvas.at(*p)).collect();
                    canvas.fill_convex(&pts, pack(f.fill));
                }
                Shape::Edge(e) => {
                    let (a, b) = (canvas.at(e.ends[0]), canvas.at(e.ends[1]));
                    let wpx = (e.width * canvas.scale).max(SUPER as f64 * 0.6);
                    canvas.line(a, b, wpx, pack(e.colour));
                }
                Shape::Stud(c, r, fill) => {
                    let c = canvas.at(*c);
                    let r = [r[0] * canvas.scale, r[1] * canvas.scale];
                    canvas.ellipse(c, [r[0] + 1.0, r[1] + 1.0], pack(shade(*fill, 0.8)));
                    canvas.ellipse(c, r, pack(*fill));
                }
            }
        }
        // Each pixel the mean of its SUPER × SUPER samples, rounded: the
        // samples are summed with their channels spread into 16-bit lanes
        // of a u64 (no carry: at most 9 × 255 a lane).
        let spread = |p: u32| {
            let p = p as u64;
            (p & 0xff) | (p & 0xff00) << 8 | (p & 0xff_0000) << 16
        };
        let (ow, oh) = (out_w as usize, out_h as usize);
        let n = (SUPER * SUPER) as u64;
        let mut rgb = Vec::with_capacity(ow * oh * 3);
        let mut sum = vec![0u64; ow];
        for y in 0..oh {
            sum.fill(0);
            for row in canvas.px[y * SUPER * cw..(y + 1) * SUPER * cw].chunks_exact(cw) {
                for (acc, cell) in sum.iter_mut().zip(row.chunks_exact(SUPER)) {
                    *acc += cell.iter().map(|&p| spread(p)).sum::<u64>();
                }
            }
            for &acc in &sum {
                let lane = |k: u32| (((acc >> (16 * k)) & 0xffff) + n / 2) / n;
                rgb.extend([lane(2) as u8, lane(1) as u8, lane(0) as u8]);
            }
        }
        Raster {
            width: out_w,
            height: out_h,
            rgb,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The pixels of `c` set to `v`, as (column, row).
    fn set(c: &Canvas<u8>, v: u8) -> Vec<(usize, usize)> {
        (0..c.px.len())
            .filter(|&i| c.px[i] == v)
            .map(|i| (i % c.w, i / c.w))
            .collect()
    }

    #[test]
    fn a_polygon_fills_the_pixels_whose_centres_it_holds() {
        let mut c = Canvas::blank(12, 10, 0u8, [0.0, 0.0], 1.0);
        // Centres x + 0.5 in [2, 7], y + 0.5 in [3, 6).
        c.fill_convex(&[[2.0, 3.0], [7.0, 3.0], [7.0, 6.0], [2.0, 6.0]], 1);
        let want: Vec<(usize, usize)> = (3..6).flat_map(|y| (2..7).map(move |x| (x, y))).collect();
        assert_eq!(set(&c, 1), want);
        // A triangle: row 1 (centre 1.5) spans x in [0, 1.5], so columns 0
        // and 1; row 2 spans [0, 2.5], columns 0 to 2.
        let mut t = Canvas::blank(12, 10, 0u8, [0.0, 0.0], 1.0);
        t.fill_convex(&[[0.0, 0.0], [0.0, 3.0], [3.0, 3.0]], 1);
        assert_eq!(set(&t, 1), [(0, 0), (0, 1), (1, 1), (0, 2), (1, 2), (2, 2)]);
        // Off the canvas on every side: clipped, no panic.
        let mut o = Canvas::blank(4, 4, 0u8, [0.0, 0.0], 1.0);
        o.fill_convex(&[[-5.0, -5.0], [9.0, -5.0], [9.0, 9.0], [-5.0, 9.0]], 1);
        assert_eq!(set(&o, 1).len(), 16);
        o.fill_convex(&[[-9.0, 1.0], [-5.0, 1.0], [-5.0, 3.0]], 2);
        o.fill_convex(&[[f64::NAN, 1.0], [2.0, f64::NAN], [3.0, 3.0]], 2);
        assert!(set(&o, 2).is_empty());
    }

    #[test]
    fn an_ellipse_fills_its_area_symmetrically() {
        let mut c = Canvas::blank(40, 30, 0u8, [0.0, 0.0], 1.0);
        c.ellipse([20.0, 15.0], [12.0, 7.0], 1);
        let px = set(&c, 1);
        let area = std::f64::consts::PI * 12.0 * 7.0;
        assert!((px.len() as f64 - area).abs() < 0.03 * area, "{}", px.len());
        // Mirrored through the centre (pixel centres 19.5 ± k, 14.5 ± k).
        for &(x, y) in &px {
            assert!(px.contains(&(39 - x, y)) && px.contains(&(x, 29 - y)));
        }
        assert!(px.contains(&(8, 14)) && !px.contains(&(7, 14)));
        // Zero radii fill nothing.
        c.ellipse([5.0, 5.0], [0.0, 3.0], 2);
        assert!(set(&c, 2).is_empty());
    }

    #[test]
    fn new_bricks_are_drawn_in_their_colour_and_earlier_ones_washed_out() {
        let lib = Library::standard();
        let b24 = lib.index_of(2).unwrap();
        let b22 = lib.index_of(12).unwrap();
        let placed = [
            Placement::new(&lib, b24, 0, 0, 0, 0),
            Placement::new(&lib, b22, 0, 0, 1, 0),
        ];
        let pic = draw(&placed, &[1], &lib);
        let faces: Vec<&Face> = pic
            .shapes
            .iter()
            .filter_map(|s| match s {
                Shape::Face(f) => Some(f),
                _ => None,
            })
            .collect();
        assert!(!faces.is_empty());
        let new_tops: Vec<Rgb> = faces.iter().filter(|f| f.new).map(|f| f.fill).collect();
        let old: Vec<Rgb> = faces.iter().filter(|f| !f.new).map(|f| f.fill).collect();
        assert!(new_tops.contains(&lib.kind(b22).colour));
        assert!(!old.is_empty());
        // No earlier face has a new brick's colour.
        assert!(
            old.iter().all(|c| !new_tops.contains(c)),
            "{old:?} vs {new_tops:?}"
        );
        // 2x2 on 2x4: 4 top cells of the 2x2, 4 uncovered of the 2x4.
        let studs = pic
            .shapes
            .iter()
            .filter(|s| matches!(s, Shape::Stud(..)))
            .count();
        assert_eq!(studs, 8);
        let svg = pic.svg(200.0);
        assert!(svg.starts_with("<svg") && svg.ends_with("</svg>"));
        assert_eq!(svg.matches("<ellipse").count(), 8);
        // The image: not blank; the new brick's top colour is there, and
        // the earlier brick's washed colour, and they differ.
        let img = pic.raster(240);
        assert!(img.width <= 240 && img.height <= 240 && img.width > 100);
        let count = |c: Rgb| {
            (0..img.height)
                .flat_map(|y| (0..img.width).map(move |x| (x, y)))
                .filter(|&(x, y)| img.pixel(x, y) == c)
                .count()
        };
        let new_top = lib.kind(b22).colour;
        let old_top = washed(lib.kind(b24).colour);
        assert_ne!(new_top, old_top);
        assert!(count(new_top) > 200, "{}", count(new_top));
        assert!(count(old_top) > 50, "{}", count(old_top));
        assert!(count([255, 255, 255]) < (img.width * img.height) as usize);
        let png = img.png();
        assert_eq!(&png[1..4], b"PNG");
    }

    #[test]
    fn a_brick_pressed_on_from_below_gets_an_arrow() {
        let lib = Library::standard();
        let b11 = lib.index_of(10).unwrap();
        let b24 = lib.index_of(2).unwrap();
        let red = |p: &Picture| {
            p.shapes
                .iter()
                .filter(|s| matches!(s, Shape::Edge(e) if e.colour == [200, 30, 30]))
                .count()
        };
        // A 1x1 hung under the far end of a 2x4 that rests on a column.
        let hanging = [
            Placement::new(&lib, b11, 0, 0, 0, 0),
            Placement::new(&lib, b11, 0, 0, 1, 0),
            Placement::new(&lib, b24, 0, 0, 2, 1),
            Placement::new(&lib, b11, 3, 0, 1, 0),
        ];
        assert_eq!(red(&draw(&hanging, &[3], &lib)), 3);
        // The same brick set on the plate gets none.
        let on_plate = [
            hanging[0],
            hanging[1],
            hanging[2],
            Placement { z: 0, ..hanging[3] },
        ];
        assert_eq!(red(&draw(&on_plate, &[3], &lib)), 0);
    }

    #[test]
    fn the_lego_palette_draws_the_catalogue_colours() {
        let lib = Library::standard();
        let b24 = lib.index_of(2).unwrap();
        let p = [Placement::new(&lib, b24, 0, 0, 0, 0)];
        let tops = |colouring| -> Vec<Rgb> {
            draw_turned(&p, &[0], &lib, colouring, 0)
                .shapes
                .iter()
                .filter_map(|s| match s {
                    Shape::Face(f) => Some(f.fill),
                    _ => None,
                })
                .collect()
        };
        let lego = crate::colour::part_colour(lib.kind(b24)).rgb;
        assert!(tops(Palette::Lego.into()).contains(&lego));
        assert!(!tops(Palette::Kind.into()).contains(&lego));
        assert!(tops(Palette::Kind.into()).contains(&lib.kind(b24).colour));
        // A painted brick is drawn in its paint in the LEGO palette only.
        let white = [Some(15)];
        let painted = |palette| Colouring {
            palette,
            paint: &white,
        };
        assert!(tops(painted(Palette::Lego)).contains(&[255, 255, 255]));
        assert!(!tops(painted(Palette::Lego)).contains(&lego));
        assert!(tops(painted(Palette::Kind)).contains(&lib.kind(b24).colour));
        assert_eq!(Palette::parse("lego"), Ok(Palette::Lego));
        assert!(Palette::parse("rainbow")
            .unwrap_err()
            .contains("kind or lego"));
    }

    #[test]
    fn turning_four_times_is_no_turn() {
        for (x, y) in [(0, 0), (3, -2), (-5, 7)] {
            assert_eq!(turn_cell(4, x, y), (x, y));
            assert_eq!(turn_cell(1, x, y), (-y - 1, x));
            assert_eq!(turn_point(2, x as f64, y as f64), (-x as f64, -y as f64));
        }
    }

    /// A 1x1 in the corner of the plate behind a tall block on its +x and
    /// +y sides: hidden from the usual side.
    fn corner_behind_block(lib: &Library) -> (Vec<Placement>, usize) {
        let b11 = lib.index_of(10).unwrap();
        let b22 = lib.index_of(12).unwrap();
        // 2x2 columns five layers tall at (2, 0), (0, 2) and (2, 2).
        let mut placed: Vec<Placement> = (0..5)
            .flat_map(|z| {
                [(2, 0), (0, 2), (2, 2)].map(|(x, y)| Placement::new(lib, b22, x, y, z, 0))
            })
            .collect();
        placed.push(Placement::new(lib, b11, 0, 0, 0, 0));
        let new = placed.len() - 1;
        (placed, new)
    }

    #[test]
    fn a_hidden_new_brick_turns_the_view_and_a_visible_one_does_not() {
        let lib = Library::standard();
        let (placed, new) = corner_behind_block(&lib);
        let usual = draw(&placed, &[new], &lib);
        let hidden = seen_shares(&usual, &[new])[0];
        assert!(hidden < SEEN_SHARE, "{hidden}");
        let step = draw_step(&placed, &[new], &lib, Palette::Kind.into());
        assert_ne!(step.turns, 0);
        assert!(view_note(step.turns).is_some());
        let seen = seen_shares(&step, &[new])[0];
        assert!(seen >= SEEN_SHARE, "{seen}");
        // The turn mark: blue edges the usual picture lacks.
        let blue = |p: &Picture| {
            p.shapes
                .iter()
                .filter(|s| matches!(s, Shape::Edge(e) if e.colour == [30, 90, 200]))
                .count()
        };
        assert!(blue(&step) > 0 && blue(&usual) == 0);
        // A brick on top of the block shows from the usual side: no turn.
        let b11 = lib.index_of(10).unwrap();
        let mut on_top = placed.clone();
        on_top.pop();
        on_top.push(Placement::new(&lib, b11, 3, 3, 5, 0));
        let top = on_top.len() - 1;
        let pic = draw_step(&on_top, &[top], &lib, Palette::Kind.into());
        assert_eq!(pic.turns, 0);
        assert!(seen_shares(&pic, &[top])[0] >= SEEN_SHARE);
        assert_eq!(view_note(0), None);
    }
}
