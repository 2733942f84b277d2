//! Exports of a plan for people and shops: LDraw build instructions (`.ldr`,
//! one `0 STEP` per placement), a BrickLink wanted list (XML) and a bill of
//! materials (CSV), each brick in its painted LEGO colour or else its kind's
//! ([`crate::colour`]); [`super::ldraw`] reads such a file back.
//! Strings in, strings out: the browser runs this too.
//!
//! LDraw units: 20 LDU per stud horizontally, 24 LDU per brick layer, −Y up.
//! A brick part's origin is the centre of its top face, its long side along
//! LDraw X; our x maps to LDraw X, our y to LDraw Z, our layer z to
//! `Y = −24 (z + 1)`. A brick whose long side runs along our y is turned by
//! 90° about Y.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use crate::brick::Library;
use crate::colour::{brick_colour, LegoColour};
use crate::format::ldraw::Frame;
use crate::format::plan::Plan;

/// An export format, with its name (`--format`, `?format=`), the page's
/// button label, media type and file extension decided here for every edge.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ExportFormat {
    /// LDraw build steps, a step a placement ([`ldraw`]; the default).
    #[default]
    Ldraw,
    /// A BrickLink wanted list ([`bricklink_xml`]).
    BrickLink,
    /// A CSV bill of materials ([`bom_csv`]).
    Csv,
}

impl ExportFormat {
    /// Every format, the default first.
    pub const ALL: [ExportFormat; 3] = [
        ExportFormat::Ldraw,
        ExportFormat::BrickLink,
        ExportFormat::Csv,
    ];
    /// Their names, in the same order.
    pub const NAMES: [&'static str; 3] = ["ldraw", "bricklink", "csv"];

    /// The format's name.
    pub fn name(self) -> &'static str {
        Self::NAMES[self as usize]
    }

    /// What a button that saves it says.
    pub fn label(self) -> &'static str {
        match self {
            ExportFormat::Ldraw => "LDraw .ldr",
            ExportFormat::BrickLink => "BrickLink XML",
            ExportFormat::Csv => "BOM .csv",
        }
    }

    /// Its media type.
    pub fn media_type(self) -> &'static str {
        match self {
            ExportFormat::Ldraw => "text/plain; charset=utf-8",
            ExportFormat::BrickLink => "application/xml",
            ExportFormat::Csv => "text/csv; charset=utf-8",
        }
    }

    /// Its file name's ending (after the dot).
    pub fn extension(self) -> &'static str {
        match self {
            ExportFormat::Ldraw => "ldr",
            ExportFormat::BrickLink => "bricklink.xml",
            ExportFormat::Csv => "bom.csv",
        }
    }

    /// `plan` in this format.
    pub fn write(self, plan: &Plan, library: &Library) -> String {
        match self {
            ExportFormat::Ldraw => ldraw(plan, library),
            ExportFormat::BrickLink => bricklink_xml(plan, library),
            ExportFormat::Csv => bom_csv(plan, library),
        }
    }
}

impl std::str::FromStr for ExportFormat {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL
            .into_iter()
            .find(|f| f.name() == s)
            .ok_or_else(|| {
                format!(
                    "unknown export format {s:?} (expected {})",
                    Self::NAMES.join(", ")
                )
            })
    }
}

