//! A small headless software renderer for quick looks at a scene; see [`Preview`].

mod camera;
mod raster;

pub use camera::{Camera, PreviewSettings};

use image::RgbImage;

use super::{Frame, FrameMesh, MeshKind};
use crate::error::Result;
use crate::math::{is_finite, Real, Vector};
use raster::{clip_near, downsample, draw_line, rasterize, Target, View};

/// A headless software renderer.
///
/// Perspective projection, a z-buffer storing `1/z` (which interpolates linearly in screen
/// space), triangles clipped against the near plane (one hundredth of the eye-target distance,
/// within 0.1 mm..0.1 m), flat per-triangle Lambert shading computed in linear light with a
/// little ambient, lit from both sides so open meshes such as cloth look the same from behind.
/// [`MeshKind::Body`] meshes are opaque in their colour, [`MeshKind::Collider`] meshes opaque
/// in a muted version of theirs, [`MeshKind::Water`] translucent and bluish (only the water
/// surface nearest to the eye is blended, so overlapping waves do not darken). The grid lines
/// on `y = grid_y` are depth tested against the opaque surfaces, with a small bias so lines on
/// a ground at that height stay visible. No anti-aliasing unless
/// [`PreviewSettings::supersampling`] asks for it.
#[derive(Clone, Debug)]
pub struct Preview {
    settings: PreviewSettings,
}

impl Preview {
    /// A renderer with these settings.
    ///
    /// # Errors
    /// [`PliantError::BadParameter`](crate::PliantError::BadParameter) or [`PliantError::NonFinite`](crate::PliantError::NonFinite) naming the first setting
    /// out of range (see the field docs of [`PreviewSettings`]).
    pub fn new(settings: PreviewSettings) -> Result<Self> {
        settings.validate()?;
        Ok(Self { settings })
    }

    /// The settings.
    pub fn settings(&self) -> &PreviewSettings {
        &self.settings
    }

    /// Replaces the camera, for example with [`Camera::looking_at_frame`] every frame.
    ///
    /// # Errors
    /// As [`Preview::new`] for the camera fields; the old camera is kept on error.
    pub fn set_camera(&mut self, camera: Camera) -> Result<()> {
        camera.validate()?;
        self.settings.camera = camera;
        Ok(())
    }

    /// Renders `frame` to a `width` x `height` image.
    ///
    /// Triangles with an index out of range or a non-finite vertex are skipped (use
    /// [`FrameMesh::validate`] to find them). The cost is about linear in triangles plus
    /// covered pixels: a few milliseconds for 20 000 triangles at 640 x 400 in a release build.
    pub fn render(&self, frame: &Frame) -> RgbImage {
        let s = &self.settings;
        let ss = s.supersampling as usize;
        let (width, height) = (s.width as usize * ss, s.height as usize * ss);
        let view = View::new(&s.camera, width, height);
        let mut target = Target {
            width,
            height,
            color: vec![s.background; width * height],
            depth: vec![0.0; width * height],
            water_color: Vec::new(),
            water_depth: Vec::new(),
        };
        let light = s.light_dir.normalize();
        let mut camera_space = Vec::new();

        for mesh in frame.meshes.iter().filter(|m| m.kind != MeshKind::Water) {
            self.draw_mesh(mesh, &view, light, &mut camera_space, &mut target, false);
        }
        if s.draw_grid {
            self.draw_grid(&view, &mut target, ss);
        }
        if frame.meshes.iter().any(|m| m.kind == MeshKind::Water) {
            target.water_color = vec![[0; 3]; width * height];
            target.water_depth = vec![0.0; width * height];
            for mesh in frame.meshes.iter().filter(|m| m.kind == MeshKind::Water) {
                self.draw_mesh(mesh, &view, light, &mut camera_space, &mut target, true);
            }
            let a = s.water_opacity;
            for i in 0..width * height {
                if target.water_depth[i] > 0.0 {
                    target.color[i] = mix(target.color[i], target.water_color[i], a);
                }
            }
        }
        downsample(&target, s.width, s.height, ss)
    }

