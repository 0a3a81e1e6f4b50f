//! A small headless software renderer for quick looks at a scene; see [`Preview`].

use image::RgbImage;

use super::{Frame, FrameMesh, MeshKind};
use crate::error::{check_param, PliantError, Result};
use crate::math::{is_finite, Real, Vector};

/// A pinhole camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Position of the eye (m). Default `(3.0, 2.2, 4.0)`.
    pub eye: Vector,
    /// The point looked at, drawn at the image centre (m). Default `(0, 0.3, 0)`.
    pub target: Vector,
    /// The direction that appears upward in the image; need not be unit or orthogonal to the
    /// view direction, but must not be parallel to it. Default `+y`.
    pub up: Vector,
    /// Vertical field of view (degrees), in `(1, 179)`. Default 40.
    pub fov_y_degrees: Real,
}

impl Default for Camera {
    fn default() -> Self {
        Self {
            eye: Vector::new(3.0, 2.2, 4.0),
            target: Vector::new(0.0, 0.3, 0.0),
            up: Vector::Y,
            fov_y_degrees: 40.0,
        }
    }
}

impl Camera {
    /// The direction (from the target toward the eye) of [`Camera::fit`]'s three-quarter view:
    /// from the front right, somewhat above.
    pub fn default_view_direction() -> Vector {
        Vector::new(1.0, 0.75, 1.6).normalize()
    }

    /// A camera looking at the centre of the box `(min, max)` from the three-quarter view of
    /// [`Camera::default_view_direction`], at 40 degrees vertical field of view, just far enough
    /// for the whole box to fit (with a small margin) an image of the default 16:10 aspect.
    pub fn fit(min: Vector, max: Vector) -> Camera {
        Self::fit_from(min, max, Self::default_view_direction(), 40.0, 1.6)
    }

    /// Like [`Camera::fit`] with a chosen view `direction` (from the target toward the eye;
    /// any length), vertical field of view (degrees, clamped to `[5, 170]`) and image
    /// `aspect` (width / height). Falls back to the default camera when an input is not
    /// finite or the direction is zero.
    pub fn fit_from(
        min: Vector,
        max: Vector,
        direction: Vector,
        fov_y_degrees: Real,
        aspect: Real,
    ) -> Camera {
        let dir = direction.normalize_or_zero();
        if !is_finite(min)
            || !is_finite(max)
            || dir == Vector::ZERO
            || !fov_y_degrees.is_finite()
            || !aspect.is_finite()
            || aspect <= 0.0
        {
            return Camera::default();
        }
        let fov = fov_y_degrees.clamp(5.0, 170.0);
        let up = if dir.cross(Vector::Y).length() < 1e-3 {
            Vector::Z
        } else {
            Vector::Y
        };
        let center = (min + max) * 0.5;
        // The eye looks along -dir; every corner must be inside the view pyramid.
        let forward = -dir;
        let right = forward.cross(up).normalize();
        let cam_up = right.cross(forward);
        let tan_v = (0.5 * fov.to_radians()).tan();
        let tan_h = tan_v * aspect;
        let mut distance: Real = 0.0;
        for k in 0..8 {
            let corner = Vector::new(
                if k & 1 == 0 { min.x } else { max.x },
                if k & 2 == 0 { min.y } else { max.y },
                if k & 4 == 0 { min.z } else { max.z },
            ) - center;
            // Depth of the corner in front of the centre, seen from the eye.
            let toward_eye = corner.dot(dir);
            distance = distance
                .max(toward_eye + corner.dot(cam_up).abs() / tan_v)
                .max(toward_eye + corner.dot(right).abs() / tan_h);
        }
        let distance = if distance > 1e-6 {
            1.08 * distance
        } else {
            1.0
        };
        Camera {
            eye: center + dir * distance,
            target: center,
            up,
            fov_y_degrees: fov,
        }
    }

