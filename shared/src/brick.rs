//! Brick kinds, the brick library and the inventory.
//!
//! Ids follow StableLego's library so that its data reads unchanged. A
//! [`Library`] is an ordered list of kinds; everything downstream refers to a
//! kind by its *index* in that list ([`KindIx`]), which keeps hot paths free of
//! map look-ups. An [`Inventory`] is a count per kind index.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Index of a kind inside a [`Library`].
pub type KindIx = usize;

/// An RGB display colour.
pub type Rgb = [u8; 3];

/// One kind of brick.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct BrickKind {
    /// StableLego id (`2` is the 2×4).
    pub id: u32,
    /// Human name, `"2x4"`.
    pub name: String,
    /// Size `[a, b]` in studs; with `ori = 0` the brick spans `a` along x and `b` along y.
    #[cfg_attr(feature = "openapi", schema(value_type = Vec<u32>, min_items = 2, max_items = 2))]
    pub size: [u32; 2],
    /// Mass in kilograms.
    pub mass_kg: f64,
    /// LDraw part number, when the kind is a standard part.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ldraw: Option<String>,
    /// Display colour (the paper's figure colours for the standard kinds).
    #[serde(default = "default_colour")]
    #[cfg_attr(feature = "openapi", schema(value_type = Vec<u8>, min_items = 3, max_items = 3))]
    pub colour: Rgb,
}

fn default_colour() -> Rgb {
    [128, 128, 128]
}

impl BrickKind {
    /// Extent `(dx, dy)` in studs for orientation `ori` (0 or 1).
    pub fn extent(&self, ori: u8) -> (u32, u32) {
        if ori == 0 {
            (self.size[0], self.size[1])
        } else {
            (self.size[1], self.size[0])
        }
    }

    /// Whether both orientations cover the same cells.
    pub fn is_square(&self) -> bool {
        self.size[0] == self.size[1]
    }

    /// Whether StableLego models the brick's knob connections with 4 contact
    /// points (1×N bricks) rather than 3 (2×N bricks).
    pub fn four_point(&self) -> bool {
        self.size[0].min(self.size[1]) < 2
    }

    /// Number of studs.
    pub fn studs(&self) -> u32 {
        self.size[0] * self.size[1]
    }
}

/// A standard kind: (id, name, size, mass, LDraw part, colour).
type StandardKind = (u32, &'static str, [u32; 2], f64, &'static str, Rgb);

/// The standard kinds.
const STANDARD: [StandardKind; 8] = [
    (10, "1x1", [1, 1], 0.00043, "3005", [128, 64, 192]),
    (9, "1x2", [1, 2], 0.00081, "3004", [245, 130, 32]),
    (5, "1x4", [1, 4], 0.00157, "3010", [40, 100, 220]),
    (6, "1x6", [1, 6], 0.00228, "3009", [245, 205, 40]),
    (4, "1x8", [1, 8], 0.00303, "3008", [215, 30, 30]),
    (12, "2x2", [2, 2], 0.00115, "3003", [222, 198, 156]),
    (2, "2x4", [2, 4], 0.00216, "3001", [30, 30, 30]),
    (3, "2x6", [2, 6], 0.00323, "2456", [130, 20, 30]),
];

/// The paper's inventory counts for the standard kinds, by id.
const PAPER_COUNTS: [(u32, u32); 8] = [
    (10, 30),
    (9, 50),
    (5, 50),
    (6, 5),
    (4, 5),
    (12, 20),
    (2, 50),
    (3, 5),
];

fn standard_part(size: [u32; 2]) -> Option<(&'static str, Rgb)> {
    let key = [size[0].min(size[1]), size[0].max(size[1])];
    STANDARD.iter().find(|s| s.2 == key).map(|s| (s.4, s.5))
}

/// An ordered set of brick kinds with unique ids.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Library {
    /// The kinds, in a fixed order (their [`KindIx`]).
    pub bricks: Vec<BrickKind>,
}

/// Ids above this are rejected, which keeps the id → index table small.
pub const MAX_BRICK_ID: u32 = 4096;

/// Largest side of a brick kind, in studs.
pub const MAX_BRICK_SIDE: u32 = 16;

impl Default for Library {
    fn default() -> Self {
        Library::standard()
    }
}

impl Library {
    /// The eight standard kinds with the paper's masses.
    pub fn standard() -> Self {
        Library {
            bricks: STANDARD
                .iter()
                .map(|&(id, name, size, mass, ldraw, colour)| BrickKind {
                    id,
                    name: name.to_string(),
                    size,
                    mass_kg: mass,
                    ldraw: Some(ldraw.to_string()),
                    colour,
                })
                .collect(),
        }
    }

    /// Builds a library, checking ids, sizes and masses.
    pub fn new(bricks: Vec<BrickKind>) -> Result<Self> {
        for (i, b) in bricks.iter().enumerate() {
            if b.id == 0 || b.id > MAX_BRICK_ID {
                return Err(Error::range(
                    format!("bricks[{i}].id"),
                    format!("expected 1..={MAX_BRICK_ID}"),
                ));
            }
            if b.size.iter().any(|&s| s == 0 || s > MAX_BRICK_SIDE) {
                return Err(Error::range(
                    format!("bricks[{i}].size"),
                    format!("expected sides in 1..={MAX_BRICK_SIDE}"),
                ));
            }
            if !(b.mass_kg.is_finite() && b.mass_kg > 0.0) {
                return Err(Error::range(
                    format!("bricks[{i}].mass_kg"),
                    "expected a positive mass",
                ));
            }
            if bricks[..i].iter().any(|o| o.id == b.id) {
                return Err(Error::format(
                    format!("bricks[{i}].id"),
                    format!("duplicate id {}", b.id),
                ));
            }
        }
        if bricks.is_empty() {
            return Err(Error::format("bricks", "expected at least one brick kind"));
        }
        Ok(Library { bricks })
    }

