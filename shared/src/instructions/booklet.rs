//! The instruction booklet as one self-contained HTML file (pictures inline
//! as SVG, print CSS for A4 or Letter): a cover with the finished model, its
//! brick count and what every step was checked with; the numbered steps,
//! several to a page, each with its parts callout (a picture of each kind ×
//! count) and the build after it, new bricks highlighted; and a bill of
//! materials. Strings out: the browser can build it too.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::ops::Range;

use super::picture::draw;
use crate::brick::{KindIx, Library};
use crate::format::export::part_colour;
use crate::mask::Mask;
use crate::placement::Placement;

/// Paper size of the printed booklet.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Paper {
    /// 210 × 297 mm.
    A4,
    /// 8.5 × 11 in.
    Letter,
}

impl Paper {
    /// By name: `a4` or `letter`.
    pub fn parse(s: &str) -> Result<Paper, String> {
        match s {
            "a4" => Ok(Paper::A4),
            "letter" => Ok(Paper::Letter),
            _ => Err(format!("expected a4 or letter, got {s:?}")),
        }
    }

    fn css(self) -> &'static str {
        match self {
            Paper::A4 => "A4",
            Paper::Letter => "letter",
        }
    }
}

/// What a booklet shows.
pub struct Booklet<'a> {
    /// The model's name.
    pub title: &'a str,
    /// The library of the plan's kinds.
    pub library: &'a Library,
    /// The plan, one brick per placement, in order.
    pub plan: &'a [Placement],
    /// Its instruction steps (runs of the plan, [`super::group_steps`]).
    pub steps: &'a [Range<usize>],
    /// The mask every step was checked with.
    pub mask: Mask,
    /// Paper size.
    pub paper: Paper,
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Kind → count of `placements`, by kind index.
fn parts(placements: &[Placement]) -> BTreeMap<KindIx, usize> {
    let mut m = BTreeMap::new();
    for p in placements {
        *m.entry(p.kind).or_insert(0) += 1;
    }
    m
}

/// A picture of one brick of `kind` (the callouts and the bill of materials).
fn brick_icon(library: &Library, kind: KindIx, width: f64) -> String {
    let p = Placement::new(library, kind, 0, 0, 0, 0);
    draw(&[p], &[0], library).svg(width)
}

/// A picture as an inline PNG `<img>` (its size does not grow with the
/// bricks drawn, as an SVG's would).
fn image(pic: &super::picture::Picture, width: u32, alt: &str) -> String {
    use base64::Engine as _;
    let img = pic.raster(width);
    format!(
        r#"<img width="{}" height="{}" alt="{}" src="data:image/png;base64,{}">"#,
        img.width,
        img.height,
        escape(alt),
        base64::engine::general_purpose::STANDARD.encode(img.png())
    )
}

/// What the cover says the steps were checked with.
pub fn checked_with(mask: Mask) -> String {
    if mask.runs_stability() {
        format!(
            "Every step checked by the StableLego stability analysis (the {} mask)",
            mask.name()
        )
    } else {
        format!("Every step checked with the {} mask", mask.name())
    }
}