    /// [`Camera::fit`] to the bodies and water of `frame` (colliders such as a large ground
    /// would make the view too wide), or to all its meshes when it has neither; the default
    /// camera for an empty frame.
    pub fn looking_at_frame(frame: &Frame) -> Camera {
        frame
            .aabb_of_kinds(|k| k != MeshKind::Collider)
            .or_else(|| frame.aabb())
            .map_or_else(Camera::default, |(lo, hi)| Camera::fit(lo, hi))
    }

    fn validate(&self) -> Result<()> {
        for (name, v) in [
            ("camera.eye", self.eye),
            ("camera.target", self.target),
            ("camera.up", self.up),
        ] {
            if !is_finite(v) {
                return Err(PliantError::NonFinite {
                    what: name,
                    index: 0,
                });
            }
        }
        let forward = self.target - self.eye;
        check_param(
            "camera.target",
            forward.length(),
            "distinct from camera.eye",
            |d| d > 0.0,
        )?;
        check_param(
            "camera.up",
            forward
                .normalize()
                .cross(self.up.normalize_or_zero())
                .length(),
            "not parallel to the view direction",
            |s| s > 1e-4,
        )?;
        check_param(
            "camera.fov_y_degrees",
            self.fov_y_degrees,
            "in (1, 179) degrees",
            |f| f > 1.0 && f < 179.0,
        )
    }
}

/// What [`Preview`] draws and how.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PreviewSettings {
    /// Image width (pixels), `1..=8192`. Default 640.
    pub width: u32,
    /// Image height (pixels), `1..=8192`. Default 400.
    pub height: u32,
    /// The camera. Default [`Camera::default`]; see [`Camera::looking_at_frame`].
    pub camera: Camera,
    /// Direction from the scene toward the (directional) light; any non-zero length. Default
    /// `(0.6, 1.0, 0.2)`: from above and the right, so the three faces of a box seen
    /// from [`Camera::default_view_direction`] get three different shades.
    pub light_dir: Vector,
    /// Ambient light fraction in `[0, 1]`: how bright a surface facing away from the light is,
    /// relative to one facing it (in linear light; the part of it a surface gets grows as it
    /// turns toward the eye, so shapes stay readable in shadow). Default 0.25.
    pub ambient: Real,
    /// Background colour (sRGB). Default `[236, 239, 243]` (light grey).
    pub background: [u8; 3],
    /// Draw a grid of lines on the plane `y = grid_y`. Default `true`.
    pub draw_grid: bool,
    /// Height of the grid plane (m). Default 0.
    pub grid_y: Real,
    /// Half-size of the grid (m): lines run over `[-grid_extent, grid_extent]` around the
    /// camera target (snapped to the spacing), fading out toward the border. Default 5.
    pub grid_extent: Real,
    /// Distance between grid lines (m), `> 0`, at most 2000 lines per direction. Default 0.5.
    pub grid_spacing: Real,
    /// Opacity of water surfaces in `[0, 1]` (1 = opaque). Default 0.6.
    pub water_opacity: Real,
    /// Supersampling factor `1..=4`: the image is rendered at this many times the size in each
    /// direction and averaged down, for smooth edges at that squared cost. Default 1 (off).
    pub supersampling: u32,
}

impl Default for PreviewSettings {
    fn default() -> Self {
        Self {
            width: 640,
            height: 400,
            camera: Camera::default(),
            light_dir: Vector::new(0.6, 1.0, 0.2),
            ambient: 0.25,
            background: [236, 239, 243],
            draw_grid: true,
            grid_y: 0.0,
            grid_extent: 5.0,
            grid_spacing: 0.5,
            water_opacity: 0.6,
            supersampling: 1,
        }
    }
}