impl std::fmt::Display for ExportFormat {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The plan as an LDraw model with one step per placement.
pub fn ldraw(plan: &Plan, library: &Library) -> String {
    ldraw_steps(plan, library, None)
}

/// The plan as an LDraw model with one `0 STEP` per instruction step
/// (runs of the plan, [`crate::instructions::group_steps`]), or per
/// placement when `steps` is `None`.
pub fn ldraw_steps(
    plan: &Plan,
    library: &Library,
    steps: Option<&[std::ops::Range<usize>]>,
) -> String {
    ldraw_in_frame(plan, library, steps, &Frame::default(), None)
}

/// [`ldraw_steps`] in the coordinates of `frame`, under `header` (an
/// imported model's own meta lines; else brickplan's title, name and
/// author): an imported model written back where its author had it.
pub fn ldraw_in_frame(
    plan: &Plan,
    library: &Library,
    steps: Option<&[std::ops::Range<usize>]>,
    frame: &Frame,
    header: Option<&[String]>,
) -> String {
    let mut out = String::new();
    match header {
        Some(lines) => {
            for l in lines {
                let _ = writeln!(out, "{l}");
            }
            let _ = writeln!(out, "0 // reordered by brickplan audit");
        }
        None => {
            let _ = writeln!(out, "0 {}", plan.shape);
            let _ = writeln!(out, "0 Name: {}.ldr", plan.shape);
            let _ = writeln!(out, "0 Author: brickplan");
        }
    }
    match steps {
        Some(s) => {
            let _ = writeln!(
                out,
                "0 // {} bricks in {} instruction steps, in build order",
                plan.steps.len(),
                s.len()
            );
        }
        None => {
            let _ = writeln!(
                out,
                "0 // {} steps; each brick is one step, in build order",
                plan.steps.len()
            );
        }
    }
    let ends_step = |i: usize| match steps {
        Some(s) => s.iter().any(|r| r.end == i + 1),
        None => true,
    };
    for (i, p) in plan.steps.iter().enumerate() {
        let kind = library.kind(p.kind);
        let (dx, dy) = kind.extent(p.ori);
        let [x, y, z] = frame.position(p, library);
        let turned = dy > dx;
        let m = if turned {
            "0 0 1 0 1 0 -1 0 0"
        } else {
            "1 0 0 0 1 0 0 0 1"
        };
        let colour = brick_colour(kind, plan.colour(i)).ldraw;
        match &kind.ldraw {
            Some(part) => {
                let _ = writeln!(out, "1 {colour} {x} {y} {z} {m} {part}.dat");
            }
            None => {
                let _ = writeln!(
                    out,
                    "0 // step {}: kind {} has no LDraw part",
                    i + 1,
                    kind.name
                );
            }
        }
        if ends_step(i) {
            let _ = writeln!(out, "0 STEP");
        }
    }
    out
}

/// Parts needed: (kind index, its LEGO colour) → count, by kind and then
/// colour code.
pub fn bill(plan: &Plan, library: &Library) -> Vec<(usize, LegoColour, usize)> {
    let mut counts: BTreeMap<(usize, u32), usize> = BTreeMap::new();
    for (i, p) in plan.steps.iter().enumerate() {
        let c = brick_colour(library.kind(p.kind), plan.colour(i));
        *counts.entry((p.kind, c.ldraw)).or_insert(0) += 1;
    }
    counts
        .into_iter()
        .map(|((k, code), n)| {
            let c = brick_colour(library.kind(k), Some(code));
            (k, c, n)
        })
        .collect()
}

/// A BrickLink wanted list (XML upload format) of the plan's bricks.
pub fn bricklink_xml(plan: &Plan, library: &Library) -> String {
    let mut out = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<INVENTORY>\n");
    for (k, colour, n) in bill(plan, library) {
        let kind = library.kind(k);
        let colour = colour.bricklink;
        let part = kind.ldraw.as_deref().unwrap_or(&kind.name);
        let _ = writeln!(
            out,
            "  <ITEM>\n    <ITEMTYPE>P</ITEMTYPE>\n    <ITEMID>{}</ITEMID>\n    <COLOR>{colour}</COLOR>\n    <MINQTY>{n}</MINQTY>\n  </ITEM>",
            xml_escape(part)
        );
    }
    out.push_str("</INVENTORY>\n");
    out
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A bill of materials: one CSV row per kind.
pub fn bom_csv(plan: &Plan, library: &Library) -> String {
    let mut out = String::from("part,name,brick_id,colour,count\n");
    for (k, colour, n) in bill(plan, library) {
        let kind = library.kind(k);
        let colour = colour.name;
        let _ = writeln!(
            out,
            "{},{},{},{colour},{n}",
            kind.ldraw.as_deref().unwrap_or(""),
            kind.name,
            kind.id
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::format::ldraw::import;

    #[test]
    fn each_format_is_named_once_and_read_back_by_its_name() {
        for f in ExportFormat::ALL {
            assert_eq!(f.name().parse::<ExportFormat>(), Ok(f));
            assert_eq!(f.to_string(), f.name());
            assert!(!f.extension().starts_with('.') && !f.label().is_empty());
        }
        assert_eq!(ExportFormat::default(), ExportFormat::ALL[0]);
        let e = "pdf".parse::<ExportFormat>().unwrap_err();
        assert_eq!(
            e,
            "unknown export format \"pdf\" (expected ldraw, bricklink, csv)"
        );
    }

    /// The bricks of an LDraw text and its number of steps.
    fn read_ldraw(text: &str, lib: &Library) -> Result<(Vec<Placement>, usize), String> {
        import(text, lib, false)
            .map(|m| (m.plan.steps, m.steps.len()))
            .map_err(|e| e.to_string())
    }
    use crate::placement::Placement;

    fn plan() -> (Plan, Library) {
        let lib = Library::standard();
        let k = |id| lib.index_of(id).unwrap();
        let steps = vec![
            Placement::new(&lib, k(2), 0, 0, 0, 0),
            Placement::new(&lib, k(2), 2, 1, 0, 1),
            Placement::new(&lib, k(10), 5, 3, 1, 0),
            Placement::new(&lib, k(9), 1, 0, 1, 1),
        ];
        (Plan::new("t", steps), lib)
    }

    #[test]
    fn ldraw_round_trips_positions_orientations_and_steps() {
        let (plan, lib) = plan();
        let text = ldraw(&plan, &lib);
        assert_eq!(text.lines().filter(|l| l.starts_with("1 ")).count(), 4);
        // The first 2x4 spans x 0..2, y 0..4: centre (20, 40) LDU, long along
        // our y = LDraw Z, so turned; top face at -24.
        assert!(
            text.contains("1 0 20 -24 40 0 0 1 0 1 0 -1 0 0 3001.dat"),
            "{text}"
        );
        let (back, marks) = read_ldraw(&text, &lib).unwrap();
        assert_eq!(marks, 4);
        assert_eq!(back, plan.steps);
        // One STEP per instruction step: the same bricks, fewer marks.
        let grouped = ldraw_steps(&plan, &lib, Some(&[0..3, 3..4]));
        let (back, marks) = read_ldraw(&grouped, &lib).unwrap();
        assert_eq!((back, marks), (plan.steps.clone(), 2));
    }

    #[test]
    fn painted_bricks_keep_their_colour_in_every_export() {
        let (mut plan, lib) = plan();
        // The second 2x4 painted white, the 1x1 red; the rest unpainted.
        plan.colours = vec![None, Some(15), Some(4), None];
        let text = ldraw(&plan, &lib);
        let m = import(&text, &lib, false).unwrap();
        let (back, colours) = (m.plan.steps, m.plan.colours);
        assert_eq!(back, plan.steps);
        // Unpainted bricks are written in their kind's colour.
        assert_eq!(colours, vec![Some(0), Some(15), Some(4), Some(25)]);
        let csv = bom_csv(&plan, &lib);
        assert!(csv.contains("3001,2x4,2,Black,1\n"), "{csv}");
        assert!(csv.contains("3001,2x4,2,White,1\n"), "{csv}");
        assert!(csv.contains("3005,1x1,10,Red,1\n"), "{csv}");
        let xml = bricklink_xml(&plan, &lib);
        assert_eq!(xml.matches("<ITEM>").count(), 4, "{xml}");
        assert!(
            xml.contains("<ITEMID>3001</ITEMID>\n    <COLOR>1</COLOR>\n    <MINQTY>1</MINQTY>"),
            "{xml}"
        );
        assert!(
            xml.contains("<ITEMID>3005</ITEMID>\n    <COLOR>5</COLOR>"),
            "{xml}"
        );
        // A code outside the catalogue (16: the parent's colour) reads as
        // unpainted.
        let line = "1 16 20 -24 40 0 0 1 0 1 0 -1 0 0 3001.dat";
        assert_eq!(import(line, &lib, false).unwrap().plan.colours, vec![None]);
    }

    #[test]
    fn ldraw_reader_rejects_what_is_off_the_grid() {
        let lib = Library::standard();
        for bad in [
            // Two bricks on different grids: one is off.
            "1 0 20 -24 40 0 0 1 0 1 0 -1 0 0 3001.dat\n1 0 25 -48 40 0 0 1 0 1 0 -1 0 0 3001.dat",
            "1 0 20 -24 40 0 0 1 0 1 0 -1 0 0 9999.dat",
            "1 0 20 -24 40 1 0 0 0 0 1 0 1 0 3001.dat",
            "1 0 20 -24",
        ] {
            assert!(read_ldraw(bad, &lib).is_err(), "{bad}");
        }
    }

    #[test]
    fn bills_count_each_kind() {
        let (plan, lib) = plan();
        let csv = bom_csv(&plan, &lib);
        assert!(csv.contains("3001,2x4,2,Black,2\n"), "{csv}");
        assert!(csv.contains("3005,1x1,10,Purple,1\n"), "{csv}");
        let xml = bricklink_xml(&plan, &lib);
        assert_eq!(xml.matches("<ITEM>").count(), 3, "{xml}");
        assert!(
            xml.contains("<ITEMID>3001</ITEMID>\n    <COLOR>11</COLOR>\n    <MINQTY>2</MINQTY>"),
            "{xml}"
        );
    }
}
