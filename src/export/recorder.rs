//! Collecting preview frames and saving them as PNG or animated GIF.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use image::codecs::gif::{GifEncoder, Repeat};
use image::{Delay, ImageFormat, RgbImage};

use super::{Frame, Preview};
use crate::error::{check_param, PliantError, Result};
use crate::math::Real;

/// Saves an image as PNG at `path` (whatever its extension).
///
/// # Errors
/// [`PliantError::Write`] when the file cannot be written.
pub fn save_png(image: &RgbImage, path: impl AsRef<Path>) -> Result<()> {
    let path = path.as_ref();
    image
        .save_with_format(path, ImageFormat::Png)
        .map_err(|e| write_error(path, e))
}

fn write_error(path: &Path, e: impl std::fmt::Display) -> PliantError {
    PliantError::Write {
        path: path.to_path_buf(),
        reason: e.to_string(),
    }
}

/// Renders and keeps frames of a run for a PNG snapshot or an animated GIF.
///
/// GIFs get big quickly (a 640 x 400 frame of a simple scene is some 25 KB), so the recorder keeps only every
/// `stride`-th frame it is offered, at most `max_frames` of them, and
/// [`PreviewRecorder::write_gif`] can shrink frames by an integer factor.
#[derive(Clone, Debug)]
pub struct PreviewRecorder {
    preview: Preview,
    frames: Vec<RgbImage>,
    stride: usize,
    max_frames: usize,
    gif_downscale: u32,
    gif_speed: i32,
    offered: usize,
}

impl PreviewRecorder {
    /// A recorder drawing with `preview`; keeps every frame (stride 1), at most 300, GIF
    /// frames at full size, GIF quantiser speed 10.
    pub fn new(preview: Preview) -> Self {
        Self {
            preview,
            frames: Vec::new(),
            stride: 1,
            max_frames: 300,
            gif_downscale: 1,
            gif_speed: 10,
            offered: 0,
        }
    }

    /// Keep only every `stride`-th offered frame (the 0th, the `stride`-th, ...); `stride`
    /// of 0 counts as 1. Default 1.
    pub fn with_stride(mut self, stride: usize) -> Self {
        self.stride = stride.max(1);
        self
    }

    /// Keep at most this many frames; later ones are dropped. Default 300.
    pub fn with_max_frames(mut self, max_frames: usize) -> Self {
        self.max_frames = max_frames;
        self
    }

    /// Divide the GIF's width and height by this integer factor (area averaging); 0 counts as
    /// 1. PNGs stay at full size. Default 1.
    pub fn with_gif_downscale(mut self, factor: u32) -> Self {
        self.gif_downscale = factor.max(1);
        self
    }

    /// The GIF colour quantiser's speed, `1..=30`: 1 is best and slowest, 30 fastest.
    /// Default 10 (about 20 ms per 640 x 400 frame).
    ///
    /// # Errors
    /// [`PliantError::BadParameter`] outside `1..=30`.
    pub fn with_gif_speed(mut self, speed: i32) -> Result<Self> {
        check_param("gif_speed", speed as Real, "1..=30", |s| {
            (1.0..=30.0).contains(&s)
        })?;
        self.gif_speed = speed;
        Ok(self)
    }

    /// The renderer, for example to read its settings.
    pub fn preview(&self) -> &Preview {
        &self.preview
    }

    /// Mutable access to the renderer, for example to move the camera between frames.
    pub fn preview_mut(&mut self) -> &mut Preview {
        &mut self.preview
    }

    /// Offers a frame: renders and keeps it if it falls on the stride and there is room.
    /// Returns whether it was kept.
    pub fn record(&mut self, frame: &Frame) -> bool {
        let due = self.offered.is_multiple_of(self.stride);
        self.offered += 1;
        if !due || self.frames.len() >= self.max_frames {
            return false;
        }
        let image = self.preview.render(frame);
        self.frames.push(image);
        true
    }

    /// Keeps an image rendered elsewhere (subject to `max_frames`, not to the stride).
    /// Returns whether it was kept.
    pub fn push_image(&mut self, image: RgbImage) -> bool {
        if self.frames.len() >= self.max_frames {
            return false;
        }
        self.frames.push(image);
        true
    }

    /// The kept frames, oldest first.
    pub fn frames(&self) -> &[RgbImage] {
        &self.frames
    }

    /// Number of kept frames.
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    /// `true` when no frame is kept.
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    /// Drops all kept frames and restarts the stride count.
    pub fn clear(&mut self) {
        self.frames.clear();
        self.offered = 0;
    }

    /// Saves the last kept frame as PNG.
    ///
    /// # Errors
    /// [`PliantError::Empty`] with no frame, [`PliantError::Write`] if the file cannot be
    /// written.
    pub fn save_png(&self, path: impl AsRef<Path>) -> Result<()> {
        let last = self.frames.last().ok_or(PliantError::Empty {
            what: "preview recording",
        })?;
        save_png(last, path)
    }

    /// Writes all kept frames as an animated GIF that loops forever, each shown for
    /// `frame_delay_ms` milliseconds (GIF stores hundredths of a second, so the delay is
    /// rounded down to a multiple of 10 ms; browsers show delays under 20 ms slower).
    ///
    /// # Errors
    /// [`PliantError::Empty`] with no frame, [`PliantError::BadParameter`] (`"frame size"`)
    /// when frames differ in size or exceed 65535 pixels, [`PliantError::Write`] if encoding or
    /// writing fails.
    pub fn write_gif(&self, path: impl AsRef<Path>, frame_delay_ms: u32) -> Result<()> {
        let path = path.as_ref();
        let first = self.frames.first().ok_or(PliantError::Empty {
            what: "preview recording",
        })?;
        let size = first.dimensions();
        if let Some(other) = self.frames.iter().find(|f| f.dimensions() != size) {
            return Err(PliantError::BadParameter {
                name: "frame size",
                value: other.width() as Real,
                expected: "the same width and height for every frame",
            });
        }
        let factor = self.gif_downscale;
        let (w, h) = ((size.0 / factor).max(1), (size.1 / factor).max(1));
        if w > u16::MAX as u32 || h > u16::MAX as u32 {
            return Err(PliantError::BadParameter {
                name: "frame size",
                value: w.max(h) as Real,
                expected: "at most 65535 pixels per side",
            });
        }
        let file = File::create(path).map_err(|e| write_error(path, e))?;
        let mut writer = BufWriter::new(file);
        {
            let mut encoder = GifEncoder::new_with_speed(&mut writer, self.gif_speed);
            encoder
                .set_repeat(Repeat::Infinite)
                .map_err(|e| write_error(path, e))?;
            let delay = Delay::from_numer_denom_ms(frame_delay_ms, 1);
            for image in &self.frames {
                let scaled = if factor > 1 {
                    image::imageops::thumbnail(image, w, h)
                } else {
                    image.clone()
                };
                let rgba = image::DynamicImage::ImageRgb8(scaled).into_rgba8();
                encoder
                    .encode_frame(image::Frame::from_parts(rgba, 0, 0, delay))
                    .map_err(|e| write_error(path, e))?;
            }
        }
        writer.flush().map_err(|e| write_error(path, e))
    }
}
