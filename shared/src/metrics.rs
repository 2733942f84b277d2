//! Shape complexity measures of the paper's benchmark tables.
//!
//! - **C_v**: the number of voxels.
//! - **C_s**: the share of voxels *not directly connected to the ground*. A
//!   voxel `(x, y, z)` is directly connected to the ground when every cell
//!   below it, `(x, y, z')` for `z' < z`, is also a voxel of the shape: an
//!   unbroken column stands under it down to the base plate. Every other voxel
//!   (an overhang, a bridge deck, anything above a gap) can only be held by
//!   interlocking bricks, which is what makes a shape hard to build.

use crate::grid::Shape;

/// The complexity of one shape.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Complexity {
    /// C_v: voxels.
    pub voxels: usize,
    /// C_s: share of voxels not directly connected to the ground, in `[0, 1]`.
    pub unsupported_share: f64,
}

/// C_v and C_s of a shape.
pub fn complexity(shape: &Shape) -> Complexity {
    let v = &shape.voxels;
    let unsupported = v
        .iter()
        .filter(|c| (0..c[2]).any(|z| !v.contains([c[0], c[1], z])))
        .count();
    Complexity {
        voxels: v.len(),
        unsupported_share: if v.is_empty() {
            0.0
        } else {
            unsupported as f64 / v.len() as f64
        },
    }
}

/// Mean and (population) standard deviation.
pub fn mean_std(values: &[f64]) -> (f64, f64) {
    if values.is_empty() {
        return (0.0, 0.0);
    }
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
    (mean, var.sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Dims;

    #[test]
    fn overhang_voxels_count_as_unsupported() {
        let d = Dims::new(3, 1, 3).unwrap();
        // A column of two, an arm at z = 1 over x = 1..3, and a voxel above a gap.
        let s = Shape::new(
            "t",
            d,
            &[[0, 0, 0], [0, 0, 1], [1, 0, 1], [2, 0, 1], [2, 0, 2]],
        )
        .unwrap();
        let c = complexity(&s);
        assert_eq!(c.voxels, 5);
        assert!((c.unsupported_share - 3.0 / 5.0).abs() < 1e-12);
        let (m, sd) = mean_std(&[1.0, 3.0]);
        assert_eq!((m, sd), (2.0, 1.0));
    }
}