    /// Builds a library from StableLego's `{id: {height, width, mass}}` form,
    /// ordered by id. Names, LDraw parts and colours come from the standard
    /// kinds of the same size.
    pub fn from_stablelego(entries: &[(u32, u32, u32, f64)]) -> Result<Self> {
        let mut sorted = entries.to_vec();
        sorted.sort_by_key(|e| e.0);
        let bricks = sorted
            .into_iter()
            .map(|(id, a, b, mass)| {
                let part = standard_part([a, b]);
                BrickKind {
                    id,
                    name: format!("{a}x{b}"),
                    size: [a, b],
                    mass_kg: mass,
                    ldraw: part.map(|p| p.0.to_string()),
                    colour: part.map(|p| p.1).unwrap_or_else(default_colour),
                }
            })
            .collect();
        Library::new(bricks)
    }

    /// Number of kinds.
    pub fn len(&self) -> usize {
        self.bricks.len()
    }

    /// Whether the library has no kinds (never true for a checked library).
    pub fn is_empty(&self) -> bool {
        self.bricks.is_empty()
    }

    /// The kind at index `k`.
    pub fn kind(&self, k: KindIx) -> &BrickKind {
        &self.bricks[k]
    }

    /// Index of the kind with StableLego id `id`.
    pub fn index_of(&self, id: u32) -> Option<KindIx> {
        self.bricks.iter().position(|b| b.id == id)
    }

    /// Index of `id`, or an error naming `path`.
    pub fn require(&self, id: u32, path: &str) -> Result<KindIx> {
        self.index_of(id).ok_or(Error::UnknownBrick {
            path: path.to_string(),
            id,
        })
    }
}

/// How many bricks of each kind are available, by [`KindIx`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Inventory {
    /// Count per kind index of the library it was made for.
    pub counts: Vec<u32>,
}

impl Inventory {
    /// The paper's default counts (30 1×1, 50 1×2, …) for the kinds of
    /// `library`; kinds that are not standard get none.
    pub fn paper(library: &Library) -> Self {
        Inventory {
            counts: library
                .bricks
                .iter()
                .map(|b| PAPER_COUNTS.iter().find(|c| c.0 == b.id).map_or(0, |c| c.1))
                .collect(),
        }
    }

    /// Exactly the bricks of `kinds`: one of a kind per time it is named
    /// (an imported model's own stock, from its placements' kinds).
    pub fn counting(library: &Library, kinds: impl IntoIterator<Item = KindIx>) -> Self {
        let mut counts = vec![0u32; library.len()];
        for k in kinds {
            counts[k] = counts[k].saturating_add(1);
        }
        Inventory { counts }
    }

    /// An unlimited supply of every kind.
    pub fn unlimited(library: &Library) -> Self {
        Inventory {
            counts: vec![u32::MAX; library.len()],
        }
    }

    /// Count of kind `k`.
    pub fn count(&self, k: KindIx) -> u32 {
        self.counts.get(k).copied().unwrap_or(0)
    }

    /// Takes one brick of kind `k`; `false` (and no change) when none is left.
    pub fn take(&mut self, k: KindIx) -> bool {
        match self.counts.get_mut(k) {
            Some(c) if *c > 0 => {
                if *c != u32::MAX {
                    *c -= 1;
                }
                true
            }
            _ => false,
        }
    }

    /// Puts one brick of kind `k` back.
    pub fn give_back(&mut self, k: KindIx) {
        if let Some(c) = self.counts.get_mut(k) {
            // Saturates at u32::MAX, which stands for an unlimited supply.
            *c = c.saturating_add(1);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn standard_library_has_the_eight_kinds() {
        let lib = Library::standard();
        assert_eq!(lib.len(), 8);
        let k = lib.index_of(2).unwrap();
        assert_eq!(lib.kind(k).size, [2, 4]);
        assert_eq!(lib.kind(k).ldraw.as_deref(), Some("3001"));
        assert!(!lib.kind(k).four_point());
        assert!(lib.kind(lib.index_of(5).unwrap()).four_point());
        assert_eq!(lib.kind(k).extent(1), (4, 2));
    }

    #[test]
    fn inventory_take_and_give_back() {
        let lib = Library::standard();
        let mut inv = Inventory::paper(&lib);
        let k = lib.index_of(3).unwrap();
        assert_eq!(inv.count(k), 5);
        for _ in 0..5 {
            assert!(inv.take(k));
        }
        assert!(!inv.take(k));
        inv.give_back(k);
        assert_eq!(inv.count(k), 1);
    }

    #[test]
    fn library_rejects_duplicates_and_bad_sizes() {
        let mut b = Library::standard().bricks;
        b.push(b[0].clone());
        assert!(matches!(Library::new(b), Err(Error::Format { .. })));
        let mut b = Library::standard().bricks;
        b[1].size = [0, 2];
        let e = Library::new(b).unwrap_err();
        assert_eq!(e.to_string(), "bricks[1].size: expected sides in 1..=16");
    }
}
