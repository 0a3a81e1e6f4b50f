//! Where the preview looks from and what it draws: [`Camera`], [`PreviewSettings`].

use super::super::{Frame, MeshKind};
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

    pub(super) fn validate(&self) -> Result<()> {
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

/// What [`Preview`](super::Preview) draws and how.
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
    pub(super) fn validate(&self) -> Result<()> {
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
