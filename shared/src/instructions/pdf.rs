//! The instruction booklet as a PDF, written here: the same pages as the
//! HTML ([`Booklet::pages`]), the pictures as vector paths (each
//! part's callout picture once, as a form XObject every callout draws), the
//! text in the standard Helvetica faces (no font embedded; text outside
//! Windows-1252 prints as `?`), every content stream compressed. Bytes out:
//! the browser can build it too.

use std::collections::BTreeMap;

use pdf_writer::types::{LineCapStyle, LineJoinStyle};
use pdf_writer::{Content, Filter, Finish, Name, Pdf, Rect, Ref, Str};

use super::booklet::{brick_picture, checked_with, Booklet, Page, Paper, Part, MARGIN_MM};
use super::picture::{Picture, Shape};
use crate::brick::Rgb;
use crate::colour::brick_colour;

/// Points per mm.
const PT: f64 = 72.0 / 25.4;

/// The picture margin, in picture units (as the SVG's).
const PIC_MARGIN: f64 = 0.3;

/// Regular and bold text.
const REGULAR: Name<'static> = Name(b"F1");
const BOLD: Name<'static> = Name(b"F2");

/// The booklet as a PDF file.
pub fn pdf(b: &Booklet<'_>) -> Vec<u8> {
    let mut w = Writer::new(b.paper);
    let catalog = w.alloc();
    let tree = w.alloc();
    let regular = w.alloc();
    let bold = w.alloc();
    w.pdf.catalog(catalog).pages(tree);
    for (id, face) in [(regular, "Helvetica"), (bold, "Helvetica-Bold")] {
        w.pdf
            .type1_font(id)
            .base_font(Name(face.as_bytes()))
            .encoding_predefined(Name(b"WinAnsiEncoding"));
    }
    // Each part's picture once (the callouts' parts and the parts list's).
    let mut icons: BTreeMap<Part, (Ref, [f64; 4])> = BTreeMap::new();
    let mut wanted: Vec<Part> = b.parts().into_iter().map(|p| p.0).collect();
    for n in 0..b.steps.len() {
        wanted.extend(b.step_parts(n).into_iter().map(|p| p.0));
    }
    wanted.sort_unstable();
    wanted.dedup();
    for kind in wanted {
        let pic = brick_picture(b.library, kind, b.palette);
        let mut c = Content::new();
        shapes(&mut c, &pic);
        let id = w.alloc();
        let data = compress(&c.finish());
        let [x0, y0, x1, y1] = framed(&pic);
        w.pdf
            .form_xobject(id, &data)
            .bbox(Rect::new(x0 as f32, y0 as f32, x1 as f32, y1 as f32))
            .filter(Filter::FlateDecode);
        icons.insert(kind, (id, [x0, y0, x1, y1]));
    }
    let mut kids = Vec::new();
    for page in b.pages() {
        let mut c = Content::new();
        c.set_line_cap(LineCapStyle::RoundCap)
            .set_line_join(LineJoinStyle::RoundJoin);
        let mut page_icons = Vec::new();
        match &page {
            Page::Cover => w.cover(&mut c, b),
            Page::Steps(range) => {
                for (slot, n) in range.clone().enumerate() {
                    w.step(&mut c, b, n, slot, &icons, &mut page_icons);
                }
            }
            Page::Parts(rows) => w.parts(&mut c, b, rows.clone(), &icons, &mut page_icons),
        }
        let id = w.alloc();
        let content = w.alloc();
        let data = compress(&c.finish());
        w.pdf.stream(content, &data).filter(Filter::FlateDecode);
        let mut p = w.pdf.page(id);
        p.parent(tree)
            .media_box(Rect::new(0.0, 0.0, w.size[0] as f32, w.size[1] as f32))
            .contents(content);
        let mut res = p.resources();
        res.fonts().pair(REGULAR, regular).pair(BOLD, bold);
        page_icons.sort_unstable();
        page_icons.dedup();
        if !page_icons.is_empty() {
            let mut x = res.x_objects();
            for kind in page_icons {
                x.pair(icon_name(kind).as_name(), icons[&kind].0);
            }
            x.finish();
        }
        res.finish();
        p.finish();
        kids.push(id);
    }
    let count = kids.len() as i32;
    w.pdf.pages(tree).kids(kids).count(count);
    let info = w.alloc();
    w.pdf
        .document_info(info)
        .title(pdf_writer::TextStr(b.title));
    w.pdf.finish()
}

