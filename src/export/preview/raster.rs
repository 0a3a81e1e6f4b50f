//! The rasteriser under [`Preview`](super::Preview): camera projection, near-plane clipping,
//! triangle and line scan conversion with inverse-depth tests, supersampling.

use image::RgbImage;

use super::{mix, Camera};
use crate::math::{Real, Vector};

/// Camera frame and projection in one place.
pub(super) struct View {
    pub(super) eye: Vector,
    pub(super) right: Vector,
    pub(super) up: Vector,
    pub(super) forward: Vector,
    /// Focal length (pixels).
    pub(super) focal: Real,
    pub(super) cx: Real,
    pub(super) cy: Real,
    pub(super) near: Real,
}

impl View {
    pub(super) fn new(camera: &Camera, width: usize, height: usize) -> Self {
        let forward = (camera.target - camera.eye).normalize();
        let right = forward.cross(camera.up).normalize();
        let up = right.cross(forward);
        let focal = 0.5 * height as Real / (0.5 * camera.fov_y_degrees.to_radians()).tan();
        let near = (0.01 * (camera.target - camera.eye).length()).clamp(1e-4, 0.1);
        Self {
            eye: camera.eye,
            right,
            up,
            forward,
            focal,
            cx: 0.5 * width as Real,
            cy: 0.5 * height as Real,
            near,
        }
    }

    /// Camera coordinates: x right, y up, z depth along the view direction.
    #[inline]
    pub(super) fn to_camera(&self, p: Vector) -> Vector {
        let d = p - self.eye;
        Vector::new(d.dot(self.right), d.dot(self.up), d.dot(self.forward))
    }

    /// Screen position (pixels, y down) and inverse depth of a camera-space point in front of
    /// the near plane.
    #[inline]
    pub(super) fn project(&self, c: Vector) -> ScreenVertex {
        let iz = 1.0 / c.z;
        ScreenVertex {
            x: self.cx + self.focal * c.x * iz,
            y: self.cy - self.focal * c.y * iz,
            iz,
        }
    }
}

#[derive(Clone, Copy, Debug)]
pub(super) struct ScreenVertex {
    pub(super) x: Real,
    pub(super) y: Real,
    pub(super) iz: Real,
}

/// The render target: colour and inverse-depth buffers, plus the translucent water layer.
pub(super) struct Target {
    pub(super) width: usize,
    pub(super) height: usize,
    pub(super) color: Vec<[u8; 3]>,
    pub(super) depth: Vec<Real>,
    pub(super) water_color: Vec<[u8; 3]>,
    pub(super) water_depth: Vec<Real>,
}

/// Clips a camera-space triangle against the plane `z = near`, keeping `z >= near`. Writes the
/// resulting convex polygon (0, 3 or 4 vertices, same winding) to `out` and returns its size.
pub(super) fn clip_near(tri: [Vector; 3], near: Real, out: &mut [Vector; 4]) -> usize {
    let mut count = 0;
    for i in 0..3 {
        let (p, q) = (tri[i], tri[(i + 1) % 3]);
        let (p_in, q_in) = (p.z >= near, q.z >= near);
        if p_in {
            out[count] = p;
            count += 1;
        }
        if p_in != q_in && count < 4 {
            let t = (near - p.z) / (q.z - p.z);
            let mut x = p + (q - p) * t;
            x.z = near;
            out[count] = x;
            count += 1;
        }
    }
    count
}

/// Calls `plot(pixel index, inverse depth)` for every pixel whose centre lies in the screen
/// triangle (either winding).
///
/// The edge functions run in `f64`: after near-plane clipping a vertex can project far off
/// screen (1e5 pixels and more), where `f32` rounding would open one-pixel cracks between
/// neighbouring triangles.
pub(super) fn rasterize(
    width: usize,
    height: usize,
    v: [ScreenVertex; 3],
    mut plot: impl FnMut(usize, Real),
) {
    let to64 = |v: ScreenVertex| [v.x as f64, v.y as f64, v.iz as f64];
    let [p0, mut p1, mut p2] = v.map(to64);
    let edge = |a: [f64; 3], b: [f64; 3], x: f64, y: f64| {
        (b[0] - a[0]) * (y - a[1]) - (b[1] - a[1]) * (x - a[0])
    };
    let mut area = edge(p0, p1, p2[0], p2[1]);
    if area < 0.0 {
        std::mem::swap(&mut p1, &mut p2);
        area = -area;
    }
    if !area.is_finite() || area <= 1e-12 {
        return;
    }
    let min_x = p0[0].min(p1[0]).min(p2[0]).floor().max(0.0);
    let max_x = p0[0].max(p1[0]).max(p2[0]).ceil().min(width as f64 - 1.0);
    let min_y = p0[1].min(p1[1]).min(p2[1]).floor().max(0.0);
    let max_y = p0[1].max(p1[1]).max(p2[1]).ceil().min(height as f64 - 1.0);
    if min_x > max_x || min_y > max_y {
        return;
    }
    let (x0, x1, y0, y1) = (
        min_x as usize,
        max_x as usize,
        min_y as usize,
        max_y as usize,
    );
    let inv_area = 1.0 / area;
    // Horizontal steps of the three edge functions.
    let step = [-(p2[1] - p1[1]), -(p0[1] - p2[1]), -(p1[1] - p0[1])];
    for py in y0..=y1 {
        let y = py as f64 + 0.5;
        let x = x0 as f64 + 0.5;
        let mut w = [edge(p1, p2, x, y), edge(p2, p0, x, y), edge(p0, p1, x, y)];
        let row = py * width;
        for px in x0..=x1 {
            if w[0] >= 0.0 && w[1] >= 0.0 && w[2] >= 0.0 {
                let iz = (w[0] * p0[2] + w[1] * p1[2] + w[2] * p2[2]) * inv_area;
                plot(row + px, iz as Real);
            }
            w[0] += step[0];
            w[1] += step[1];
            w[2] += step[2];
        }
    }
}