    fn draw_mesh(
        &self,
        mesh: &FrameMesh,
        view: &View,
        light: Vector,
        camera_space: &mut Vec<Vector>,
        target: &mut Target,
        water: bool,
    ) {
        let base = base_color(mesh.color, mesh.kind);
        let base_linear = base.map(srgb_to_linear);
        let ambient = self.settings.ambient;
        camera_space.clear();
        camera_space.extend(mesh.positions.iter().map(|&p| view.to_camera(p)));
        let n = mesh.positions.len();
        for t in &mesh.triangles {
            if t.iter().any(|&i| i as usize >= n) {
                continue;
            }
            let [i0, i1, i2] = t.map(|i| i as usize);
            let cam = [camera_space[i0], camera_space[i1], camera_space[i2]];
            if cam.iter().all(|c| c.z < view.near) || !cam.iter().all(|&c| is_finite(c)) {
                continue;
            }
            // Flat shading from the world-space normal, turned toward the eye (two-sided).
            let (a, b, c) = (mesh.positions[i0], mesh.positions[i1], mesh.positions[i2]);
            let mut normal = (b - a).cross(c - a).normalize_or_zero();
            if normal == Vector::ZERO {
                continue;
            }
            let to_eye = view.eye - a;
            if normal.dot(to_eye) < 0.0 {
                normal = -normal;
            }
            // The view-dependent part uses the camera's axis, not the direction to this triangle,
            // so coplanar triangles get exactly the same shade.
            let facing = (-normal.dot(view.forward)).max(0.0);
            let diffuse = normal.dot(light).max(0.0);
            let intensity = ambient * (0.5 + 0.5 * facing) + (1.0 - ambient) * diffuse;
            let shaded = base_linear.map(|l| linear_to_srgb(l * intensity));

            let mut clipped = [Vector::ZERO; 4];
            let count = clip_near(cam, view.near, &mut clipped);
            for k in 1..count.saturating_sub(1) {
                let tri = [
                    view.project(clipped[0]),
                    view.project(clipped[k]),
                    view.project(clipped[k + 1]),
                ];
                let (w, h) = (target.width, target.height);
                if water {
                    let (depth, wd, wc) = (
                        &target.depth,
                        &mut target.water_depth,
                        &mut target.water_color,
                    );
                    rasterize(w, h, tri, |i, iz| {
                        if iz > depth[i] && iz > wd[i] {
                            wd[i] = iz;
                            wc[i] = shaded;
                        }
                    });
                } else {
                    let (depth, color) = (&mut target.depth, &mut target.color);
                    rasterize(w, h, tri, |i, iz| {
                        if iz > depth[i] {
                            depth[i] = iz;
                            color[i] = shaded;
                        }
                    });
                }
            }
        }
    }

    fn draw_grid(&self, view: &View, target: &mut Target, thickness: usize) {
        let s = &self.settings;
        let spacing = s.grid_spacing;
        let extent = s.grid_extent;
        let snap = |v: Real| (v / spacing).round() * spacing;
        let (cx, cz) = (snap(s.camera.target.x), snap(s.camera.target.z));
        let lines = (extent / spacing).floor() as i64;
        // Lines darken what lies under them: on the background and on a ground alike.
        let (minor, axis) = (0.2, 0.45);
        for k in -lines..=lines {
            let offset = k as Real * spacing;
            // Lines of constant x, then of constant z.
            for along_z in [true, false] {
                let (a, b, coord) = if along_z {
                    let x = cx + offset;
                    (
                        Vector::new(x, s.grid_y, cz - extent),
                        Vector::new(x, s.grid_y, cz + extent),
                        x,
                    )
                } else {
                    let z = cz + offset;
                    (
                        Vector::new(cx - extent, s.grid_y, z),
                        Vector::new(cx + extent, s.grid_y, z),
                        z,
                    )
                };
                let darken = if coord.abs() < 0.5 * spacing {
                    axis
                } else {
                    minor
                };
                // Fade with the distance from the grid centre.
                let fade = |p: Vector| {
                    let d = Vector::new(p.x - cx, 0.0, p.z - cz).length() / extent;
                    (1.0 - d * d).clamp(0.0, 1.0)
                };
                draw_line(view, target, a, b, darken, fade, thickness);
            }
        }
    }
}

/// The colour a mesh is drawn in: bodies as given, colliders muted, water bluish.
fn base_color(color: [u8; 3], kind: MeshKind) -> [u8; 3] {
    match kind {
        MeshKind::Body => color,
        MeshKind::Collider => {
            let luma = (0.3 * color[0] as Real + 0.59 * color[1] as Real + 0.11 * color[2] as Real)
                .round() as u8;
            let grey = mix(color, [luma; 3], 0.5);
            mix(grey, [255; 3], 0.15)
        }
        MeshKind::Water => mix(color, [40, 120, 215], 0.6),
    }
}

/// `a + (b - a) t`, per channel.
pub(super) fn mix(a: [u8; 3], b: [u8; 3], t: Real) -> [u8; 3] {
    [0, 1, 2].map(|k| (a[k] as Real + (b[k] as Real - a[k] as Real) * t).round() as u8)
}

fn srgb_to_linear(c: u8) -> Real {
    (c as Real / 255.0).powf(2.2)
}

fn linear_to_srgb(l: Real) -> u8 {
    (l.clamp(0.0, 1.0).powf(1.0 / 2.2) * 255.0).round() as u8
}
