//! The 3D view's camera and picking, independent of the GPU: an orbit camera
//! around a target point, its view-projection matrix, the ray under a screen
//! point, and which voxel face (or base-plate cell) that ray hits first.
//!
//! World space: x and y in studs as in the grid, z up, one brick layer
//! [`LAYER_HEIGHT`] studs tall (a brick is 9.6 mm on an 8 mm stud pitch).

use brickplan_shared::grid::{Cell, Dims, VoxelSet};

/// Height of one brick layer in stud units.
pub const LAYER_HEIGHT: f32 = 1.2;

/// A column-major 4×4 matrix (as WGSL expects it).
pub type Mat4 = [[f32; 4]; 4];

/// A 3-vector.
pub type Vec3 = [f32; 3];

fn sub(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn add(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn scale(a: Vec3, s: f32) -> Vec3 {
    [a[0] * s, a[1] * s, a[2] * s]
}

fn dot(a: Vec3, b: Vec3) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: Vec3, b: Vec3) -> Vec3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn normalize(a: Vec3) -> Vec3 {
    let n = dot(a, a).sqrt();
    if n > 0.0 {
        scale(a, 1.0 / n)
    } else {
        a
    }
}

/// `a · b` for column-major matrices.
pub fn mul(a: &Mat4, b: &Mat4) -> Mat4 {
    let mut m = [[0.0; 4]; 4];
    for (c, col) in m.iter_mut().enumerate() {
        for (r, v) in col.iter_mut().enumerate() {
            *v = (0..4).map(|k| a[k][r] * b[c][k]).sum();
        }
    }
    m
}

/// Applies `m` to the point `p` (with perspective divide).
pub fn project(m: &Mat4, p: Vec3) -> [f32; 3] {
    let v = [p[0], p[1], p[2], 1.0];
    let mut o = [0.0f32; 4];
    for (r, out) in o.iter_mut().enumerate() {
        *out = (0..4).map(|k| m[k][r] * v[k]).sum();
    }
    let w = if o[3].abs() > 1e-9 { o[3] } else { 1e-9 };
    [o[0] / w, o[1] / w, o[2] / w]
}

/// An orbit camera: it looks at `target` from `distance` away, turned by
/// `yaw` around the z axis and tilted up by `pitch`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// The point looked at (world space).
    pub target: Vec3,
    /// Distance from the target.
    pub distance: f32,
    /// Turn around z, radians.
    pub yaw: f32,
    /// Elevation above the ground plane, radians (kept in (0.05, 1.52)).
    pub pitch: f32,
    /// Vertical field of view, radians.
    pub fov_y: f32,
}

impl Default for Camera {
    fn default() -> Self {
        Camera {
            target: [4.0, 4.0, 1.0],
            distance: 20.0,
            yaw: -0.9,
            pitch: 0.6,
            fov_y: 0.8,
        }
    }
}

/// A ray from the eye through a screen point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ray {
    /// Start (the eye).
    pub origin: Vec3,
    /// Unit direction.
    pub dir: Vec3,
}

/// What a ray hits first.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Hit {
    /// A face of a filled voxel; `normal` points out of it.
    Voxel {
        /// The voxel hit.
        cell: Cell,
        /// The face's outward normal, one of the six unit axes.
        normal: [i32; 3],
    },
    /// The base plate, at this grid column (the cell above it is `[x, y, 0]`).
    Plate {
        /// Column x.
        x: u32,
        /// Column y.
        y: u32,
    },
}

impl Hit {
    /// The empty cell next to the hit face, where a voxel would be added.
    pub fn add_cell(&self, dims: Dims) -> Option<Cell> {
        let (c, n) = match *self {
            Hit::Voxel { cell, normal } => (cell, normal),
            Hit::Plate { x, y } => return Some([x, y, 0]).filter(|&c| dims.contains(c)),
        };
        let p = [
            c[0] as i64 + n[0] as i64,
            c[1] as i64 + n[1] as i64,
            c[2] as i64 + n[2] as i64,
        ];
        if p.iter().any(|&v| v < 0) {
            return None;
        }
        let cell = [p[0] as u32, p[1] as u32, p[2] as u32];
        dims.contains(cell).then_some(cell)
    }
}

impl Camera {
    /// The eye's position.
    pub fn eye(&self) -> Vec3 {
        let (cp, sp) = (self.pitch.cos(), self.pitch.sin());
        let (cy, sy) = (self.yaw.cos(), self.yaw.sin());
        add(
            self.target,
            scale([cp * cy, cp * sy, sp], self.distance.max(0.1)),
        )
    }

    /// Orbits by `dx`, `dy` radians.
    pub fn orbit(&mut self, dx: f32, dy: f32) {
        self.yaw -= dx;
        self.pitch = (self.pitch + dy).clamp(0.05, 1.52);
    }

