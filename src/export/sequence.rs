//! One mesh file per frame, for Blender and other viewers.

use std::collections::BTreeSet;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use super::{Frame, FrameMesh, MeshKind};
use crate::error::{PliantError, Result};

/// File format of a [`MeshSequenceWriter`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum MeshFormat {
    /// Wavefront OBJ: one `o <name>` object per mesh, 1-based faces, and a shared
    /// `materials.mtl` with one material per colour and kind (water is partly transparent).
    /// Blender: File > Import > Wavefront (.obj); objects keep their names.
    Obj,
    /// ASCII PLY: all meshes of the frame merged into one, with per-vertex colours.
    /// Blender: File > Import > Stanford (.ply).
    Ply,
}

impl MeshFormat {
    /// The file extension, without the dot.
    pub fn extension(self) -> &'static str {
        match self {
            MeshFormat::Obj => "obj",
            MeshFormat::Ply => "ply",
        }
    }
}

/// Name of the material library the OBJ files refer to, written next to them.
const MTL_FILE: &str = "materials.mtl";

/// Writes each [`Frame`] it is given to its own file, `frame_00000.<ext>`, `frame_00001.<ext>`,
/// ... in one directory, with vertices in world coordinates.
#[derive(Debug)]
pub struct MeshSequenceWriter {
    dir: PathBuf,
    format: MeshFormat,
    next_index: usize,
    materials: BTreeSet<([u8; 3], MeshKind)>,
}

impl MeshSequenceWriter {
    /// A writer into `dir` (created with its parents if missing), starting at frame 0.
    ///
    /// # Errors
    /// [`PliantError::Write`] if the directory cannot be created.
    pub fn new(dir: impl Into<PathBuf>, format: MeshFormat) -> Result<Self> {
        let dir = dir.into();
        std::fs::create_dir_all(&dir).map_err(|e| write_error(&dir, e))?;
        Ok(Self {
            dir,
            format,
            next_index: 0,
            materials: BTreeSet::new(),
        })
    }

    /// The output directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The file format.
    pub fn format(&self) -> MeshFormat {
        self.format
    }

    /// Number of frames written so far (the index of the next file).
    pub fn frames_written(&self) -> usize {
        self.next_index
    }

    /// The path the frame with this index is (or will be) written to.
    pub fn frame_path(&self, index: usize) -> PathBuf {
        self.dir
            .join(format!("frame_{index:05}.{}", self.format.extension()))
    }

    /// Writes `frame` to the next file and returns its path. Meshes without triangles are
    /// skipped.
    ///
    /// # Errors
    /// [`PliantError::NonFinite`] or [`PliantError::BadIndex`] from [`FrameMesh::validate`]
    /// (checked before anything is written), [`PliantError::Write`] if a file cannot be written.
    pub fn write(&mut self, frame: &Frame) -> Result<PathBuf> {
        for mesh in &frame.meshes {
            mesh.validate()?;
        }
        let path = self.frame_path(self.next_index);
        match self.format {
            MeshFormat::Obj => {
                let before = self.materials.len();
                self.materials
                    .extend(frame.meshes.iter().map(|m| (m.color, m.kind)));
                if self.materials.len() != before || before == 0 {
                    let mtl = self.dir.join(MTL_FILE);
                    write_file(&mtl, |w| write_mtl(w, &self.materials))?;
                }
                write_file(&path, |w| write_obj(w, frame))?;
            }
            MeshFormat::Ply => write_file(&path, |w| write_ply(w, frame))?,
        }
        self.next_index += 1;
        Ok(path)
    }
}

fn write_error(path: &Path, e: std::io::Error) -> PliantError {
    PliantError::Write {
        path: path.to_path_buf(),
        reason: e.to_string(),
    }
}

fn write_file(
    path: &Path,
    body: impl FnOnce(&mut BufWriter<File>) -> std::io::Result<()>,
) -> Result<()> {
    let file = File::create(path).map_err(|e| write_error(path, e))?;
    let mut w = BufWriter::new(file);
    body(&mut w).map_err(|e| write_error(path, e))?;
    w.flush().map_err(|e| write_error(path, e))
}

