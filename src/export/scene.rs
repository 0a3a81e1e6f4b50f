//! [`SceneRecorder`]: everything an example scene writes, from one call per frame.

use std::path::{Path, PathBuf};

use super::{
    save_png, Camera, Frame, MeshFormat, MeshSequenceWriter, Preview, PreviewRecorder,
    PreviewSettings,
};
use crate::error::{PliantError, Result};

/// What a [`SceneRecorder`] writes and how often.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SceneRecorderOptions {
    /// Format of the per-frame mesh files, or `None` for no mesh sequence. Default `Obj`.
    pub mesh_format: Option<MeshFormat>,
    /// Write a mesh file every `mesh_stride` frames. Default 1 (every frame).
    pub mesh_stride: usize,
    /// Render a preview image every `preview_stride` frames. Default 2.
    pub preview_stride: usize,
    /// At most this many preview images are kept for the GIF. Default 240.
    pub max_preview_frames: usize,
    /// Write every kept preview image as `preview/frame_00000.png` as well. Default `true`.
    pub preview_pngs: bool,
    /// Milliseconds per GIF frame. Default 40 (25 fps).
    pub gif_frame_ms: u32,
    /// GIF frames are shrunk by this integer factor (the PNGs keep full size). Default 2.
    pub gif_downscale: u32,
    /// Preview settings; `camera` is replaced by a fit of the first frame when
    /// `fit_camera` is set. Default [`PreviewSettings::default`].
    pub preview: PreviewSettings,
    /// Frame the camera on the first captured frame ([`Camera::looking_at_frame`]) and keep it
    /// fixed afterwards. Default `true`.
    pub fit_camera: bool,
}

impl Default for SceneRecorderOptions {
    fn default() -> Self {
        Self {
            mesh_format: Some(MeshFormat::Obj),
            mesh_stride: 1,
            preview_stride: 2,
            max_preview_frames: 240,
            preview_pngs: true,
            gif_frame_ms: 40,
            gif_downscale: 2,
            preview: PreviewSettings::default(),
            fit_camera: true,
        }
    }
}

/// The files a [`SceneRecorder`] wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneOutputs {
    /// The output folder.
    pub dir: PathBuf,
    /// Folder of the mesh sequence, if any.
    pub meshes: Option<PathBuf>,
    /// Number of mesh files written.
    pub mesh_frames: usize,
    /// The animated GIF.
    pub gif: PathBuf,
    /// A PNG of the last preview frame.
    pub last_png: PathBuf,
    /// Number of preview frames rendered.
    pub preview_frames: usize,
}

impl std::fmt::Display for SceneOutputs {
    /// Two lines for a person: what was written, and where.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "wrote {} mesh frames", self.mesh_frames)?;
        if let Some(meshes) = &self.meshes {
            write!(f, " to {}", meshes.display())?;
        }
        writeln!(
            f,
            ", {} preview frames, {} and {}",
            self.preview_frames,
            self.gif.display(),
            self.last_png.display()
        )?;
        write!(f, "outputs in {}", self.dir.display())
    }
}

/// Writes a scene's outputs under one folder: `meshes/frame_00000.obj...` (one file per frame,
/// loadable in Blender as a mesh sequence), `preview/frame_00000.png...`, `<name>.gif` and
/// `<name>.png` (the last frame).
pub struct SceneRecorder {
    dir: PathBuf,
    options: SceneRecorderOptions,
    meshes: Option<MeshSequenceWriter>,
    preview: Option<PreviewRecorder>,
    frames: usize,
    pngs: usize,
}

impl SceneRecorder {
    /// Creates `dir` (and its subfolders).
    ///
    /// # Errors
    /// [`PliantError::Write`] if a folder cannot be created; [`PliantError::BadParameter`] for
    /// invalid preview settings.
    pub fn new(dir: impl Into<PathBuf>, options: SceneRecorderOptions) -> Result<Self> {
        let dir = dir.into();
        std::fs::create_dir_all(&dir).map_err(|e| write_error(&dir, e))?;
        let meshes = match options.mesh_format {
            Some(f) => Some(MeshSequenceWriter::new(dir.join("meshes"), f)?),
            None => None,
        };
        if options.preview_pngs {
            let p = dir.join("preview");
            std::fs::create_dir_all(&p).map_err(|e| write_error(&p, e))?;
        }
        // Validate the settings now, not at the first frame.
        Preview::new(options.preview)?;
        Ok(Self {
            dir,
            options,
            meshes,
            preview: None,
            frames: 0,
            pngs: 0,
        })
    }

    /// The output folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Records one frame (call once per simulated frame).
    ///
    /// # Errors
    /// [`PliantError::Write`] if a file cannot be written, or the frame's meshes are invalid.
    pub fn capture(&mut self, frame: &Frame) -> Result<()> {
        let i = self.frames;
        self.frames += 1;
        if let Some(w) = &mut self.meshes {
            if i.is_multiple_of(self.options.mesh_stride.max(1)) {
                w.write(frame)?;
            }
        }
        if self.preview.is_none() {
            let mut settings = self.options.preview;
            if self.options.fit_camera {
                settings.camera = Camera::looking_at_frame(frame);
            }
            self.preview = Some(
                PreviewRecorder::new(Preview::new(settings)?)
                    .with_stride(self.options.preview_stride.max(1))
                    .with_max_frames(self.options.max_preview_frames)
                    .with_gif_downscale(self.options.gif_downscale.max(1)),
            );
        }
        let rec = self.preview.as_mut().expect("created above");
        if rec.record(frame) && self.options.preview_pngs {
            let img = rec.frames().last().expect("just recorded");
            save_png(
                img,
                self.dir
                    .join("preview")
                    .join(format!("frame_{:05}.png", self.pngs)),
            )?;
            self.pngs += 1;
        }
        Ok(())
    }

    /// Writes `<name>.gif` and `<name>.png` and says where everything went.
    ///
    /// # Errors
    /// [`PliantError::Write`] if nothing was captured or a file cannot be written.
    pub fn finish(self, name: &str) -> Result<SceneOutputs> {
        let rec = self.preview.ok_or_else(|| PliantError::Write {
            path: self.dir.clone(),
            reason: "no frame was captured".into(),
        })?;
        let gif = self.dir.join(format!("{name}.gif"));
        rec.write_gif(&gif, self.options.gif_frame_ms)?;
        let last_png = self.dir.join(format!("{name}.png"));
        rec.save_png(&last_png)?;
        Ok(SceneOutputs {
            meshes: self.meshes.as_ref().map(|m| m.dir().to_path_buf()),
            mesh_frames: self.meshes.as_ref().map_or(0, |m| m.frames_written()),
            dir: self.dir,
            gif,
            last_png,
            preview_frames: rec.len(),
        })
    }
}

fn write_error(path: &Path, e: std::io::Error) -> PliantError {
    PliantError::Write {
        path: path.to_path_buf(),
        reason: e.to_string(),
    }
}
