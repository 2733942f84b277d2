//! LDraw import: the models people already have (`.ldr`, and `.mpd` with
//! its sub-models), read into a shape and the author's build order.
//!
//! What is read (`docs/formats.md`, "LDraw import"):
//! - **Parts**: the library's kinds that have an LDraw part (the standard
//!   library: 3005, 3004, 3010, 3009, 3008, 3003, 3001, 2456), upright and
//!   turned by a multiple of 90° about the vertical axis, on one stud grid.
//! - **Sub-models**: `0 FILE` sections of an `.mpd`; a type-1 line that
//!   names one places the whole sub-model with its transform (composed down
//!   any depth). Its bricks join the author's order where it is referenced,
//!   in its own order, and the referencing step.
//! - **Steps**: `0 STEP` and `0 ROTSTEP` of the main model end a step; a
//!   sub-model's own steps are not steps of the flattened model (LDraw
//!   inserts a sub-model in the one step that references it).
//! - **Colours**: catalogue codes are kept; 16 (and 24) take the colour of
//!   the referencing line; other codes read as unpainted.
//!
//! Everything else — other parts, drawn geometry (line types 2–5), tilted
//! or mirrored parts, positions off the model's stud grid, two bricks in one
//! place — is an [`Unsupported`] line: the import fails listing every such
//! line, or, with `skip_unsupported`, leaves them out and says so.
//!
//! **The frame.** 20 LDU per stud, 24 per brick layer, −Y up; a brick
//! part's origin is the centre of its top face, long side along LDraw X. A
//! model in brickplan's own frame (every brick on the grid of corners at
//! multiples of 20 LDU, none at negative studs, the lowest with its top at
//! −24: what [`super::export::ldraw`] writes) keeps its positions, so a
//! plan round-trips exactly. Any other model is moved so that its lowest
//! brick stands on the plate and its lowest stud corner is at stud 0; the
//! [`Frame`] records the move, so a reordered model can be written back in
//! the author's coordinates. Strings in, strings out: the page runs this.

use std::collections::{HashMap, HashSet};
use std::fmt;
use std::ops::Range;

use crate::brick::{KindIx, Library};
use crate::grid::{Cell, Dims, Shape, MAX_SIDE};
use crate::limits::{LDRAW_LINES_MAX, STRUCTURE_BRICKS_MAX};
use crate::placement::Placement;

use super::plan::Plan;

/// LDU per stud and per layer.
pub const STUD: i64 = 20;
/// LDU per brick layer.
pub const LAYER: i64 = 24;

/// Sub-models nested deeper than this are refused (a cycle is caught
/// before; this bounds the walk's stack).
const DEPTH_MAX: usize = 64;

/// Where brickplan's grid lies in the author's LDraw coordinates: the LDU
/// position of stud corner (0, 0) and of the plate's top (the bottom of
/// layer 0).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Frame {
    /// LDraw X of stud corner x = 0.
    pub x: i64,
    /// LDraw Y of the bottom of layer 0 (−Y is up).
    pub y: i64,
    /// LDraw Z of stud corner y = 0.
    pub z: i64,
}

impl Frame {
    /// The type-1 position (centre of the top face) of `p`.
    pub fn position(&self, p: &Placement, library: &Library) -> [i64; 3] {
        let (dx, dy) = library.kind(p.kind).extent(p.ori);
        [
            self.x + (2 * i64::from(p.x) + i64::from(dx)) * STUD / 2,
            self.y - LAYER * (i64::from(p.z) + 1),
            self.z + (2 * i64::from(p.y) + i64::from(dy)) * STUD / 2,
        ]
    }
}

/// A line the import could not take, and why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Unsupported {
    /// Line number in the text, from 1.
    pub line: usize,
    /// The part (or sub-model) the line names, where it names one.
    pub part: Option<String>,
    /// Why it is not imported.
    pub reason: String,
}

