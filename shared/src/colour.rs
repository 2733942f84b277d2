//! LEGO colours: the catalogue brickplan paints with (LDraw colour codes with
//! their BrickLink ids, names and RGB), the colour a kind is bought in when
//! nobody painted it, and [`Paint`], the colours painted on a shape's voxels.
//!
//! One place decides colours: the shape and plan readers check codes here,
//! the exports name them from here, the pictures and the web app draw them
//! from here.

use crate::brick::{BrickKind, Rgb};
use crate::error::{Error, Result};

/// A LEGO catalogue colour.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LegoColour {
    /// LDraw colour code (what shapes and plans store).
    pub ldraw: u32,
    /// BrickLink colour id.
    pub bricklink: u32,
    /// The colour's name (BrickLink's).
    pub name: &'static str,
    /// Its RGB (LDraw's value for the colour).
    pub rgb: Rgb,
}

const fn c(ldraw: u32, bricklink: u32, name: &'static str, rgb: u32) -> LegoColour {
    LegoColour {
        ldraw,
        bricklink,
        name,
        rgb: [(rgb >> 16) as u8, (rgb >> 8) as u8, rgb as u8],
    }
}

/// The solid colours standard bricks come in, by LDraw code: the codes a
/// shape's `paint` and a plan step's `colour` may name.
pub const CATALOGUE: [LegoColour; 39] = [
    c(0, 11, "Black", 0x1b2a34),
    c(1, 7, "Blue", 0x0055bf),
    c(2, 6, "Green", 0x257a3e),
    c(3, 39, "Dark Turquoise", 0x00838f),
    c(4, 5, "Red", 0xc91a09),
    c(5, 47, "Dark Pink", 0xc870a0),
    c(6, 8, "Brown", 0x583927),
    c(7, 9, "Light Gray", 0x9ba19d),
    c(8, 10, "Dark Gray", 0x6d6e5c),
    c(9, 62, "Light Blue", 0xb4d2e3),
    c(10, 36, "Bright Green", 0x4b9f4a),
    c(11, 40, "Light Turquoise", 0x55a5af),
    c(12, 25, "Salmon", 0xf2705e),
    c(13, 23, "Pink", 0xfc97ac),
    c(14, 3, "Yellow", 0xf2cd37),
    c(15, 1, "White", 0xffffff),
    c(19, 2, "Tan", 0xe4cd9e),
    c(22, 24, "Purple", 0x81007b),
    c(25, 4, "Orange", 0xfe8a18),
    c(27, 34, "Lime", 0xbbe90b),
    c(28, 69, "Dark Tan", 0x958a73),
    c(70, 88, "Reddish Brown", 0x582a12),
    c(71, 86, "Light Bluish Gray", 0xa0a5a9),
    c(72, 85, "Dark Bluish Gray", 0x6c6e68),
    c(73, 42, "Medium Blue", 0x5a93db),
    c(85, 89, "Dark Purple", 0x3f3691),
    c(92, 28, "Nougat", 0xd09168),
    c(191, 110, "Bright Light Orange", 0xf8bb3d),
    c(212, 105, "Bright Light Blue", 0x9fc3e9),
    c(226, 103, "Bright Light Yellow", 0xfff03a),
    c(272, 63, "Dark Blue", 0x0d325b),
    c(288, 80, "Dark Green", 0x184632),
    c(308, 120, "Dark Brown", 0x352100),
    c(320, 59, "Dark Red", 0x720e0f),
    c(321, 153, "Dark Azure", 0x1498d7),
    c(322, 156, "Medium Azure", 0x3ec2dd),
    c(378, 48, "Sand Green", 0xa0bcac),
    c(379, 55, "Sand Blue", 0x6074a1),
    c(484, 68, "Dark Orange", 0xa95500),
];

/// The catalogue colour of LDraw code `ldraw`.
pub fn by_ldraw(ldraw: u32) -> Option<&'static LegoColour> {
    CATALOGUE.iter().find(|c| c.ldraw == ldraw)
}

