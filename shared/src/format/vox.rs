//! MagicaVoxel `.vox` import (through `dot_vox`): the first model's voxels
//! become the target shape. MagicaVoxel's z is up, as brickplan's layers;
//! each voxel is painted the LEGO colour nearest its palette colour
//! ([`crate::colour::nearest`]; the planner never reads colours). Bytes in,
//! a [`Shape`] out.

use crate::error::{Error, Result};
use crate::grid::{Dims, Shape};

/// The shape of the model in a `.vox` file, named `name`, cropped to the
/// voxels' bounding box in x and y and starting at layer 0 (the model
/// stands on the plate). A file of several models, or a voxel outside its
/// model's declared size, is an error rather than a shape that silently
/// differs from the file.
pub fn read_vox(bytes: &[u8], name: &str) -> Result<Shape> {
    let data = dot_vox::load_bytes(bytes).map_err(|e| Error::format("$", e))?;
    let model = match data.models.as_slice() {
        [] => return Err(Error::format("$", "the file has no model")),
        [m] => m,
        many => {
            return Err(Error::format(
                "models",
                format!(
                    "the file has {} models; brickplan imports one (merge them in MagicaVoxel)",
                    many.len()
                ),
            ))
        }
    };
    if model.voxels.is_empty() {
        return Err(Error::format("models[0]", "the model has no voxels"));
    }
    let size = model.size;
    if let Some(v) = model
        .voxels
        .iter()
        .find(|v| u32::from(v.x) >= size.x || u32::from(v.y) >= size.y || u32::from(v.z) >= size.z)
    {
        return Err(Error::format(
            "models[0].voxels",
            format!(
                "voxel [{}, {}, {}] lies outside the model's size {}×{}×{}",
                v.x, v.y, v.z, size.x, size.y, size.z
            ),
        ));
    }
    let lo = |f: fn(&dot_vox::Voxel) -> u8| model.voxels.iter().map(f).min().unwrap_or(0);
    let hi = |f: fn(&dot_vox::Voxel) -> u8| model.voxels.iter().map(f).max().unwrap_or(0);
    let (x0, y0, z0) = (lo(|v| v.x), lo(|v| v.y), lo(|v| v.z));
    let dims = Dims::new(
        u32::from(hi(|v| v.x) - x0) + 1,
        u32::from(hi(|v| v.y) - y0) + 1,
        u32::from(hi(|v| v.z) - z0) + 1,
    )
    .map_err(|e| e.at("models[0].size"))?;
    let at = |v: &dot_vox::Voxel| {
        [
            u32::from(v.x - x0),
            u32::from(v.y - y0),
            u32::from(v.z - z0),
        ]
    };
    let mut cells: Vec<[u32; 3]> = model.voxels.iter().map(at).collect();
    cells.sort_unstable();
    cells.dedup();
    let mut shape = Shape::new(name, dims, &cells)?;
    // A voxel listed twice keeps its first colour.
    for v in &model.voxels {
        let cell = at(v);
        if shape.paint.get(cell).is_none() {
            if let Some(c) = data.palette.get(usize::from(v.i)) {
                let code = crate::colour::nearest([c.r, c.g, c.b]).ldraw;
                shape.paint.set(cell, Some(code));
            }
        }
    }
    Ok(shape)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn vox(voxels: &[(u8, u8, u8)]) -> Vec<u8> {
        vox_models(&[voxels], 16)
    }

    fn vox_models(models: &[&[(u8, u8, u8)]], side: u32) -> Vec<u8> {
        vox_painted(models, side, &[])
    }

    /// Models whose voxels all take palette entry 1, `palette` the file's
    /// (empty: MagicaVoxel's default).
    fn vox_painted(models: &[&[(u8, u8, u8)]], side: u32, palette: &[[u8; 3]]) -> Vec<u8> {
        let data = dot_vox::DotVoxData {
            version: 150,
            index_map: Vec::new(),
            models: models
                .iter()
                .map(|voxels| dot_vox::Model {
                    size: dot_vox::Size {
                        x: side,
                        y: side,
                        z: side,
                    },
                    voxels: voxels
                        .iter()
                        .map(|&(x, y, z)| dot_vox::Voxel { x, y, z, i: 1 })
                        .collect(),
                })
                .collect(),
            palette: if palette.is_empty() {
                dot_vox::DEFAULT_PALETTE.to_vec()
            } else {
                palette
                    .iter()
                    .map(|&[r, g, b]| dot_vox::Color { r, g, b, a: 255 })
                    .collect()
            },
            materials: Vec::new(),
            scenes: Vec::new(),
            layers: Vec::new(),
        };
        let mut bytes = Vec::new();
        data.write_vox(&mut bytes).unwrap();
        bytes
    }

    #[test]
    fn a_vox_model_becomes_a_shape_standing_on_the_plate() {
        let bytes = vox(&[(3, 4, 2), (4, 4, 2), (4, 4, 3), (4, 4, 3)]);
        let s = read_vox(&bytes, "m").unwrap();
        let d = s.dims();
        assert_eq!((d.x, d.y, d.z), (2, 1, 2));
        let cells: Vec<_> = s.voxels.iter().collect();
        assert_eq!(cells, vec![[0, 0, 0], [1, 0, 0], [1, 0, 1]]);
    }

    #[test]
    fn a_vox_models_colours_become_the_nearest_lego_colours() {
        let mut palette = vec![[0, 0, 0]; 256];
        palette[1] = [200, 20, 15];
        let bytes = vox_painted(&[&[(0, 0, 0), (1, 0, 0)]], 4, &palette);
        let s = read_vox(&bytes, "m").unwrap();
        assert_eq!(s.paint.len(), 2);
        assert_eq!(s.paint.get([1, 0, 0]), Some(4), "red");
        palette[1] = [250, 250, 248];
        let s = read_vox(&vox_painted(&[&[(0, 0, 0)]], 4, &palette), "m").unwrap();
        assert_eq!(s.paint.get([0, 0, 0]), Some(15), "white");
    }

    #[test]
    fn garbage_and_empty_models_are_errors() {
        assert!(read_vox(b"not a vox file", "m").is_err());
        assert!(read_vox(&vox(&[]), "m").is_err());
    }

    #[test]
    fn a_second_model_or_a_voxel_past_the_size_is_an_error_not_dropped() {
        let two = vox_models(&[&[(0, 0, 0)], &[(1, 1, 1)]], 16);
        let e = read_vox(&two, "m").unwrap_err().to_string();
        assert!(e.starts_with("models: the file has 2 models"), "{e}");
        let outside = vox_models(&[&[(0, 0, 0), (5, 0, 0)]], 4);
        let e = read_vox(&outside, "m").unwrap_err().to_string();
        assert!(
            e.contains("voxel [5, 0, 0] lies outside the model's size 4×4×4"),
            "{e}"
        );
    }
}