fn material_name(color: [u8; 3], kind: MeshKind) -> String {
    let kind = match kind {
        MeshKind::Body => "body",
        MeshKind::Collider => "collider",
        MeshKind::Water => "water",
    };
    format!(
        "pliant_{kind}_{:02x}{:02x}{:02x}",
        color[0], color[1], color[2]
    )
}

/// An OBJ object name: no whitespace, never empty.
fn object_name(mesh: &FrameMesh, index: usize) -> String {
    let name: String = mesh
        .name
        .chars()
        .map(|c| if c.is_whitespace() { '_' } else { c })
        .collect();
    if name.is_empty() {
        format!("mesh_{index}")
    } else {
        name
    }
}

fn write_mtl(w: &mut impl Write, materials: &BTreeSet<([u8; 3], MeshKind)>) -> std::io::Result<()> {
    writeln!(w, "# pliant materials")?;
    for &(color, kind) in materials {
        let [r, g, b] = color.map(|c| c as f32 / 255.0);
        writeln!(w, "newmtl {}", material_name(color, kind))?;
        writeln!(w, "Kd {r:.4} {g:.4} {b:.4}")?;
        writeln!(w, "Ka 0 0 0")?;
        writeln!(w, "Ks 0.1 0.1 0.1")?;
        writeln!(w, "d {}", if kind == MeshKind::Water { 0.6 } else { 1.0 })?;
        writeln!(w, "illum 2")?;
    }
    Ok(())
}

fn write_obj(w: &mut impl Write, frame: &Frame) -> std::io::Result<()> {
    writeln!(
        w,
        "# pliant frame, time {} s, {} meshes",
        frame.time,
        frame.meshes.len()
    )?;
    writeln!(w, "mtllib {MTL_FILE}")?;
    let mut base = 1usize;
    for (i, mesh) in frame.meshes.iter().enumerate() {
        if mesh.triangles.is_empty() {
            continue;
        }
        writeln!(w, "o {}", object_name(mesh, i))?;
        writeln!(w, "usemtl {}", material_name(mesh.color, mesh.kind))?;
        for p in &mesh.positions {
            writeln!(w, "v {} {} {}", p.x, p.y, p.z)?;
        }
        for t in &mesh.triangles {
            writeln!(
                w,
                "f {} {} {}",
                t[0] as usize + base,
                t[1] as usize + base,
                t[2] as usize + base
            )?;
        }
        base += mesh.positions.len();
    }
    Ok(())
}

fn write_ply(w: &mut impl Write, frame: &Frame) -> std::io::Result<()> {
    let meshes: Vec<&FrameMesh> = frame
        .meshes
        .iter()
        .filter(|m| !m.triangles.is_empty())
        .collect();
    let num_vertices: usize = meshes.iter().map(|m| m.positions.len()).sum();
    let num_faces: usize = meshes.iter().map(|m| m.triangles.len()).sum();
    writeln!(w, "ply")?;
    writeln!(w, "format ascii 1.0")?;
    writeln!(w, "comment pliant frame, time {} s", frame.time)?;
    for (i, m) in meshes.iter().enumerate() {
        writeln!(
            w,
            "comment mesh {} ({:?}): {} vertices, {} triangles",
            object_name(m, i),
            m.kind,
            m.positions.len(),
            m.triangles.len()
        )?;
    }
    writeln!(w, "element vertex {num_vertices}")?;
    writeln!(w, "property float x")?;
    writeln!(w, "property float y")?;
    writeln!(w, "property float z")?;
    writeln!(w, "property uchar red")?;
    writeln!(w, "property uchar green")?;
    writeln!(w, "property uchar blue")?;
    writeln!(w, "element face {num_faces}")?;
    writeln!(w, "property list uchar uint vertex_indices")?;
    writeln!(w, "end_header")?;
    for m in &meshes {
        let [r, g, b] = m.color;
        for p in &m.positions {
            writeln!(w, "{} {} {} {r} {g} {b}", p.x, p.y, p.z)?;
        }
    }
    let mut base = 0usize;
    for m in &meshes {
        for t in &m.triangles {
            writeln!(
                w,
                "3 {} {} {}",
                t[0] as usize + base,
                t[1] as usize + base,
                t[2] as usize + base
            )?;
        }
        base += m.positions.len();
    }
    Ok(())
}
