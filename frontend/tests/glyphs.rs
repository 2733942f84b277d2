//! Every character outside ASCII that the web app's code writes (string and
//! char literals in `src/`, comments left out) has a glyph in the fonts the
//! page ships (egui's default fonts), so none renders as an empty box.

use epaint::text::{FontDefinitions, FontFamily, FontId, Fonts};
use epaint::AlphaFromCoverage;

/// The non-ASCII characters of `code` outside comments (`//` to the end of
/// the line; the app's code has no block comments, and no `//` inside a
/// string before a character that matters).
fn shown_chars(code: &str) -> Vec<char> {
    let mut out = Vec::new();
    for line in code.lines() {
        let code = line.split("//").next().unwrap_or_default();
        out.extend(code.chars().filter(|c| !c.is_ascii()));
    }
    out
}

#[test]
fn every_character_the_app_shows_has_a_glyph() {
    let mut fonts = Fonts::new(
        2048,
        AlphaFromCoverage::default(),
        FontDefinitions::default(),
    );
    let font = FontId::new(14.0, FontFamily::Proportional);
    // A character the fonts lack is seen as missing (the test can fail).
    assert!(!fonts.has_glyph(&font, '\u{e000}'));
    let src = concat!(env!("CARGO_MANIFEST_DIR"), "/src");
    let mut files = Vec::new();
    let mut dirs = vec![std::path::PathBuf::from(src)];
    while let Some(d) = dirs.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                dirs.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                files.push(p);
            }
        }
    }
    assert!(files.len() > 10, "{files:?}");
    let mut missing = Vec::new();
    for f in &files {
        let code = std::fs::read_to_string(f).unwrap();
        for c in shown_chars(&code) {
            if !fonts.has_glyph(&font, c) && !missing.contains(&(c, f.clone())) {
                missing.push((c, f.clone()));
            }
        }
    }
    assert!(
        missing.is_empty(),
        "characters without a glyph: {missing:?}"
    );
}