/// Draws a depth-tested world-space line that darkens the pixels under it by the fraction
/// `darken * fade(point)`.
pub(super) fn draw_line(
    view: &View,
    target: &mut Target,
    a: Vector,
    b: Vector,
    darken: Real,
    fade: impl Fn(Vector) -> Real,
    thickness: usize,
) {
    let (mut ca, mut cb) = (view.to_camera(a), view.to_camera(b));
    let (mut wa, mut wb) = (a, b);
    if ca.z < view.near && cb.z < view.near {
        return;
    }
    // Clip to the near plane in camera space.
    if ca.z < view.near || cb.z < view.near {
        let t = (view.near - ca.z) / (cb.z - ca.z);
        let cx = ca + (cb - ca) * t;
        let wx = wa + (wb - wa) * t;
        if ca.z < view.near {
            ca = cx;
            wa = wx;
        } else {
            cb = cx;
            wb = wx;
        }
    }
    let (pa, pb) = (view.project(ca), view.project(cb));
    // Clip to the screen (Liang-Barsky) so that steps are bounded by the image size.
    let (w, h) = (target.width as Real, target.height as Real);
    let (dx, dy) = (pb.x - pa.x, pb.y - pa.y);
    let (mut t0, mut t1): (Real, Real) = (0.0, 1.0);
    for (p, q) in [(-dx, pa.x), (dx, w - pa.x), (-dy, pa.y), (dy, h - pa.y)] {
        if p == 0.0 {
            if q < 0.0 {
                return;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
        }
    }
    if t0 > t1 || !t0.is_finite() || !t1.is_finite() {
        return;
    }
    let length = (dx.abs().max(dy.abs()) * (t1 - t0)).ceil();
    let steps = (length as usize).max(1);
    let half = (thickness / 2) as isize;
    for k in 0..=steps {
        let t = t0 + (t1 - t0) * k as Real / steps as Real;
        let x = pa.x + dx * t;
        let y = pa.y + dy * t;
        let iz = pa.iz + (pb.iz - pa.iz) * t;
        // Perspective-correct parameter along the world segment for the fade.
        let s = t * pb.iz / ((1.0 - t) * pa.iz + t * pb.iz);
        let alpha = fade(wa + (wb - wa) * s);
        if alpha <= 0.0 {
            continue;
        }
        for oy in 0..thickness as isize {
            for ox in 0..thickness as isize {
                let (px, py) = (x as isize + ox - half, y as isize + oy - half);
                if px < 0 || py < 0 || px >= target.width as isize || py >= target.height as isize {
                    continue;
                }
                let i = py as usize * target.width + px as usize;
                // Pass on or in front of the surface, with a small relative bias so that
                // lines on a surface at the grid height stay visible.
                if iz * (1.0 + 4.0e-3) >= target.depth[i] {
                    target.color[i] = mix(target.color[i], [0; 3], darken * alpha);
                }
            }
        }
    }
}

/// Averages `ss` x `ss` blocks down to the output size.
pub(super) fn downsample(target: &Target, width: u32, height: u32, ss: usize) -> RgbImage {
    if ss == 1 {
        let raw: Vec<u8> = target.color.iter().flatten().copied().collect();
        return RgbImage::from_raw(width, height, raw)
            .unwrap_or_else(|| RgbImage::new(width, height));
    }
    let n = (ss * ss) as u32;
    RgbImage::from_fn(width, height, |x, y| {
        let mut sum = [0u32; 3];
        for dy in 0..ss {
            let row = (y as usize * ss + dy) * target.width;
            for dx in 0..ss {
                let c = target.color[row + x as usize * ss + dx];
                for k in 0..3 {
                    sum[k] += c[k] as u32;
                }
            }
        }
        image::Rgb(sum.map(|s| ((s + n / 2) / n) as u8))
    })
}