impl PreviewSettings {
    fn validate(&self) -> Result<()> {
        for (name, v) in [("width", self.width), ("height", self.height)] {
            check_param(name, v as Real, "1..=8192 pixels", |v| {
                (1.0..=8192.0).contains(&v)
            })?;
        }
        check_param("supersampling", self.supersampling as Real, "1..=4", |s| {
            (1.0..=4.0).contains(&s)
        })?;
        self.camera.validate()?;
        if !is_finite(self.light_dir) {
            return Err(PliantError::NonFinite {
                what: "light_dir",
                index: 0,
            });
        }
        check_param("light_dir", self.light_dir.length(), "non-zero", |l| {
            l > 0.0
        })?;
        check_param("ambient", self.ambient, "in [0, 1]", |a| {
            (0.0..=1.0).contains(&a)
        })?;
        check_param("water_opacity", self.water_opacity, "in [0, 1]", |a| {
            (0.0..=1.0).contains(&a)
        })?;
        if self.draw_grid {
            check_param("grid_y", self.grid_y, "finite (m)", |_| true)?;
            check_param("grid_spacing", self.grid_spacing, "> 0 (m)", |s| s > 0.0)?;
            check_param("grid_extent", self.grid_extent, "> 0 (m)", |e| e > 0.0)?;
            check_param(
                "grid_extent",
                self.grid_extent / self.grid_spacing,
                "at most 2000 grid spacings",
                |n| n <= 2000.0,
            )?;
        }
        Ok(())
    }
}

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

/// Camera frame and projection in one place.
struct View {
    eye: Vector,
    right: Vector,
    up: Vector,
    forward: Vector,
    /// Focal length (pixels).
    focal: Real,
    cx: Real,
    cy: Real,
    near: Real,
}

impl View {
    fn new(camera: &Camera, width: usize, height: usize) -> Self {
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
    fn to_camera(&self, p: Vector) -> Vector {
        let d = p - self.eye;
        Vector::new(d.dot(self.right), d.dot(self.up), d.dot(self.forward))
    }

    /// Screen position (pixels, y down) and inverse depth of a camera-space point in front of
    /// the near plane.
    #[inline]
    fn project(&self, c: Vector) -> ScreenVertex {
        let iz = 1.0 / c.z;
        ScreenVertex {
            x: self.cx + self.focal * c.x * iz,
            y: self.cy - self.focal * c.y * iz,
            iz,
        }
    }
}

#[derive(Clone, Copy, Debug)]
struct ScreenVertex {
    x: Real,
    y: Real,
    iz: Real,
}

/// The render target: colour and inverse-depth buffers, plus the translucent water layer.
struct Target {
    width: usize,
    height: usize,
    color: Vec<[u8; 3]>,
    depth: Vec<Real>,
    water_color: Vec<[u8; 3]>,
    water_depth: Vec<Real>,
}

impl Preview {
    /// A renderer with these settings.
    ///
    /// # Errors
    /// [`PliantError::BadParameter`] or [`PliantError::NonFinite`] naming the first setting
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
fn mix(a: [u8; 3], b: [u8; 3], t: Real) -> [u8; 3] {
    [0, 1, 2].map(|k| (a[k] as Real + (b[k] as Real - a[k] as Real) * t).round() as u8)
}

fn srgb_to_linear(c: u8) -> Real {
    (c as Real / 255.0).powf(2.2)
}

fn linear_to_srgb(l: Real) -> u8 {
    (l.clamp(0.0, 1.0).powf(1.0 / 2.2) * 255.0).round() as u8
}

/// Clips a camera-space triangle against the plane `z = near`, keeping `z >= near`. Writes the
/// resulting convex polygon (0, 3 or 4 vertices, same winding) to `out` and returns its size.
fn clip_near(tri: [Vector; 3], near: Real, out: &mut [Vector; 4]) -> usize {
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
fn rasterize(width: usize, height: usize, v: [ScreenVertex; 3], mut plot: impl FnMut(usize, Real)) {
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
fn draw_line(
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
fn downsample(target: &Target, width: u32, height: u32, ss: usize) -> RgbImage {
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