fn compress(data: &[u8]) -> Vec<u8> {
    miniz_oxide::deflate::compress_to_vec_zlib(data, 6)
}

/// A kind's callout picture's resource name.
struct IconName(String);

impl IconName {
    fn as_name(&self) -> Name<'_> {
        Name(self.0.as_bytes())
    }
}

fn icon_name(part: Part) -> IconName {
    IconName(format!("K{}C{}", part.kind, part.colour))
}

/// A picture's bounds with its margin, picture units.
fn framed(pic: &Picture) -> [f64; 4] {
    let [x0, y0, x1, y1] = pic.bounds;
    let m = PIC_MARGIN;
    [x0 - m, y0 - m, x1 + m, y1 + m]
}

/// Rounded to what a page can show (0.01 of a stud), so numbers stay short.
fn r(v: f64) -> f32 {
    ((v * 100.0).round() / 100.0) as f32
}

fn rgb(c: Rgb) -> [f32; 3] {
    c.map(|v| v as f32 / 255.0)
}

/// Draws a picture's shapes in picture units (y down): the caller's
/// transform places them.
fn shapes(c: &mut Content, pic: &Picture) {
    let mut fill: Option<Rgb> = None;
    let mut stroke: Option<Rgb> = None;
    let mut width: Option<f64> = None;
    let mut set = |c: &mut Content, f: Option<Rgb>, s: Rgb, w: f64| {
        if let Some(f) = f {
            if fill != Some(f) {
                let [r_, g, b] = rgb(f);
                c.set_fill_rgb(r_, g, b);
                fill = Some(f);
            }
        }
        if stroke != Some(s) {
            let [r_, g, b] = rgb(s);
            c.set_stroke_rgb(r_, g, b);
            stroke = Some(s);
        }
        if width != Some(w) {
            c.set_line_width(w as f32);
            width = Some(w);
        }
    };
    for s in &pic.shapes {
        match s {
            Shape::Face(f) => {
                set(c, Some(f.fill), f.fill, 0.02);
                let mut pts = f.points.iter();
                if let Some(p) = pts.next() {
                    c.move_to(r(p[0]), r(p[1]));
                }
                for p in pts {
                    c.line_to(r(p[0]), r(p[1]));
                }
                c.close_path().fill_nonzero_and_stroke();
            }
            Shape::Edge(e) => {
                set(c, None, e.colour, e.width);
                c.move_to(r(e.ends[0][0]), r(e.ends[0][1]))
                    .line_to(r(e.ends[1][0]), r(e.ends[1][1]))
                    .stroke();
            }
            Shape::Stud(centre, radii, f) => {
                set(c, Some(*f), super::picture::stud_rim(*f), 0.02);
                ellipse(c, *centre, *radii);
                c.fill_nonzero_and_stroke();
            }
        }
    }
}

/// An ellipse as four Bézier quarters.
fn ellipse(c: &mut Content, [cx, cy]: [f64; 2], [rx, ry]: [f64; 2]) {
    const K: f64 = 0.552_284_75;
    let (kx, ky) = (rx * K, ry * K);
    c.move_to(r(cx + rx), r(cy));
    c.cubic_to(
        r(cx + rx),
        r(cy + ky),
        r(cx + kx),
        r(cy + ry),
        r(cx),
        r(cy + ry),
    );
    c.cubic_to(
        r(cx - kx),
        r(cy + ry),
        r(cx - rx),
        r(cy + ky),
        r(cx - rx),
        r(cy),
    );
    c.cubic_to(
        r(cx - rx),
        r(cy - ky),
        r(cx - kx),
        r(cy - ry),
        r(cx),
        r(cy - ry),
    );
    c.cubic_to(
        r(cx + kx),
        r(cy - ry),
        r(cx + rx),
        r(cy - ky),
        r(cx + rx),
        r(cy),
    );
    c.close_path();
}

