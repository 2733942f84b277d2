//! The instruction booklet as one self-contained HTML file (pictures inline
//! as SVG, print CSS for A4 or Letter): a cover with the finished model, its
//! brick count and what every step was checked with; the numbered steps,
//! several to a page, each with its parts callout (a picture of each kind ×
//! count) and the build after it, new bricks highlighted; and a bill of
//! materials. Strings out: the browser can build it too.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::ops::Range;

use super::picture::{draw_turned, Colouring, Palette, Picture};
use crate::brick::{KindIx, Library};
use crate::colour::{brick_colour, part_colour};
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

    /// Width and height, mm.
    pub fn size_mm(self) -> [f64; 2] {
        match self {
            Paper::A4 => [210.0, 297.0],
            Paper::Letter => [215.9, 279.4],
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
    /// Each placement's painted LEGO colour (an LDraw code; empty: none
    /// painted), as the plan's `colours`.
    pub colours: &'a [Option<u32>],
    /// Its instruction steps (runs of the plan, [`super::group_steps`]).
    pub steps: &'a [Range<usize>],
    /// The mask every step was checked with.
    pub mask: Mask,
    /// Where a time limit cut the grouping short ([`super::Grouping::cut_at`]):
    /// from this brick on, one brick a step, checked by the mask's cheap
    /// rules only.
    pub cut_at: Option<usize>,
    /// Paper size.
    pub paper: Paper,
    /// The colours the pictures draw bricks in.
    pub palette: Palette,
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A part: a kind in a LEGO colour (an LDraw code).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Part {
    /// The kind.
    pub kind: KindIx,
    /// Its LEGO colour's LDraw code.
    pub colour: u32,
}

/// A picture of one brick of `part` (the callouts and the bill of
/// materials), in `palette`.
pub fn brick_picture(library: &Library, part: Part, palette: Palette) -> Picture {
    let p = Placement::new(library, part.kind, 0, 0, 0, 0);
    let paint = [Some(part.colour)];
    let colouring = Colouring {
        palette,
        paint: &paint,
    };
    draw_turned(&[p], &[0], library, colouring, 0)
}

fn brick_icon(library: &Library, part: Part, palette: Palette, width: f64) -> String {
    brick_picture(library, part, palette).svg(width)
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

/// What the cover says the steps were checked with (and, when a time limit
/// cut the grouping short at `cut_at`, from which brick on they were not).
pub fn checked_with(mask: Mask, cut_at: Option<usize>) -> String {
    match (mask.runs_stability(), cut_at) {
        (true, None) => format!(
            "Every step checked by the StableLego stability analysis (the {} mask)",
            mask.name()
        ),
        (true, Some(i)) => format!(
            "Bricks 1 to {i} checked by the StableLego stability analysis (the {} mask); \
             the time limit ran out, so from brick {} on each brick is a step of its own, \
             not analysed",
            mask.name(),
            i + 1
        ),
        (false, None) => format!("Every step checked with the {} mask", mask.name()),
        (false, Some(i)) => format!(
            "Every step checked with the {} mask; the time limit ran out, so from brick {} on \
             each brick is a step of its own",
            mask.name(),
            i + 1
        ),
    }
}

/// Steps on a page of the booklet: two columns of three, the same in the
/// HTML and the PDF.
pub const STEPS_PER_PAGE: usize = 6;

/// Rows of the parts list on a page.
pub const PARTS_PER_PAGE: usize = 14;

/// A page of the booklet: the one layout both the HTML and the PDF follow.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Page {
    /// The finished model, its name, brick and step counts, what every step
    /// was checked with.
    Cover,
    /// These instruction steps (indices into [`Booklet::steps`]).
    Steps(Range<usize>),
    /// These rows of the parts list (indices into [`Booklet::parts`]); the
    /// last parts page ends with the brick total.
    Parts(Range<usize>),
}

impl<'a> Booklet<'a> {
    /// The pages, in order: the cover, the steps [`STEPS_PER_PAGE`] to a
    /// page, the parts list [`PARTS_PER_PAGE`] rows to a page.
    pub fn pages(&self) -> Vec<Page> {
        let mut pages = vec![Page::Cover];
        let n = self.steps.len();
        pages.extend(
            (0..n)
                .step_by(STEPS_PER_PAGE)
                .map(|s| Page::Steps(s..(s + STEPS_PER_PAGE).min(n))),
        );
        let k = self.parts().len();
        pages.extend(
            (0..k.max(1))
                .step_by(PARTS_PER_PAGE)
                .map(|s| Page::Parts(s..(s + PARTS_PER_PAGE).min(k))),
        );
        pages
    }

    /// How the pictures colour the plan's bricks.
    pub fn colouring(&self) -> Colouring<'a> {
        Colouring {
            palette: self.palette,
            paint: self.colours,
        }
    }

    /// The part placement `i` is bought as: its kind in its LEGO colour.
    pub fn part(&self, i: usize) -> Part {
        let kind = self.plan[i].kind;
        let painted = self.colours.get(i).copied().flatten();
        Part {
            kind,
            colour: brick_colour(self.library.kind(kind), painted).ldraw,
        }
    }

    /// The parts list: each part of the plan (a kind in a LEGO colour) with
    /// its count, by kind and then colour code.
    pub fn parts(&self) -> Vec<(Part, usize)> {
        count((0..self.plan.len()).map(|i| self.part(i)))
    }

    /// The parts of step `n` as its callout shows them: by kind and, in the
    /// LEGO palette, by colour (the kinds' palette draws every colour of a
    /// kind alike, so it counts them together).
    pub fn step_parts(&self, n: usize) -> Vec<(Part, usize)> {
        count(self.steps[n].clone().map(|i| match self.palette {
            Palette::Lego => self.part(i),
            Palette::Kind => {
                let kind = self.plan[i].kind;
                Part {
                    kind,
                    colour: part_colour(self.library.kind(kind)).ldraw,
                }
            }
        }))
    }

    /// The build after step `n`, its new bricks highlighted.
    /// (from the usual side unless its new bricks would hide there:
    /// [`super::picture::draw_step`]).
    pub fn step_picture(&self, n: usize) -> super::picture::Picture {
        let range = self.steps[n].clone();
        let new: Vec<usize> = range.clone().collect();
        super::picture::draw_step(
            &self.plan[..range.end],
            &new,
            self.library,
            self.colouring(),
        )
    }

    /// The finished model.
    pub fn cover_picture(&self) -> super::picture::Picture {
        let all: Vec<usize> = (0..self.plan.len()).collect();
        draw_turned(self.plan, &all, self.library, self.colouring(), 0)
    }

    /// The cover's count line.
    pub fn facts(&self) -> String {
        format!("{} bricks in {} steps", self.plan.len(), self.steps.len())
    }
}

/// Each part of `parts` with its count, in part order.
fn count(parts: impl Iterator<Item = Part>) -> Vec<(Part, usize)> {
    let mut m: BTreeMap<Part, usize> = BTreeMap::new();
    for p in parts {
        *m.entry(p).or_insert(0) += 1;
    }
    m.into_iter().collect()
}

/// The booklet as HTML: one `<section class="page">` per [`Page`].
pub fn html(b: &Booklet<'_>) -> String {
    let lib = b.library;
    let title = escape(b.title);
    let mut out = String::new();
    // Printed, a page is the paper less its margins, and its steps share
    // it in three rows, as in the PDF.
    let page_h = b.paper.size_mm()[1] - 2.0 * MARGIN_MM;
    let _ = write!(
        out,
        r#"<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{title} — building instructions</title>
<style>
@page {{ size: {paper}; margin: {MARGIN_MM}mm; }}
body {{ font-family: system-ui, sans-serif; color: #222; margin: 0 auto; max-width: 190mm; }}
.page {{ break-after: page; margin-bottom: 8mm; }}
.page:last-child {{ break-after: auto; }}
.cover, .bom {{ text-align: center; padding-top: 6mm; }}
.cover h1 {{ font-size: 28pt; margin: 0 0 4mm; }}
.cover .facts {{ font-size: 13pt; margin: 4mm 0; }}
.steps {{ display: grid; grid-template-columns: 1fr 1fr; grid-auto-rows: 1fr; gap: 6mm; }}
.step {{ break-inside: avoid; border: 1px solid #ccc; border-radius: 3mm; padding: 3mm;
  display: flex; flex-direction: column; min-height: 0; }}
.step h2 {{ font-size: 20pt; margin: 0; }}
.step h2 .turn {{ font-size: 9pt; font-weight: normal; color: #1e5ac8; }}
.callout {{ display: flex; flex-wrap: wrap; gap: 2mm; align-items: center; background: #f3f3f3;
  border-radius: 2mm; padding: 1.5mm; margin: 1mm 0 2mm; }}
.part {{ display: flex; align-items: center; gap: 1mm; font-weight: 600; }}
.picture {{ text-align: center; flex: 1; min-height: 0; }}
.picture img {{ max-width: 100%; height: auto; }}
@media print {{
  .page {{ height: {page_h:.1}mm; overflow: hidden; margin: 0; }}
  .steps {{ grid-template-rows: repeat(3, 1fr); }}
  .step .picture img {{ max-height: 100%; width: auto; object-fit: contain; }}
  .cover .picture img {{ max-height: {cover_h:.0}mm; width: auto; }}
}}
table {{ margin: 0 auto; border-collapse: collapse; }}
td, th {{ padding: 1mm 3mm; border-bottom: 1px solid #ddd; text-align: left; }}
</style></head><body>
"#,
        paper = b.paper.css(),
        cover_h = page_h - 60.0,
    );
    let mut icons: BTreeMap<Part, String> = BTreeMap::new();
    let all_parts = b.parts();
    for page in b.pages() {
        match page {
            Page::Cover => {
                let _ = write!(
                    out,
                    r#"<section class="page cover"><h1>{title}</h1><div class="picture">{}</div>
<p class="facts">{}</p><p class="facts">{}</p></section>
"#,
                    image(&b.cover_picture(), 640, "the finished model"),
                    b.facts(),
                    escape(&checked_with(b.mask, b.cut_at))
                );
            }
            Page::Steps(range) => {
                out.push_str("<main class=\"page steps\">\n");
                for n in range {
                    let pic = b.step_picture(n);
                    let note = super::picture::view_note(pic.turns)
                        .map(|t| format!(r#" <small class="turn">↻ {t}</small>"#))
                        .unwrap_or_default();
                    let _ = write!(
                        out,
                        r#"<section class="step" data-step="{}"><h2>{}{note}</h2><div class="callout">"#,
                        n + 1,
                        n + 1
                    );
                    for (part, count) in b.step_parts(n) {
                        let icon = icons
                            .entry(part)
                            .or_insert_with(|| brick_icon(lib, part, b.palette, 46.0));
                        let _ = write!(out, r#"<span class="part">{icon}{count}×</span>"#);
                    }
                    let _ = writeln!(
                        out,
                        "</div><div class=\"picture\">{}</div></section>",
                        image(&pic, 360, &format!("the build after step {}", n + 1))
                    );
                }
                out.push_str("</main>\n");
            }
            Page::Parts(rows) => {
                let last = rows.end == all_parts.len();
                out.push_str(
                    "<section class=\"page bom\"><h2>Parts</h2><table>\
                     <tr><th></th><th>Brick</th><th>LDraw part</th><th>Colour</th><th>Count</th></tr>\n",
                );
                for &(part, count) in &all_parts[rows] {
                    let k = lib.kind(part.kind);
                    let colour = brick_colour(k, Some(part.colour)).name;
                    let _ = writeln!(
                        out,
                        "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{count}</td></tr>",
                        brick_icon(lib, part, b.palette, 40.0),
                        escape(&k.name),
                        escape(k.ldraw.as_deref().unwrap_or("—")),
                        colour
                    );
                }
                out.push_str("</table>");
                if last {
                    let _ = write!(out, "<p>{} bricks</p>", b.plan.len());
                }
                out.push_str("</section>\n");
            }
        }
    }
    out.push_str("</body></html>\n");
    out
}

/// The margin of a printed page, mm.
pub const MARGIN_MM: f64 = 12.0;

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
            colours: &[],
            steps: &steps,
            mask: Mask::Full,
            cut_at: None,
            paper: Paper::Letter,
            palette: Palette::Kind,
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
        // Cover, one page of steps, one of parts.
        assert_eq!(
            html.matches("<section class=\"page ").count()
                + html.matches("<main class=\"page ").count(),
            3
        );
    }

    #[test]
    fn painted_bricks_are_their_own_parts() {
        let lib = Library::standard();
        let b24 = lib.index_of(2).unwrap();
        let plan = [
            Placement::new(&lib, b24, 0, 0, 0, 1),
            Placement::new(&lib, b24, 4, 0, 0, 1),
        ];
        let steps: Vec<Range<usize>> = std::iter::once(0..2).collect();
        let colours = [Some(15), None];
        let mut b = Booklet {
            title: "two",
            library: &lib,
            plan: &plan,
            colours: &colours,
            steps: &steps,
            mask: Mask::Full,
            cut_at: None,
            paper: Paper::A4,
            palette: Palette::Kind,
        };
        let white = Part {
            kind: b24,
            colour: 15,
        };
        let black = Part {
            kind: b24,
            colour: 0,
        };
        // The parts list names both colours, whatever the palette.
        assert_eq!(b.parts(), vec![(black, 1), (white, 1)]);
        // The kinds' palette draws both alike: one callout entry.
        assert_eq!(b.step_parts(0), vec![(black, 2)]);
        let kinds = html(&b);
        assert!(kinds.contains("<td>2x4</td><td>3001</td><td>White</td><td>1</td>"));
        assert!(kinds.contains("<td>2x4</td><td>3001</td><td>Black</td><td>1</td>"));
        b.palette = Palette::Lego;
        assert_eq!(b.step_parts(0), vec![(black, 1), (white, 1)]);
        assert!(html(&b).contains("fill=\"#ffffff\""));
        assert!(!kinds.contains("fill=\"#ffffff\""));
    }

    #[test]
    fn pages_hold_six_steps_and_the_parts_list_follows() {
        let lib = Library::standard();
        let b11 = lib.index_of(10).unwrap();
        let plan: Vec<Placement> = (0..13)
            .map(|i| Placement::new(&lib, b11, i, 0, 0, 0))
            .collect();
        let steps: Vec<Range<usize>> = (0..13).map(|i| i..i + 1).collect();
        let b = Booklet {
            title: "row",
            library: &lib,
            plan: &plan,
            colours: &[],
            steps: &steps,
            mask: Mask::Full,
            cut_at: None,
            paper: Paper::A4,
            palette: Palette::Kind,
        };
        assert_eq!(
            b.pages(),
            vec![
                Page::Cover,
                Page::Steps(0..6),
                Page::Steps(6..12),
                Page::Steps(12..13),
                Page::Parts(0..1)
            ]
        );
    }

    #[test]
    fn paper_sizes_parse() {
        assert_eq!(Paper::parse("a4"), Ok(Paper::A4));
        assert!(Paper::parse("A5").unwrap_err().contains("a4 or letter"));
    }
}