    /// Moves the target in the view plane by `dx`, `dy` (fractions of the
    /// view's height).
    pub fn pan(&mut self, dx: f32, dy: f32) {
        let (right, up, _) = self.basis();
        let h = 2.0 * self.distance * (self.fov_y / 2.0).tan();
        self.target = add(self.target, add(scale(right, -dx * h), scale(up, dy * h)));
    }

    /// Zooms by `factor` (> 1 moves away).
    pub fn zoom(&mut self, factor: f32) {
        self.distance = (self.distance * factor).clamp(1.0, 2000.0);
    }

    /// Points the camera at the box of `dims` so that it fills the view.
    pub fn fit(&mut self, dims: Dims) {
        let size = [dims.x as f32, dims.y as f32, dims.z as f32 * LAYER_HEIGHT];
        self.target = scale(size, 0.5);
        let radius = dot(size, size).sqrt() / 2.0;
        self.distance = (radius / (self.fov_y / 2.0).sin()).max(4.0) * 1.05;
    }

    /// Right, up and forward unit vectors of the view.
    fn basis(&self) -> (Vec3, Vec3, Vec3) {
        let fwd = normalize(sub(self.target, self.eye()));
        let right = normalize(cross(fwd, [0.0, 0.0, 1.0]));
        let up = cross(right, fwd);
        (right, up, fwd)
    }

    /// The view-projection matrix for a viewport of aspect `width / height`
    /// (depth 0 near to 1 far, as wgpu expects).
    pub fn view_proj(&self, aspect: f32) -> Mat4 {
        let (r, u, f) = self.basis();
        let e = self.eye();
        let view: Mat4 = [
            [r[0], u[0], -f[0], 0.0],
            [r[1], u[1], -f[1], 0.0],
            [r[2], u[2], -f[2], 0.0],
            [-dot(r, e), -dot(u, e), dot(f, e), 1.0],
        ];
        let near = (self.distance * 0.01).max(0.05);
        let far = self.distance * 4.0 + 500.0;
        let t = 1.0 / (self.fov_y / 2.0).tan();
        let a = aspect.max(1e-3);
        let proj: Mat4 = [
            [t / a, 0.0, 0.0, 0.0],
            [0.0, t, 0.0, 0.0],
            [0.0, 0.0, far / (near - far), -1.0],
            [0.0, 0.0, near * far / (near - far), 0.0],
        ];
        mul(&proj, &view)
    }

    /// The ray through the point at `(u, v)` of the viewport, both in 0..1
    /// from the top left.
    pub fn ray(&self, u: f32, v: f32, aspect: f32) -> Ray {
        let (r, up, f) = self.basis();
        let h = (self.fov_y / 2.0).tan();
        let x = (2.0 * u - 1.0) * h * aspect;
        let y = (1.0 - 2.0 * v) * h;
        Ray {
            origin: self.eye(),
            dir: normalize(add(f, add(scale(r, x), scale(up, y)))),
        }
    }
}