/// The booklet as HTML.
pub fn html(b: &Booklet<'_>) -> String {
    let lib = b.library;
    let title = escape(b.title);
    let mut out = String::new();
    let _ = write!(
        out,
        r#"<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{title} — building instructions</title>
<style>
@page {{ size: {paper}; margin: 12mm; }}
body {{ font-family: system-ui, sans-serif; color: #222; margin: 0 auto; max-width: 190mm; }}
.cover, .bom {{ break-after: page; text-align: center; padding-top: 10mm; }}
.cover h1 {{ font-size: 28pt; margin: 0 0 4mm; }}
.cover .facts {{ font-size: 13pt; margin: 4mm 0; }}
.steps {{ display: grid; grid-template-columns: 1fr 1fr; gap: 6mm; }}
.step {{ break-inside: avoid; border: 1px solid #ccc; border-radius: 3mm; padding: 3mm; }}
.step h2 {{ font-size: 20pt; margin: 0; }}
.callout {{ display: flex; flex-wrap: wrap; gap: 2mm; align-items: center; background: #f3f3f3;
  border-radius: 2mm; padding: 1.5mm; margin: 1mm 0 2mm; }}
.part {{ display: flex; align-items: center; gap: 1mm; font-weight: 600; }}
.picture {{ text-align: center; }}
.picture img {{ max-width: 100%; height: auto; }}
table {{ margin: 0 auto; border-collapse: collapse; }}
td, th {{ padding: 1mm 3mm; border-bottom: 1px solid #ddd; text-align: left; }}
</style></head><body>
"#,
        paper = b.paper.css()
    );
    // Cover.
    let all: Vec<usize> = (0..b.plan.len()).collect();
    let _ = write!(
        out,
        r#"<section class="cover"><h1>{title}</h1><div class="picture">{}</div>
<p class="facts">{} bricks in {} steps</p><p class="facts">{}</p></section>
"#,
        image(&draw(b.plan, &all, lib), 640, "the finished model"),
        b.plan.len(),
        b.steps.len(),
        escape(&checked_with(b.mask))
    );
    // Steps; each kind's callout picture drawn once.
    let icons: BTreeMap<KindIx, String> = parts(b.plan)
        .into_keys()
        .map(|k| (k, brick_icon(lib, k, 46.0)))
        .collect();
    out.push_str("<main class=\"steps\">\n");
    for (n, range) in b.steps.iter().enumerate() {
        let new: Vec<usize> = range.clone().collect();
        let placed = &b.plan[..range.end];
        let _ = write!(
            out,
            r#"<section class="step" data-step="{}"><h2>{}</h2><div class="callout">"#,
            n + 1,
            n + 1
        );
        for (kind, count) in parts(&b.plan[range.clone()]) {
            let _ = write!(out, r#"<span class="part">{}{count}×</span>"#, icons[&kind]);
        }
        let _ = writeln!(
            out,
            "</div><div class=\"picture\">{}</div></section>",
            image(
                &draw(placed, &new, lib),
                360,
                &format!("the build after step {}", n + 1)
            )
        );
    }
    out.push_str("</main>\n");
    // Bill of materials.
    out.push_str(
        "<section class=\"bom\" style=\"break-before: page\"><h2>Parts</h2><table>\
         <tr><th></th><th>Brick</th><th>LDraw part</th><th>Colour</th><th>Count</th></tr>\n",
    );
    for (kind, count) in parts(b.plan) {
        let k = lib.kind(kind);
        let (_, _, colour) = part_colour(k);
        let _ = writeln!(
            out,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{count}</td></tr>",
            brick_icon(lib, kind, 40.0),
            escape(&k.name),
            escape(k.ldraw.as_deref().unwrap_or("—")),
            colour
        );
    }
    let _ = write!(
        out,
        "</table><p>{} bricks</p></section>\n</body></html>\n",
        b.plan.len()
    );
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_booklet_has_a_cover_one_element_per_step_and_the_parts() {
        let lib = Library::standard();
        let b24 = lib.index_of(2).unwrap();
        let b11 = lib.index_of(10).unwrap();
        let plan = [
            Placement::new(&lib, b24, 0, 0, 0, 1),
            Placement::new(&lib, b24, 4, 0, 0, 1),
            Placement::new(&lib, b11, 3, 0, 1, 0),
        ];
        let steps = [0..2, 2..3];
        let html = html(&Booklet {
            title: "Wall <1>",
            library: &lib,
            plan: &plan,
            steps: &steps,
            mask: Mask::Full,
            paper: Paper::Letter,
        });
        assert_eq!(html.matches("class=\"step\"").count(), 2);
        assert!(html.contains("data-step=\"2\""));
        assert!(html.contains("Wall &lt;1&gt;"));
        assert!(html.contains("3 bricks in 2 steps"));
        assert!(html.contains("StableLego"));
        assert!(html.contains("size: letter"));
        // Step 1's callout: two 2x4; the parts list has both kinds.
        assert!(html.contains("2×</span>"));
        assert!(html.contains("<td>2x4</td><td>3001</td><td>Black</td><td>2</td>"));
        assert!(html.contains("<td>1x1</td><td>3005</td><td>Purple</td><td>1</td>"));
        // A picture per step and the cover's, as PNG.
        assert_eq!(html.matches("data:image/png;base64,").count(), 3);
    }

    #[test]
    fn paper_sizes_parse() {
        assert_eq!(Paper::parse("a4"), Ok(Paper::A4));
        assert!(Paper::parse("A5").unwrap_err().contains("a4 or letter"));
    }
}