impl fmt::Display for Unsupported {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "line {}", self.line)?;
        if let Some(p) = &self.part {
            write!(f, " ({p})")?;
        }
        write!(f, ": {}", self.reason)
    }
}

/// Why a model cannot be imported.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ImportError {
    /// Lines the import does not support (every one, in line order).
    #[error("{} unsupported line{}: {}", .0.len(), if .0.len() == 1 { "" } else { "s" }, list(.0))]
    Unsupported(Vec<Unsupported>),
    /// The model as a whole cannot be read (no bricks, too large, a
    /// sub-model that contains itself).
    #[error("{0}")]
    Invalid(String),
}

fn list(u: &[Unsupported]) -> String {
    list_lines(u, 20)
}

/// The first `shown` of `lines` in one line, `; ` between them, and how
/// many more there are.
pub fn list_lines(lines: &[Unsupported], shown: usize) -> String {
    let mut s: Vec<String> = lines.iter().take(shown).map(ToString::to_string).collect();
    if lines.len() > shown {
        s.push(format!("and {} more", lines.len() - shown));
    }
    s.join("; ")
}

/// The file extensions of LDraw models (`.ldr`, `.mpd`, and `.dat` as a
/// single-part file).
pub const EXTENSIONS: [&str; 3] = ["ldr", "mpd", "dat"];

/// Whether a file name names an LDraw model (by [`EXTENSIONS`], any case).
pub fn is_model_name(name: &str) -> bool {
    name.rsplit_once('.')
        .is_some_and(|(_, e)| EXTENSIONS.iter().any(|x| e.eq_ignore_ascii_case(x)))
}

/// The runs of equal neighbours of `keys`: consecutive, non-empty ranges
/// that cover it (the bricks of one step).
pub fn runs<K: PartialEq>(keys: &[K]) -> Vec<Range<usize>> {
    let mut out: Vec<Range<usize>> = Vec::new();
    for (i, k) in keys.iter().enumerate() {
        match out.last_mut() {
            Some(r) if keys[r.start] == *k => r.end = i + 1,
            _ => out.push(i..i + 1),
        }
    }
    out
}

/// An imported model: the shape its bricks fill, and the author's order.
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    /// The model's name (its `0 Name:` line without the extension, else its
    /// title line, else "model").
    pub name: String,
    /// The voxels of its bricks, painted with their colours.
    pub shape: Shape,
    /// The bricks in the author's order, with their colours.
    pub plan: Plan,
    /// The author's steps: consecutive, non-empty ranges of `plan.steps`.
    pub steps: Vec<Range<usize>>,
    /// Each brick's line number in the text (from 1).
    pub lines: Vec<usize>,
    /// Lines left out (only with `skip_unsupported`).
    pub dropped: Vec<Unsupported>,
    /// Where the grid lies in the author's coordinates.
    pub frame: Frame,
    /// The main model's header: its meta lines before its first part or
    /// step (title, `Name:`, `Author:`, …), kept for writing it back.
    pub header: Vec<String>,
}

impl Model {
    /// The author's step (index into `steps`) of brick `i`.
    pub fn step_of(&self, i: usize) -> usize {
        self.steps.partition_point(|r| r.end <= i)
    }
}

/// One parsed line of a file.
#[derive(Debug, Clone)]
enum Item {
    /// A type-1 line.
    Ref {
        line: usize,
        colour: u32,
        /// Row-major 3×3 matrix, then the translation.
        m: [f64; 9],
        t: [f64; 3],
        /// The file it names, as written.
        name: String,
    },
    /// `0 STEP` / `0 ROTSTEP`.
    Step,
    /// A line that can never be imported.
    Bad(Unsupported),
}

/// A file of the text (the whole text, or one `0 FILE` section).
#[derive(Debug, Default)]
struct File {
    items: Vec<Item>,
}