/// The transform that fits picture bounds `frame` into the box at `(x, y)`
/// (bottom left, points) of `w × h`, centred, y flipped.
fn fit(frame: [f64; 4], x: f64, y: f64, w: f64, h: f64) -> [f32; 6] {
    let [x0, y0, x1, y1] = frame;
    let (pw, ph) = (x1 - x0, y1 - y0);
    let s = (w / pw).min(h / ph);
    let left = x + (w - pw * s) / 2.0;
    let top = y + h - (h - ph * s) / 2.0;
    [
        s as f32,
        0.0,
        0.0,
        -s as f32,
        (left - x0 * s) as f32,
        (top + y0 * s) as f32,
    ]
}

/// Helvetica's advance widths (1/1000 em) for the printable ASCII
/// characters, regular then bold (the standard font metrics).
const WIDTHS: [[u16; 95]; 2] = [
    [
        278, 278, 355, 556, 556, 889, 667, 191, 333, 333, 389, 584, 278, 333, 278, 278, 556, 556,
        556, 556, 556, 556, 556, 556, 556, 556, 278, 278, 584, 584, 584, 556, 1015, 667, 667, 722,
        722, 667, 611, 778, 722, 278, 500, 667, 556, 833, 722, 778, 667, 778, 722, 667, 611, 722,
        667, 944, 667, 667, 611, 278, 278, 278, 469, 556, 333, 556, 556, 500, 556, 556, 278, 556,
        556, 222, 222, 500, 222, 833, 556, 556, 556, 556, 333, 500, 278, 556, 500, 722, 500, 500,
        500, 334, 260, 334, 584,
    ],
    [
        278, 333, 474, 556, 556, 889, 722, 238, 333, 333, 389, 584, 278, 333, 278, 278, 556, 556,
        556, 556, 556, 556, 556, 556, 556, 556, 333, 333, 584, 584, 584, 611, 975, 722, 722, 722,
        722, 667, 611, 778, 722, 278, 556, 722, 611, 833, 722, 778, 667, 778, 722, 667, 611, 722,
        667, 944, 667, 667, 611, 333, 278, 333, 584, 556, 333, 556, 611, 556, 611, 556, 333, 611,
        611, 278, 278, 556, 278, 889, 611, 611, 611, 611, 389, 556, 333, 611, 556, 778, 556, 556,
        500, 389, 280, 389, 584,
    ],
];

/// `s` in Windows-1252 (the standard fonts' encoding here): ASCII and
/// Latin-1 as they are, the dashes and `×`, anything else `?`.
fn winansi(s: &str) -> Vec<u8> {
    s.chars()
        .map(|ch| match ch {
            ' '..='~' => ch as u8,
            '–' => 0x96,
            '—' => 0x97,
            '\u{a0}'..='\u{ff}' => ch as u32 as u8,
            _ => b'?',
        })
        .collect()
}

/// Width of `text` (Windows-1252 bytes) at `size` points.
fn text_width(text: &[u8], bold: bool, size: f64) -> f64 {
    let table = &WIDTHS[bold as usize];
    let units: u32 = text
        .iter()
        .map(|&c| match c {
            32..=126 => table[(c - 32) as usize] as u32,
            0xd7 => 584,
            0x97 => 1000,
            _ => 556,
        })
        .sum();
    units as f64 * size / 1000.0
}

/// Page geometry and the objects written so far.
struct Writer {
    pdf: Pdf,
    next: i32,
    /// Width, height, points.
    size: [f64; 2],
    margin: f64,
}

impl Writer {
    fn new(paper: Paper) -> Writer {
        let [w, h] = paper.size_mm();
        Writer {
            pdf: Pdf::new(),
            next: 1,
            size: [w * PT, h * PT],
            margin: MARGIN_MM * PT,
        }
    }

