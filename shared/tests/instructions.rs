//! Instruction steps of the shipped witness plans: every step has 1 to 7
//! bricks (1 to 3 for young builders), the steps are the plan in its order,
//! and every step passes the plan's mask in every order a person may place
//! its bricks (`instructions::order_safe`, checked again step by step).

use brickplan_shared::brick::{Inventory, Library};
use brickplan_shared::env::BuildState;
use brickplan_shared::format::{parse, plan::read_plan, shape::read_shape};
use brickplan_shared::instructions::{group_steps, order_safe, StepSize};
use brickplan_shared::mask::Mask;
use brickplan_shared::stability::Analyzer;

#[test]
fn every_step_of_every_handmade_plan_is_safe_in_any_order() {
    let root = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../assets/benchmarks/handmade/"
    );
    let lib = Library::standard();
    let analyzer = Analyzer::new();
    let mut names: Vec<String> = std::fs::read_dir(root)
        .unwrap()
        .filter_map(|e| {
            let n = e.unwrap().file_name().into_string().unwrap();
            n.strip_suffix(".plan.json").map(str::to_string)
        })
        .collect();
    names.sort();
    assert!(names.len() >= 10, "{names:?}");
    let (mut bricks, mut grouped) = (0, 0);
    for name in &names {
        let read =
            |f: String| parse(&std::fs::read_to_string(format!("{root}{f}")).unwrap()).unwrap();
        let shape = read_shape(&read(format!("{name}.json")), &lib).unwrap();
        let plan = read_plan(&read(format!("{name}.plan.json")), &lib).unwrap();
        let start = BuildState::new(
            lib.clone(),
            shape,
            Inventory::unlimited(&lib),
            plan.steps.len(),
        );
        for size in [StepSize::DEFAULT, StepSize { min: 1, max: 3 }] {
            let steps = group_steps(&start, &plan.steps, Mask::Full, size, &analyzer).unwrap();
            // The plan, in order, cut into runs.
            assert_eq!(steps.first().map(|s| s.start), Some(0), "{name}");
            assert_eq!(
                steps.last().map(|s| s.end),
                Some(plan.steps.len()),
                "{name}"
            );
            assert!(steps.windows(2).all(|w| w[0].end == w[1].start), "{name}");
            let mut state = start.clone();
            for s in &steps {
                assert!((1..=size.max).contains(&s.len()), "{name}: {s:?}");
                assert!(
                    order_safe(&mut state, &plan.steps[s.clone()], Mask::Full, &analyzer),
                    "{name}: step {s:?}"
                );
                for p in &plan.steps[s.clone()] {
                    state.apply(*p);
                }
            }
            if size == StepSize::DEFAULT {
                bricks += plan.steps.len();
                grouped += steps.len();
            }
        }
    }
    // Grouping does group: fewer steps than bricks overall.
    assert!(grouped < bricks, "{grouped} steps for {bricks} bricks");
    eprintln!("{} plans: {bricks} bricks in {grouped} steps", names.len());
}