/// A brick of the flattened model, before it is put on the grid.
#[derive(Debug, Clone, Copy)]
struct Raw {
    line: usize,
    kind: KindIx,
    turned: bool,
    /// Centre of the top face, LDU.
    t: [f64; 3],
    colour: Option<u32>,
    step: usize,
}

impl Raw {
    /// The studs it covers along LDraw X and Z: a part's long side runs
    /// along its X unless it is turned.
    fn extent(&self, library: &Library) -> (u32, u32) {
        let k = library.kind(self.kind);
        let (short, long) = (k.size[0].min(k.size[1]), k.size[0].max(k.size[1]));
        if self.turned {
            (short, long)
        } else {
            (long, short)
        }
    }
}

/// The name a type-1 line gives, normalised for lookup (LDraw names are
/// case-insensitive and may use either slash).
fn key(name: &str) -> String {
    name.trim().to_ascii_lowercase().replace('\\', "/")
}

/// The library kind a part name means (`3001.dat`, `parts/3001.dat`).
fn part_kind(library: &Library, name: &str) -> Option<KindIx> {
    let k = key(name);
    let k = k.strip_prefix("parts/").unwrap_or(&k);
    let k = k.strip_suffix(".dat")?;
    library.bricks.iter().position(|b| {
        b.ldraw
            .as_deref()
            .is_some_and(|p| p.eq_ignore_ascii_case(k))
    })
}

/// The rest of `line` after its first `n` whitespace-separated tokens.
fn rest_after(line: &str, n: usize) -> &str {
    let mut s = line.trim_start();
    for _ in 0..n {
        let end = s.find(char::is_whitespace).unwrap_or(s.len());
        s = s[end..].trim_start();
    }
    s.trim_end()
}

/// The files of a text, the main model's name and its header (the meta
/// lines before its first part or step: title, `Name:`, `Author:`, …).
type Split = (Vec<(String, File)>, Option<String>, Vec<String>);

/// Splits the text into its files (one, or the `0 FILE` sections), the
/// main model's name and header.
fn split(text: &str) -> Split {
    let mut files: Vec<(String, File)> = Vec::new();
    let mut current: Option<usize> = None;
    let mut mpd = false;
    let mut name: Option<String> = None;
    let mut title: Option<String> = None;
    let mut in_data = false;
    // Lines of the main model seen so far (its first is its title).
    let mut main_lines = 0;
    let mut header: Vec<String> = Vec::new();
    let mut header_open = true;
    for (n, line) in text.lines().enumerate() {
        let n = n + 1;
        let t: Vec<&str> = line.split_whitespace().collect();
        let Some(&kind) = t.first() else { continue };
        let in_main = files.len() <= 1;
        let first_of_main = in_main && {
            main_lines += 1;
            main_lines == 1 || (mpd && main_lines == 2)
        };
        if in_main && header_open {
            match (kind, t.get(1).copied()) {
                // The main model's own `0 FILE` line opens it.
                ("0", Some("FILE")) => {}
                ("0", Some("NOFILE" | "STEP" | "ROTSTEP")) => header_open = false,
                ("0", _) => header.push(line.trim_end().to_string()),
                _ => header_open = false,
            }
        }
        if kind == "0" {
            match t.get(1).copied() {
                Some("FILE") => {
                    mpd = true;
                    in_data = false;
                    files.push((key(rest_after(line, 2)), File::default()));
                    current = Some(files.len() - 1);
                }
                Some("NOFILE") => current = None,
                Some("!DATA") => in_data = true,
                Some("STEP" | "ROTSTEP") => {
                    if let Some(f) = file_for(&mut files, &mut current, mpd) {
                        f.items.push(Item::Step);
                    }
                }
                Some(s) if s.eq_ignore_ascii_case("name:") && name.is_none() => {
                    name = Some(rest_after(line, 2).to_string());
                }
                Some(s)
                    if first_of_main
                        && title.is_none()
                        && !s.starts_with("//")
                        && !s.starts_with('!') =>
                {
                    title = Some(rest_after(line, 1).to_string());
                }
                _ => {}
            }
            continue;
        }
        if in_data {
            // An embedded file (`0 !DATA`) holds no parts: nothing in it is
            // read until the next `0 FILE`.
            continue;
        }
        let Some(f) = file_for(&mut files, &mut current, mpd) else {
            continue;
        };
        f.items.push(parse_line(n, kind, &t, line));
    }
    let name = name
        .map(|n| {
            let k = n.trim().to_string();
            let lower = k.to_ascii_lowercase();
            match [".ldr", ".mpd", ".dat"]
                .iter()
                .find(|e| lower.ends_with(*e))
            {
                Some(e) => k[..k.len() - e.len()].to_string(),
                None => k,
            }
        })
        .filter(|n| !n.is_empty())
        .or(title.filter(|t| !t.is_empty()));
    (files, name, header)
}