/// The catalogue colour of LDraw code `code`, or an error at `path` that
/// says where the codes are listed.
pub fn require(code: u32, path: &str) -> Result<&'static LegoColour> {
    by_ldraw(code).ok_or_else(|| {
        Error::format(
            path,
            format!(
                "{code} is not an LDraw colour code brickplan knows (the {} solid colours \
                 of docs/formats.md, e.g. 0 Black, 4 Red, 15 White)",
                CATALOGUE.len()
            ),
        )
    })
}

/// The catalogue colour nearest to `rgb` (a `.vox` model's palette entry),
/// by squared distance weighted for the eye (red 2, green 4, blue 3).
pub fn nearest(rgb: Rgb) -> &'static LegoColour {
    let d = |c: &LegoColour| {
        let e = |i: usize| (i32::from(c.rgb[i]) - i32::from(rgb[i])).pow(2);
        2 * e(0) + 4 * e(1) + 3 * e(2)
    };
    CATALOGUE
        .iter()
        .min_by_key(|c| d(c))
        .expect("the catalogue is not empty")
}

/// The catalogue colour a kind is bought in when nobody painted it: the
/// nearest catalogue colour of the paper's figure colour; grey for other
/// kinds.
pub fn part_colour(kind: &BrickKind) -> LegoColour {
    let key = [
        kind.size[0].min(kind.size[1]),
        kind.size[0].max(kind.size[1]),
    ];
    let code = match key {
        [1, 1] => 22,
        [1, 2] => 25,
        [1, 4] => 1,
        [1, 6] => 14,
        [1, 8] => 4,
        [2, 2] => 19,
        [2, 4] => 0,
        [2, 6] => 320,
        _ => 71,
    };
    *by_ldraw(code).expect("every kind's colour is in the catalogue")
}

/// The colour a brick of `kind` is bought in: `painted` (an LDraw code of
/// the catalogue) when it is, else the kind's [`part_colour`].
pub fn brick_colour(kind: &BrickKind, painted: Option<u32>) -> LegoColour {
    painted
        .and_then(by_ldraw)
        .copied()
        .unwrap_or_else(|| part_colour(kind))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::brick::Library;

    #[test]
    fn the_catalogue_has_one_entry_per_code_and_per_bricklink_id() {
        let mut ldraw: Vec<u32> = CATALOGUE.iter().map(|c| c.ldraw).collect();
        let mut bl: Vec<u32> = CATALOGUE.iter().map(|c| c.bricklink).collect();
        ldraw.sort_unstable();
        bl.sort_unstable();
        ldraw.dedup();
        bl.dedup();
        assert_eq!(ldraw.len(), CATALOGUE.len());
        assert_eq!(bl.len(), CATALOGUE.len());
        assert_eq!(by_ldraw(4).map(|c| c.name), Some("Red"));
        assert_eq!(by_ldraw(4).map(|c| c.bricklink), Some(5));
        assert!(by_ldraw(9999).is_none());
        let e = require(9999, "paint[0].colour").unwrap_err().to_string();
        assert!(
            e.starts_with("paint[0].colour: 9999 is not an LDraw colour code"),
            "{e}"
        );
    }

    #[test]
    fn every_kind_is_bought_in_a_catalogue_colour_unless_painted() {
        let lib = Library::standard();
        for k in &lib.bricks {
            let c = part_colour(k);
            assert_eq!(by_ldraw(c.ldraw), Some(&c));
            assert_eq!(brick_colour(k, None), c);
            assert_eq!(brick_colour(k, Some(15)).name, "White");
            // An unknown code falls back rather than naming nothing.
            assert_eq!(brick_colour(k, Some(9999)), c);
        }
    }

    #[test]
    fn nearest_finds_the_catalogue_colour_itself_and_close_ones() {
        for c in &CATALOGUE {
            assert_eq!(nearest(c.rgb).ldraw, c.ldraw, "{}", c.name);
        }
        assert_eq!(nearest([250, 250, 250]).name, "White");
        assert_eq!(nearest([200, 20, 20]).name, "Red");
        assert_eq!(nearest([25, 40, 50]).name, "Black");
    }
}