/// The first filled voxel of `voxels` (or base-plate cell of `dims`) that
/// `ray` hits: a voxel traversal (Amanatides & Woo) through the grid box.
pub fn pick(ray: &Ray, voxels: &VoxelSet) -> Option<Hit> {
    let dims = voxels.dims();
    // Grid space: z in layers.
    let o = [ray.origin[0], ray.origin[1], ray.origin[2] / LAYER_HEIGHT];
    let d = normalize([ray.dir[0], ray.dir[1], ray.dir[2] / LAYER_HEIGHT]);
    let size = [dims.x as f32, dims.y as f32, dims.z as f32];
    // Clip the ray to the grid box.
    let (mut t0, mut t1) = (0.0f32, f32::INFINITY);
    for a in 0..3 {
        if d[a].abs() < 1e-9 {
            if o[a] < 0.0 || o[a] > size[a] {
                return None;
            }
        } else {
            let (mut ta, mut tb) = ((0.0 - o[a]) / d[a], (size[a] - o[a]) / d[a]);
            if ta > tb {
                std::mem::swap(&mut ta, &mut tb);
            }
            t0 = t0.max(ta);
            t1 = t1.min(tb);
        }
    }
    if t0 > t1 {
        return None;
    }
    let start = add(o, scale(d, t0 + 1e-4));
    let mut cell = [0i64; 3];
    let mut step = [0i64; 3];
    let mut t_max = [f32::INFINITY; 3];
    let mut t_delta = [f32::INFINITY; 3];
    for a in 0..3 {
        cell[a] = (start[a].floor() as i64).clamp(0, size[a] as i64 - 1);
        if d[a] > 0.0 {
            step[a] = 1;
            t_max[a] = t0 + ((cell[a] + 1) as f32 - start[a]) / d[a];
            t_delta[a] = 1.0 / d[a];
        } else if d[a] < 0.0 {
            step[a] = -1;
            t_max[a] = t0 + (cell[a] as f32 - start[a]) / d[a];
            t_delta[a] = -1.0 / d[a];
        }
    }
    // The face the ray entered the first cell through.
    let mut normal = [0i32; 3];
    let entry = add(o, scale(d, t0));
    let mut best = f32::INFINITY;
    for a in 0..3 {
        for (bound, n) in [(0.0, -1), (size[a], 1)] {
            let dist = (entry[a] - bound).abs();
            if dist < best {
                best = dist;
                normal = [0; 3];
                normal[a] = n;
            }
        }
    }
    loop {
        let c = [cell[0] as u32, cell[1] as u32, cell[2] as u32];
        if voxels.contains(c) {
            return Some(Hit::Voxel { cell: c, normal });
        }
        let a = (0..3)
            .min_by(|&i, &j| t_max[i].total_cmp(&t_max[j]))
            .unwrap_or(0);
        if !t_max[a].is_finite() {
            return None;
        }
        cell[a] += step[a];
        normal = [0; 3];
        normal[a] = -step[a] as i32;
        if cell[a] < 0 || cell[a] >= size[a] as i64 {
            // Leaving the box through the floor lands on the plate.
            if a == 2 && step[2] < 0 {
                return Some(Hit::Plate {
                    x: cell[0] as u32,
                    y: cell[1] as u32,
                });
            }
            return None;
        }
        t_max[a] += t_delta[a];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dims() -> Dims {
        Dims::new(8, 8, 4).unwrap()
    }

    #[test]
    fn a_ray_straight_down_hits_the_top_voxel_of_a_column_then_the_plate() {
        let mut v = VoxelSet::new(dims());
        v.insert([3, 5, 0]);
        v.insert([3, 5, 1]);
        let down = Ray {
            origin: [3.5, 5.5, 20.0],
            dir: [0.0, 0.0, -1.0],
        };
        let hit = pick(&down, &v).unwrap();
        assert_eq!(
            hit,
            Hit::Voxel {
                cell: [3, 5, 1],
                normal: [0, 0, 1]
            }
        );
        assert_eq!(hit.add_cell(dims()), Some([3, 5, 2]));
        let beside = Ray {
            origin: [1.5, 2.5, 20.0],
            dir: [0.0, 0.0, -1.0],
        };
        let plate = pick(&beside, &v).unwrap();
        assert_eq!(plate, Hit::Plate { x: 1, y: 2 });
        assert_eq!(plate.add_cell(dims()), Some([1, 2, 0]));
    }

    #[test]
    fn a_sideways_ray_hits_the_near_face() {
        let mut v = VoxelSet::new(dims());
        v.insert([5, 2, 1]);
        let ray = Ray {
            origin: [-3.0, 2.5, 1.5 * LAYER_HEIGHT],
            dir: [1.0, 0.0, 0.0],
        };
        let hit = pick(&ray, &v).unwrap();
        assert_eq!(
            hit,
            Hit::Voxel {
                cell: [5, 2, 1],
                normal: [-1, 0, 0]
            }
        );
        assert_eq!(hit.add_cell(dims()), Some([4, 2, 1]));
        // A ray that misses the grid box hits nothing.
        let away = Ray {
            origin: [-3.0, 2.5, 1.0],
            dir: [-1.0, 0.0, 0.0],
        };
        assert_eq!(pick(&away, &v), None);
    }

    #[test]
    fn the_ray_through_the_centre_of_the_view_points_at_the_target() {
        let mut cam = Camera::default();
        cam.fit(dims());
        let ray = cam.ray(0.5, 0.5, 1.5);
        let to_target = normalize(sub(cam.target, ray.origin));
        assert!(dot(ray.dir, to_target) > 0.9999);
        // The target projects to the middle of the screen, in front of the eye.
        let p = project(&cam.view_proj(1.5), cam.target);
        assert!(p[0].abs() < 1e-4 && p[1].abs() < 1e-4, "{p:?}");
        assert!(p[2] > 0.0 && p[2] < 1.0, "{p:?}");
        // A point up the screen projects above the middle.
        let above = project(&cam.view_proj(1.5), add(cam.target, [0.0, 0.0, 1.0]));
        assert!(above[1] > 0.0, "{above:?}");
    }

    #[test]
    fn orbit_keeps_the_pitch_in_range_and_zoom_scales_the_distance() {
        let mut cam = Camera::default();
        cam.orbit(0.3, 10.0);
        assert!(cam.pitch <= 1.52);
        let d = cam.distance;
        cam.zoom(2.0);
        assert!((cam.distance - 2.0 * d).abs() < 1e-4);
        let t = cam.target;
        cam.pan(0.1, 0.0);
        assert_ne!(cam.target, t);
    }
}