/// The file lines go to: the current `0 FILE` section, or the whole text
/// when it has none (created on first use).
fn file_for<'a>(
    files: &'a mut Vec<(String, File)>,
    current: &mut Option<usize>,
    mpd: bool,
) -> Option<&'a mut File> {
    if mpd {
        return current.map(|i| &mut files[i].1);
    }
    if files.is_empty() {
        files.push((String::new(), File::default()));
    }
    *current = Some(0);
    Some(&mut files[0].1)
}

fn parse_line(n: usize, kind: &str, t: &[&str], line: &str) -> Item {
    let bad = |part: Option<String>, reason: &str| {
        Item::Bad(Unsupported {
            line: n,
            part,
            reason: reason.to_string(),
        })
    };
    match kind {
        "1" => {
            if t.len() < 15 {
                return bad(None, "a type-1 line has 15 fields");
            }
            let name = rest_after(line, 14).to_string();
            let mut v = [0.0; 12];
            for (i, slot) in v.iter_mut().enumerate() {
                match t[i + 2].parse::<f64>() {
                    Ok(x) if x.is_finite() => *slot = x,
                    _ => {
                        return bad(
                            Some(name),
                            "a type-1 line's position and matrix are numbers",
                        )
                    }
                }
            }
            let Ok(colour) = t[1].parse::<u32>() else {
                return bad(Some(name), "a colour code is a number");
            };
            Item::Ref {
                line: n,
                colour,
                t: [v[0], v[1], v[2]],
                m: [v[3], v[4], v[5], v[6], v[7], v[8], v[9], v[10], v[11]],
                name,
            }
        }
        "2" | "3" | "4" | "5" => bad(
            None,
            "drawn geometry (a line, triangle or quad), not a part: only bricks are imported",
        ),
        _ => bad(None, "not an LDraw line (types 0 to 5)"),
    }
}

fn mul(a: &[f64; 9], b: &[f64; 9]) -> [f64; 9] {
    let mut c = [0.0; 9];
    for i in 0..3 {
        for j in 0..3 {
            c[3 * i + j] = (0..3).map(|k| a[3 * i + k] * b[3 * k + j]).sum();
        }
    }
    c
}

fn apply(m: &[f64; 9], t: &[f64; 3], v: &[f64; 3]) -> [f64; 3] {
    let mut o = *t;
    for (i, oi) in o.iter_mut().enumerate() {
        *oi += (0..3).map(|k| m[3 * i + k] * v[k]).sum::<f64>();
    }
    o
}

const EPS: f64 = 1e-3;

/// Whether `m` is a turn by a multiple of 90° about the vertical axis;
/// `Some(turned)` where it is (turned: the part's X runs along LDraw Z).
fn upright_turn(m: &[f64; 9]) -> Option<bool> {
    let near = |a: f64, b: f64| (a - b).abs() < EPS;
    let (c, s) = (m[0], m[2]);
    let turns = [(1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0)];
    let ok = turns.iter().any(|&(tc, ts)| near(c, tc) && near(s, ts))
        && near(m[1], 0.0)
        && near(m[3], 0.0)
        && near(m[4], 1.0)
        && near(m[5], 0.0)
        && near(m[6], -s)
        && near(m[7], 0.0)
        && near(m[8], c);
    ok.then_some(c.abs() < 0.5)
}

