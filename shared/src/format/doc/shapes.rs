//! Shapes and libraries: a shape as brickplan writes it, its paint, a generated shape, the library and inventories.

use super::*;

/// An inventory on the wire: `{"<brick id>": count}`, `null` for an
/// unlimited supply.
pub type InventoryDoc = BTreeMap<u32, Option<u32>>;

/// `inv` as an [`InventoryDoc`] (every kind of `library`).
pub fn inventory_doc(inv: &Inventory, library: &Library) -> InventoryDoc {
    library
        .bricks
        .iter()
        .enumerate()
        .map(|(k, b)| {
            let c = inv.count(k);
            (b.id, (c != u32::MAX).then_some(c))
        })
        .collect()
}

/// A brick library in brickplan's form: `{"bricks": [kind, …]}` (`GET
/// /library`, and what `read_library` reads besides StableLego's form).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(ToSchema))]
pub struct LibraryAnswer {
    /// The brick kinds.
    pub bricks: Vec<crate::brick::BrickKind>,
}

/// A shape in brickplan's form: `{"name", "size": [X, Y, Z], "voxels"}`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(ToSchema))]
pub struct ShapeDoc {
    /// Its name (`shape` when left out).
    #[serde(default = "default_shape_name")]
    pub name: String,
    /// The workspace `[X, Y, Z]`: studs along x and y, layers along z.
    #[cfg_attr(feature = "openapi", schema(value_type = Vec<u32>, min_items = 3, max_items = 3))]
    pub size: [u32; 3],
    /// The target voxels `[x, y, z]`, sorted.
    #[cfg_attr(feature = "openapi", schema(value_type = Vec<Vec<u32>>))]
    pub voxels: Vec<Cell>,
    /// LEGO colours painted on voxels, one entry per colour (absent: none
    /// painted; a voxel left out is unpainted).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub paint: Vec<PaintDoc>,
}

/// Voxels painted one LEGO colour.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(ToSchema))]
pub struct PaintDoc {
    /// The LDraw colour code (one of the catalogue's, `docs/formats.md`).
    pub colour: u32,
    /// The voxels `[x, y, z]` of this colour, sorted; each a voxel of the
    /// shape, each painted once.
    #[cfg_attr(feature = "openapi", schema(value_type = Vec<Vec<u32>>))]
    pub voxels: Vec<Cell>,
}

impl PaintDoc {
    /// `paint` as documents: one per colour, by code.
    pub fn of(paint: &crate::grid::Paint) -> Vec<PaintDoc> {
        paint
            .groups()
            .into_iter()
            .map(|(colour, voxels)| PaintDoc { colour, voxels })
            .collect()
    }

    /// Paints `shape` with `docs`; errors name `paint[i].colour` or
    /// `paint[i].voxels[j]`.
    pub fn apply(docs: &[PaintDoc], shape: &mut crate::grid::Shape) -> Result<()> {
        for (i, d) in docs.iter().enumerate() {
            // Checked even with no voxels: a document names only colours
            // brickplan knows.
            crate::colour::require(d.colour, &format!("paint[{i}].colour"))?;
            for (j, &cell) in d.voxels.iter().enumerate() {
                shape.paint_cell(
                    cell,
                    d.colour,
                    &format!("paint[{i}].colour"),
                    &format!("paint[{i}].voxels[{j}]"),
                )?;
            }
        }
        Ok(())
    }
}

impl ShapeDoc {
    /// The shape this document describes (as `read_shape` checks it: each
    /// side in range, every voxel inside, none twice, paint on voxels in
    /// catalogue colours).
    pub fn shape(&self) -> Result<crate::grid::Shape> {
        let [x, y, z] = self.size;
        let dims = crate::grid::Dims::new(x, y, z).map_err(|e| e.at("size"))?;
        let mut shape = crate::grid::Shape::new(self.name.clone(), dims, &self.voxels)?;
        PaintDoc::apply(&self.paint, &mut shape)?;
        Ok(shape)
    }
}

fn default_shape_name() -> String {
    "shape".into()
}

/// A generated shape and its witness plan (`POST /generate`, `brickplan
/// generate`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(ToSchema))]
pub struct GeneratedDoc {
    /// The shape.
    pub shape: ShapeDoc,
    /// A plan that builds it under the full mask.
    pub plan: PlanDoc,
}