/// A PDF read back by the file's own structure, not the writer's code: the
/// cross-reference table's offsets each start their object, the trailer's
/// root is a catalog whose page tree counts the page objects, and every
/// compressed stream inflates. Returns the page count and the text the
/// pages show (`(…) Tj` strings).
fn read_pdf(bytes: &[u8]) -> (usize, Vec<Vec<u8>>) {
    let find = |from: usize, pat: &[u8]| {
        bytes[from..]
            .windows(pat.len())
            .position(|w| w == pat)
            .map(|i| from + i)
    };
    let latin = |b: &[u8]| b.iter().map(|&c| c as char).collect::<String>();
    assert!(bytes.starts_with(b"%PDF-1."), "header");
    let sx = bytes
        .windows(9)
        .rposition(|w| w == b"startxref")
        .expect("startxref");
    let tail = latin(&bytes[sx..]);
    let xref: usize = tail.lines().nth(1).unwrap().trim().parse().unwrap();
    assert!(
        bytes[xref..].starts_with(b"xref"),
        "startxref points at xref"
    );
    let trailer = latin(&bytes[xref..]);
    let mut lines = trailer.lines().skip(1);
    let header: Vec<usize> = lines
        .next()
        .unwrap()
        .split_whitespace()
        .map(|n| n.parse().unwrap())
        .collect();
    let (first, count) = (header[0], header[1]);
    assert_eq!(first, 0);
    let mut offsets = Vec::new();
    for (n, line) in lines.take(count).enumerate() {
        let f: Vec<&str> = line.split_whitespace().collect();
        if f[2] == "n" {
            let at: usize = f[0].parse().unwrap();
            assert!(
                bytes[at..].starts_with(format!("{n} 0 obj").as_bytes()),
                "object {n} at {at}"
            );
            offsets.push((n, at));
        }
    }
    let object = |n: usize| -> &[u8] {
        let at = offsets.iter().find(|o| o.0 == n).expect("object listed").1;
        &bytes[at..find(at, b"endobj").expect("endobj")]
    };
    let after = |s: &str, key: &str| -> usize {
        let i = s.find(key).unwrap_or_else(|| panic!("{key} in {s}")) + key.len();
        s[i..].split_whitespace().next().unwrap().parse().unwrap()
    };
    let catalog = latin(object(after(&trailer, "/Root")));
    assert!(catalog.contains("/Type /Catalog"), "{catalog}");
    let tree = latin(object(after(&catalog, "/Pages")));
    assert!(tree.contains("/Type /Pages"), "{tree}");
    let pages = after(&tree, "/Count");
    let mut page_objects = 0;
    let mut shown = Vec::new();
    for &(n, _) in &offsets {
        let obj = object(n);
        let dict_end = obj
            .windows(7)
            .position(|w| w == b"stream\n")
            .unwrap_or(obj.len());
        let head = latin(&obj[..dict_end]);
        if head.contains("/Type /Page\n") {
            page_objects += 1;
        }
        if dict_end < obj.len() {
            let body = &obj[dict_end + 7..];
            let end = body
                .windows(9)
                .rposition(|w| w == b"endstream")
                .expect("endstream");
            let raw = &body[..end];
            let raw = raw.strip_suffix(b"\n").unwrap_or(raw);
            assert_eq!(after(&head, "/Length"), raw.len(), "stream {n}'s length");
            if head.contains("/FlateDecode") {
                let data = miniz_oxide::inflate::decompress_to_vec_zlib(raw)
                    .unwrap_or_else(|e| panic!("stream {n} inflates: {e:?}"));
                // The strings shown: `(...) Tj`.
                let mut rest = &data[..];
                while let Some(i) = rest.windows(4).position(|w| w == b") Tj") {
                    let open = rest[..i].iter().rposition(|&c| c == b'(').unwrap();
                    shown.push(rest[open + 1..i].to_vec());
                    rest = &rest[i + 4..];
                }
            }
        }
    }
    assert_eq!(page_objects, pages, "page objects against the tree's count");
    (pages, shown)
}

#[test]
fn the_pdf_booklet_has_the_html_pages_and_every_step_number() {
    use brickplan_shared::instructions::booklet::{html, Booklet, Page, Paper};
    use brickplan_shared::instructions::pdf::pdf;
    use brickplan_shared::instructions::picture::Palette;
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/benchmarks/large/");
    let lib = Library::standard();
    let read = |f: &str| parse(&std::fs::read_to_string(format!("{root}{f}")).unwrap()).unwrap();
    let shape = read_shape(&read("pyramid.json"), &lib).unwrap();
    let plan = read_plan(&read("pyramid.plan.json"), &lib).unwrap();
    let start = BuildState::new(
        lib.clone(),
        shape,
        Inventory::unlimited(&lib),
        plan.steps.len(),
    );
    let steps = group_steps(
        &start,
        &plan.steps,
        Mask::Full,
        StepSize::DEFAULT,
        &Analyzer::new(),
    )
    .unwrap();
    let mut sizes = Vec::new();
    for (paper, palette) in [(Paper::A4, Palette::Kind), (Paper::Letter, Palette::Lego)] {
        let b = Booklet {
            title: "pyramid",
            library: &lib,
            plan: &plan.steps,
            colours: &plan.colours,
            steps: &steps,
            mask: Mask::Full,
            cut_at: None,
            paper,
            palette,
        };
        let pages = b.pages();
        let bytes = pdf(&b);
        let (count, shown) = read_pdf(&bytes);
        assert_eq!(count, pages.len());
        // The HTML has the same pages.
        let h = html(&b);
        assert_eq!(h.matches(" class=\"page ").count(), pages.len());
        let step_pages = pages.iter().filter(|p| matches!(p, Page::Steps(_))).count();
        assert_eq!(step_pages, steps.len().div_ceil(6));
        // Every step's number is shown, and the cover's facts.
        for n in 1..=steps.len() {
            assert!(
                shown.iter().any(|s| s == n.to_string().as_bytes()),
                "step {n}"
            );
        }
        let facts = format!("{} bricks in {} steps", plan.steps.len(), steps.len());
        assert!(shown.iter().any(|s| s == facts.as_bytes()), "{facts}");
        assert!(bytes.len() < 5_000_000, "{} bytes", bytes.len());
        sizes.push(bytes);
    }
    assert_ne!(sizes[0], sizes[1], "paper and colours change the file");
}