struct Walk<'a> {
    files: &'a [(String, File)],
    index: HashMap<&'a str, usize>,
    library: &'a Library,
    bricks: Vec<Raw>,
    bad: Vec<Unsupported>,
    /// Lines already in `bad` (a sub-model placed twice reports once).
    reported: HashSet<usize>,
    visits: usize,
}

impl Walk<'_> {
    fn report(&mut self, u: Unsupported) {
        if self.reported.insert(u.line) {
            self.bad.push(u);
        }
    }

    fn walk(
        &mut self,
        file: usize,
        m: &[f64; 9],
        t: &[f64; 3],
        colour: Option<u32>,
        top_step: Option<usize>,
        stack: &mut Vec<usize>,
    ) -> Result<(), ImportError> {
        if stack.len() > DEPTH_MAX {
            return Err(ImportError::Invalid(format!(
                "sub-models are nested more than {DEPTH_MAX} deep"
            )));
        }
        stack.push(file);
        let mut step = 0;
        for item in &self.files[file].1.items {
            self.visits += 1;
            if self.visits > LDRAW_LINES_MAX {
                return Err(ImportError::Invalid(format!(
                    "the model expands to more than {LDRAW_LINES_MAX} part references"
                )));
            }
            match item {
                Item::Step => step += 1,
                Item::Bad(u) => self.report(u.clone()),
                Item::Ref {
                    line,
                    colour: c,
                    m: lm,
                    t: lt,
                    name,
                } => {
                    let here = top_step.unwrap_or(step);
                    let code = match *c {
                        16 | 24 => colour,
                        c => Some(c).filter(|&c| crate::colour::by_ldraw(c).is_some()),
                    };
                    let wm = mul(m, lm);
                    let wt = apply(m, t, lt);
                    if let Some(&sub) = self.index.get(key(name).as_str()) {
                        if stack.contains(&sub) {
                            return Err(ImportError::Invalid(format!(
                                "line {line}: sub-model {name:?} contains itself"
                            )));
                        }
                        self.walk(sub, &wm, &wt, code, Some(here), stack)?;
                        continue;
                    }
                    let unsupported = |reason: String| Unsupported {
                        line: *line,
                        part: Some(name.clone()),
                        reason,
                    };
                    let Some(kind) = part_kind(self.library, name) else {
                        let u = unsupported(format!(
                            "not a brick of the library ({}) nor a sub-model of the file",
                            supported_parts(self.library)
                        ));
                        self.report(u);
                        continue;
                    };
                    match upright_turn(&wm) {
                        Some(turned) => self.bricks.push(Raw {
                            line: *line,
                            kind,
                            turned,
                            t: wt,
                            colour: code,
                            step: here,
                        }),
                        None => {
                            let u = unsupported(
                                "tilted or mirrored: only turns by multiples of 90° about the vertical axis can be built on studs"
                                    .into(),
                            );
                            self.report(u);
                        }
                    }
                }
            }
        }
        stack.pop();
        Ok(())
    }
}

/// The library's LDraw part numbers, for messages.
pub fn supported_parts(library: &Library) -> String {
    library
        .bricks
        .iter()
        .filter_map(|b| b.ldraw.as_deref())
        .collect::<Vec<_>>()
        .join(", ")
}