    fn alloc(&mut self) -> Ref {
        let r = Ref::new(self.next);
        self.next += 1;
        r
    }

    /// The content box: left, bottom, width, height.
    fn content(&self) -> [f64; 4] {
        let m = self.margin;
        [m, m, self.size[0] - 2.0 * m, self.size[1] - 2.0 * m]
    }

    fn cover(&self, c: &mut Content, b: &Booklet<'_>) {
        let [x, y, w, h] = self.content();
        text(
            c,
            b.title,
            true,
            28.0,
            Align::Centre(x + w / 2.0),
            y + h - 28.0,
        );
        let pic = b.cover_picture();
        picture(c, &pic, x, y + 90.0, w, h - 140.0);
        let mid = Align::Centre(x + w / 2.0);
        text(c, &b.facts(), false, 13.0, mid, y + 60.0);
        // One line per clause (a cut grouping's note is two).
        for (k, line) in checked_with(b.mask, b.cut_at).split("; ").enumerate() {
            text(c, line, false, 12.0, mid, y + 38.0 - 14.0 * k as f64);
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn step(
        &self,
        c: &mut Content,
        b: &Booklet<'_>,
        n: usize,
        slot: usize,
        icons: &BTreeMap<Part, (Ref, [f64; 4])>,
        used: &mut Vec<Part>,
    ) {
        let [x, y, w, h] = self.content();
        let gap = 6.0 * PT;
        let pad = 3.0 * PT;
        let (cw, ch) = ((w - gap) / 2.0, (h - 2.0 * gap) / 3.0);
        let (col, row) = ((slot % 2) as f64, (slot / 2) as f64);
        let cx = x + col * (cw + gap);
        let top = y + h - row * (ch + gap);
        let bottom = top - ch;
        // Frame and number.
        c.set_stroke_gray(0.8).set_line_width(0.75);
        rounded(c, cx, bottom, cw, ch, 3.0 * PT);
        c.stroke();
        let number = (n + 1).to_string();
        let baseline = top - pad - 18.0;
        text(c, &number, true, 20.0, Align::Left(cx + pad), baseline);
        let pic = b.step_picture(n);
        if let Some(note) = super::picture::view_note(pic.turns) {
            c.set_fill_rgb(0.12, 0.35, 0.78);
            let at = cx + pad + 8.0 + text_width(number.as_bytes(), true, 20.0);
            text(c, note, false, 9.0, Align::Left(at), baseline);
            c.set_fill_gray(0.0);
        }
        // Callout: a picture of each kind, then its count; wraps.
        let icon = 26.0;
        let items: Vec<(Part, Vec<u8>, f64)> = b
            .step_parts(n)
            .into_iter()
            .map(|(k, count)| {
                let t = winansi(&format!("{count}×"));
                let tw = text_width(&t, true, 11.0);
                (k, t, icon + 2.0 + tw)
            })
            .collect();
        let inner = cw - 2.0 * pad - 2.0 * 4.0;
        let mut lines: Vec<Vec<usize>> = vec![Vec::new()];
        let mut used_w = 0.0;
        for (i, item) in items.iter().enumerate() {
            let add = item.2 + if used_w > 0.0 { 8.0 } else { 0.0 };
            if used_w > 0.0 && used_w + add > inner {
                lines.push(Vec::new());
                used_w = 0.0;
            }
            used_w += if used_w > 0.0 { item.2 + 8.0 } else { item.2 };
            lines.last_mut().expect("one line at least").push(i);
        }
        let line_h = icon + 4.0;
        let call_top = top - pad - 26.0;
        let call_h = lines.len() as f64 * line_h + 4.0;
        c.set_fill_gray(0.953);
        rounded(
            c,
            cx + pad,
            call_top - call_h,
            cw - 2.0 * pad,
            call_h,
            2.0 * PT,
        );
        c.fill_nonzero();
        for (li, line) in lines.iter().enumerate() {
            let mut ix = cx + pad + 4.0;
            let iy = call_top - 2.0 - (li as f64 + 1.0) * line_h + 2.0;
            for &i in line {
                let (kind, ref t, adv) = items[i];
                let (id_frame, _) = (icons[&kind].1, icons[&kind].0);
                place(c, kind, id_frame, ix, iy, icon, icon);
                used.push(kind);
                c.set_fill_gray(0.13);
                text_bytes(c, t, true, 11.0, ix + icon + 2.0, iy + icon / 2.0 - 4.0);
                ix += adv + 8.0;
            }
        }
        // The build after the step.
        let pic_top = call_top - call_h - pad;
        picture(
            c,
            &pic,
            cx + pad,
            bottom + pad,
            cw - 2.0 * pad,
            pic_top - bottom - pad,
        );
    }

    fn parts(
        &self,
        c: &mut Content,
        b: &Booklet<'_>,
        rows: std::ops::Range<usize>,
        icons: &BTreeMap<Part, (Ref, [f64; 4])>,
        used: &mut Vec<Part>,
    ) {
        let [x, y, w, h] = self.content();
        let all = b.parts();
        let mid = x + w / 2.0;
        text(c, "Parts", true, 20.0, Align::Centre(mid), y + h - 24.0);
        let cols = [x + 40.0, x + 110.0, x + 220.0, x + 330.0, x + 460.0];
        let mut ry = y + h - 60.0;
        c.set_fill_gray(0.13);
        for (t, cx) in ["Brick", "LDraw part", "Colour", "Count"]
            .iter()
            .zip(&cols[1..])
        {
            text(c, t, true, 11.0, Align::Left(*cx), ry);
        }
        let row_h = 40.0;
        let line = |c: &mut Content, at: f64| {
            c.set_stroke_gray(0.87).set_line_width(0.5);
            c.move_to((x + 30.0) as f32, at as f32)
                .line_to((x + w - 30.0) as f32, at as f32)
                .stroke();
        };
        line(c, ry - 6.0);
        for &(kind, count) in &all[rows.clone()] {
            ry -= row_h;
            let k = b.library.kind(kind.kind);
            place(c, kind, icons[&kind].1, cols[0], ry - 8.0, 34.0, 30.0);
            used.push(kind);
            c.set_fill_gray(0.13);
            let colour = brick_colour(k, Some(kind.colour)).name;
            let part = k.ldraw.as_deref().unwrap_or("—");
            for (t, cx) in [k.name.as_str(), part, colour, &count.to_string()]
                .iter()
                .zip(&cols[1..])
            {
                text(c, t, false, 11.0, Align::Left(*cx), ry + 4.0);
            }
            line(c, ry - 12.0);
        }
        if rows.end == all.len() {
            let total = format!("{} bricks", b.plan.len());
            text(c, &total, false, 12.0, Align::Centre(mid), ry - 40.0);
        }
    }
}

/// Where a text line starts.
#[derive(Clone, Copy)]
enum Align {
    Left(f64),
    Centre(f64),
}

fn text(c: &mut Content, s: &str, bold: bool, size: f64, align: Align, baseline: f64) {
    let t = winansi(s);
    let x = match align {
        Align::Left(x) => x,
        Align::Centre(mid) => mid - text_width(&t, bold, size) / 2.0,
    };
    text_bytes(c, &t, bold, size, x, baseline);
}

fn text_bytes(c: &mut Content, t: &[u8], bold: bool, size: f64, x: f64, baseline: f64) {
    c.begin_text()
        .set_font(if bold { BOLD } else { REGULAR }, size as f32)
        .next_line(x as f32, baseline as f32)
        .show(Str(t))
        .end_text();
}

/// A rounded rectangle's path.
fn rounded(c: &mut Content, x: f64, y: f64, w: f64, h: f64, rad: f64) {
    const K: f64 = 0.552_284_75;
    let k = rad * K;
    let (x1, y1) = (x + w, y + h);
    let f = |v: f64| v as f32;
    c.move_to(f(x + rad), f(y));
    c.line_to(f(x1 - rad), f(y));
    c.cubic_to(
        f(x1 - rad + k),
        f(y),
        f(x1),
        f(y + rad - k),
        f(x1),
        f(y + rad),
    );
    c.line_to(f(x1), f(y1 - rad));
    c.cubic_to(
        f(x1),
        f(y1 - rad + k),
        f(x1 - rad + k),
        f(y1),
        f(x1 - rad),
        f(y1),
    );
    c.line_to(f(x + rad), f(y1));
    c.cubic_to(
        f(x + rad - k),
        f(y1),
        f(x),
        f(y1 - rad + k),
        f(x),
        f(y1 - rad),
    );
    c.line_to(f(x), f(y + rad));
    c.cubic_to(f(x), f(y + rad - k), f(x + rad - k), f(y), f(x + rad), f(y));
    c.close_path();
}

/// Draws `pic` fitted into the box (points, bottom left).
fn picture(c: &mut Content, pic: &Picture, x: f64, y: f64, w: f64, h: f64) {
    if w <= 0.0 || h <= 0.0 {
        return;
    }
    c.save_state();
    c.transform(fit(framed(pic), x, y, w, h));
    shapes(c, pic);
    c.restore_state();
}

/// Draws part `kind`'s callout picture (its form XObject, of bounds
/// `frame`) fitted into the box.
fn place(c: &mut Content, kind: Part, frame: [f64; 4], x: f64, y: f64, w: f64, h: f64) {
    c.save_state();
    c.transform(fit(frame, x, y, w, h));
    c.x_object(icon_name(kind).as_name());
    c.restore_state();
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::brick::Library;
    use crate::mask::Mask;
    use crate::placement::Placement;

    #[test]
    fn text_is_encoded_for_the_standard_fonts() {
        assert_eq!(winansi("2×"), vec![b'2', 0xd7]);
        assert_eq!(winansi("é—ж"), vec![0xe9, 0x97, b'?']);
        // "Hi" in Helvetica: H 722 + i 222.
        assert!((text_width(b"Hi", false, 10.0) - 9.44).abs() < 1e-9);
    }

    #[test]
    fn a_fitted_picture_fills_its_box_centred() {
        // A 2 x 1 frame in a 100 x 100 box: scale 50, centred vertically.
        let m = fit([0.0, 0.0, 2.0, 1.0], 0.0, 0.0, 100.0, 100.0);
        assert_eq!(m[0], 50.0);
        let at = |px: f64, py: f64| {
            (
                m[0] as f64 * px + m[4] as f64,
                m[3] as f64 * py + m[5] as f64,
            )
        };
        assert_eq!(at(0.0, 0.0), (0.0, 75.0));
        assert_eq!(at(2.0, 1.0), (100.0, 25.0));
    }

    #[test]
    fn the_pdf_has_a_page_per_booklet_page() {
        let lib = Library::standard();
        let b24 = lib.index_of(2).unwrap();
        let plan: Vec<Placement> = (0..8)
            .map(|i| Placement::new(&lib, b24, 4 * (i % 4), 2 * (i / 4), 0, 1))
            .collect();
        let steps: Vec<_> = (0..8).map(|i| i..i + 1).collect();
        let b = Booklet {
            title: "Plate",
            library: &lib,
            plan: &plan,
            colours: &[],
            steps: &steps,
            mask: Mask::Full,
            cut_at: None,
            paper: Paper::Letter,
            palette: super::super::picture::Palette::Kind,
        };
        let bytes = pdf(&b);
        assert!(bytes.starts_with(b"%PDF-"));
        let text = String::from_utf8_lossy(&bytes);
        // Cover, two pages of steps, the parts.
        assert_eq!(text.matches("/Type /Page\n").count(), 4);
        assert!(text.contains("/Count 4"));
        assert!(text.contains("/MediaBox [0 0 612 792]"));
    }
}