/// Reads an LDraw model (`.ldr` or `.mpd` text) into its shape and the
/// author's order. With `skip_unsupported`, unsupported lines are left out
/// ([`Model::dropped`]) instead of failing the import.
pub fn import(text: &str, library: &Library, skip_unsupported: bool) -> Result<Model, ImportError> {
    let (files, name, header) = split(text);
    if files.is_empty() {
        return Err(ImportError::Invalid(
            "no model: the text has no type-1 lines".into(),
        ));
    }
    let mut index = HashMap::new();
    for (i, (n, _)) in files.iter().enumerate() {
        index.entry(n.as_str()).or_insert(i);
    }
    let mut walk = Walk {
        files: &files,
        index,
        library,
        bricks: Vec::new(),
        bad: Vec::new(),
        reported: HashSet::new(),
        visits: 0,
    };
    let identity = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
    walk.walk(0, &identity, &[0.0; 3], None, None, &mut Vec::new())?;
    let Walk {
        bricks, mut bad, ..
    } = walk;
    if bricks.len() > STRUCTURE_BRICKS_MAX {
        return Err(ImportError::Invalid(format!(
            "{} bricks; a model takes at most {STRUCTURE_BRICKS_MAX}",
            bricks.len()
        )));
    }
    let placed = to_grid(&bricks, library, &mut bad)?;
    bad.sort_by_key(|u| u.line);
    if !bad.is_empty() && !skip_unsupported {
        return Err(ImportError::Unsupported(bad));
    }
    let (frame, kept) = placed;
    if kept.is_empty() {
        return Err(ImportError::Invalid(if bad.is_empty() {
            "no bricks: the model has no parts".into()
        } else {
            format!("no brick can be imported: {}", list(&bad))
        }));
    }
    build(
        name.unwrap_or_else(|| "model".into()),
        frame,
        header,
        &kept,
        library,
        bad,
    )
}

/// A brick on the grid: its raw line and placement.
type Placed = (Raw, Placement);

/// Puts the bricks on one stud grid (the phase most bricks share) in the
/// model's frame; bricks off it, or overlapping an earlier one, join `bad`.
fn to_grid(
    bricks: &[Raw],
    library: &Library,
    bad: &mut Vec<Unsupported>,
) -> Result<(Frame, Vec<Placed>), ImportError> {
    // The bottom-left corner of each brick and its top, in LDU.
    let corners: Vec<[f64; 3]> = bricks
        .iter()
        .map(|b| {
            let (ex, ez) = b.extent(library);
            [
                b.t[0] - f64::from(ex) * STUD as f64 / 2.0,
                b.t[1],
                b.t[2] - f64::from(ez) * STUD as f64 / 2.0,
            ]
        })
        .collect();
    // Positions beyond a billion LDU (50 km) are refused, so that the
    // grid arithmetic below cannot overflow.
    let whole = |v: f64| v.abs() < 1e9 && (v - v.round()).abs() < 0.05;
    let phase = |c: &[f64; 3]| {
        (
            (c[0].round() as i64).rem_euclid(STUD),
            (c[1].round() as i64).rem_euclid(LAYER),
            (c[2].round() as i64).rem_euclid(STUD),
        )
    };
    // Each brick's grid phase, where its position is whole.
    let phases: Vec<Option<(i64, i64, i64)>> = corners
        .iter()
        .map(|c| c.iter().all(|&v| whole(v)).then(|| phase(c)))
        .collect();
    let mut counts: HashMap<(i64, i64, i64), usize> = HashMap::new();
    for p in phases.iter().flatten() {
        *counts.entry(*p).or_default() += 1;
    }
    // The phase most bricks share (ties: the smallest, so the choice is
    // the same on every machine).
    let grid = counts
        .iter()
        .max_by_key(|&(p, n)| (*n, std::cmp::Reverse(*p)))
        .map(|(p, _)| *p);
    let mut on: Vec<(usize, [i64; 3])> = Vec::new();
    for (i, c) in corners.iter().enumerate() {
        if grid.is_some() && phases[i] == grid {
            on.push((
                i,
                [
                    c[0].round() as i64,
                    c[1].round() as i64,
                    c[2].round() as i64,
                ],
            ));
        } else {
            bad.push(Unsupported {
                line: bricks[i].line,
                part: library
                    .kind(bricks[i].kind)
                    .ldraw
                    .clone()
                    .map(|p| p + ".dat"),
                reason: "off the stud grid the model's other bricks are on".into(),
            });
        }
    }
    if on.is_empty() {
        return Ok((Frame::default(), Vec::new()));
    }
    let min_x = on.iter().map(|o| o.1[0]).min().unwrap_or(0);
    let min_z = on.iter().map(|o| o.1[2]).min().unwrap_or(0);
    // −Y is up: the lowest brick has the largest top Y.
    let low = on.iter().map(|o| o.1[1]).max().unwrap_or(0);
    let ours = grid == Some((0, 0, 0)) && min_x >= 0 && min_z >= 0 && low == -LAYER;
    let frame = if ours {
        Frame::default()
    } else {
        Frame {
            x: min_x,
            y: low + LAYER,
            z: min_z,
        }
    };
    let mut placed = Vec::with_capacity(on.len());
    let mut taken: HashMap<Cell, usize> = HashMap::new();
    let side = i64::from(MAX_SIDE);
    'bricks: for (i, c) in on {
        let b = bricks[i];
        let k = library.kind(b.kind);
        let (gx, gy, gz) = (
            (c[0] - frame.x) / STUD,
            (c[2] - frame.z) / STUD,
            (frame.y - LAYER - c[1]) / LAYER,
        );
        let (ex, ey) = b.extent(library);
        if gx + i64::from(ex) > side || gy + i64::from(ey) > side || gz >= side {
            return Err(ImportError::Invalid(format!(
                "line {}: the model spans more than {MAX_SIDE} studs or layers",
                b.line
            )));
        }
        // Each coordinate is at least 0 by the frame's choice.
        let (gx, gy, gz) = (gx as u32, gy as u32, gz as u32);
        let ori = u8::from(k.extent(0) != (ex, ey) && !k.is_square());
        let p = Placement::new(library, b.kind, gx, gy, gz, ori);
        for cell in p.footprint(library).cells() {
            if let Some(&other) = taken.get(&cell) {
                bad.push(Unsupported {
                    line: b.line,
                    part: k.ldraw.clone().map(|p| p + ".dat"),
                    reason: format!("overlaps the brick of line {other}"),
                });
                continue 'bricks;
            }
        }
        for cell in p.footprint(library).cells() {
            taken.insert(cell, b.line);
        }
        placed.push((b, p));
    }
    Ok((frame, placed))
}

fn build(
    name: String,
    frame: Frame,
    header: Vec<String>,
    kept: &[Placed],
    library: &Library,
    dropped: Vec<Unsupported>,
) -> Result<Model, ImportError> {
    let mut hi = [0u32; 3];
    for (_, p) in kept {
        let f = p.footprint(library);
        hi = [hi[0].max(f.x1), hi[1].max(f.y1), hi[2].max(f.z + 1)];
    }
    let dims = Dims::new(hi[0], hi[1], hi[2]).map_err(|e| ImportError::Invalid(e.to_string()))?;
    let cells: Vec<Cell> = kept
        .iter()
        .flat_map(|(_, p)| p.footprint(library).cells())
        .collect();
    let mut shape =
        Shape::new(name.clone(), dims, &cells).map_err(|e| ImportError::Invalid(e.to_string()))?;
    for (b, p) in kept {
        if let Some(code) = b.colour {
            for cell in p.footprint(library).cells() {
                shape.paint.set(cell, Some(code));
            }
        }
    }
    let author_steps: Vec<usize> = kept.iter().map(|k| k.0.step).collect();
    let steps = runs(&author_steps);
    let plan = Plan {
        shape: name.clone(),
        steps: kept.iter().map(|k| k.1).collect(),
        colours: kept.iter().map(|k| k.0.colour).collect(),
    };
    Ok(Model {
        name,
        shape,
        plan,
        steps,
        lines: kept.iter().map(|k| k.0.line).collect(),
        dropped,
        frame,
        header,
    })
}
