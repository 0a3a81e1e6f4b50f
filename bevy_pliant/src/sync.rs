//! Each effect's `Mesh` asset, rewritten in place every frame: positions and normals into the
//! asset's own attribute buffers (no new asset, no allocation once the buffers have their size);
//! indices and texture coordinates are written once.

use bevy::asset::{Assets, Handle as AssetHandle, RenderAssetUsages};
use bevy::ecs::prelude::*;
use bevy::math::Vec3;
use bevy::mesh::{Indices, Mesh, PrimitiveTopology, VertexAttributeValues};
use pliant::mesh::{vertex_normals_into, FrameMesh};
use pliant::{EffectId, EffectSet};

use crate::spawn::{Handle, PliantBody};
use crate::step::PliantEffects;

/// What a [`PliantBody`]'s mesh is made of, and its reused buffers.
pub(crate) struct RenderState {
    /// FEM: the boundary vertices (increasing), whose positions the mesh shows.
    surface: Vec<u32>,
    /// Triangles over the mesh's vertices.
    triangles: Vec<[u32; 3]>,
    positions: Vec<Vec3>,
    normals: Vec<Vec3>,
    frame_meshes: Vec<FrameMesh>,
    pub(crate) mesh: AssetHandle<Mesh>,
}

impl RenderState {
    /// The initial mesh (with indices and texture coordinates) and the state that refreshes it.
    pub(crate) fn new(
        set: &EffectSet,
        handle: &Handle,
        uvs: Option<Vec<[f32; 2]>>,
    ) -> Result<(Mesh, RenderState), String> {
        let mut st = RenderState {
            surface: Vec::new(),
            triangles: Vec::new(),
            positions: Vec::new(),
            normals: Vec::new(),
            frame_meshes: Vec::new(),
            mesh: AssetHandle::default(),
        };
        let mut grid_uvs = None;
        match handle {
            Handle::Cloth(h) => st.triangles = set[*h].triangles().to_vec(),
            Handle::ShapeMatch(h) => st.triangles = set[*h].triangles().to_vec(),
            Handle::Fem(h) => {
                let b = &set[*h];
                let tris = b.boundary_triangles();
                let mut used: Vec<u32> = tris.iter().flatten().copied().collect();
                used.sort_unstable();
                used.dedup();
                let mut map = vec![u32::MAX; b.positions().len()];
                for (k, &v) in used.iter().enumerate() {
                    map[v as usize] = k as u32;
                }
                st.triangles = tris.iter().map(|t| t.map(|v| map[v as usize])).collect();
                st.surface = used;
            }
            Handle::Water(h) => {
                let w = &set[*h];
                let g = w.grid();
                // The topology of `ShallowWater::surface_mesh` (built once).
                st.triangles = w.surface_mesh().triangles;
                let (mx, mz) = ((g.nx() - 1) as f32, (g.nz() - 1) as f32);
                grid_uvs = Some(
                    (0..g.len())
                        .map(|k| {
                            let (i, j) = g.cell(k);
                            [i as f32 / mx, j as f32 / mz]
                        })
                        .collect::<Vec<_>>(),
                );
            }
            Handle::Other(..) => {}
        }
        st.refresh(set, handle);
        let n = st.positions.len();
        let uvs = match uvs {
            Some(u) if u.len() != n => {
                return Err(format!(
                    "with_uvs: {} texture coordinates for a mesh of {n} vertices",
                    u.len()
                ))
            }
            Some(u) => u,
            None => grid_uvs.unwrap_or_else(|| planar_uvs(&st.positions)),
        };
        let mut mesh = Mesh::new(
            PrimitiveTopology::TriangleList,
            RenderAssetUsages::default(),
        );
        mesh.insert_attribute(Mesh::ATTRIBUTE_POSITION, to_arrays(&st.positions));
        mesh.insert_attribute(Mesh::ATTRIBUTE_NORMAL, to_arrays(&st.normals));
        mesh.insert_attribute(Mesh::ATTRIBUTE_UV_0, uvs);
        mesh.insert_indices(Indices::U32(
            st.triangles.iter().flatten().copied().collect(),
        ));
        Ok((mesh, st))
    }

    pub(crate) fn with_mesh(mut self, mesh: AssetHandle<Mesh>) -> Self {
        self.mesh = mesh;
        self
    }

    /// Positions and normals of the effect now, into the reused buffers. Returns `true` when
    /// the topology changed (only effects of kind `Other` can do that).
    fn refresh(&mut self, set: &EffectSet, handle: &Handle) -> bool {
        let mut changed = false;
        match handle {
            Handle::Cloth(h) => self.copy(set[*h].positions()),
            Handle::ShapeMatch(h) => self.copy(set[*h].positions()),
            Handle::Fem(h) => {
                let p = set[*h].positions();
                self.positions.clear();
                self.positions
                    .extend(self.surface.iter().map(|&v| p[v as usize]));
            }
            Handle::Water(h) => {
                let w = &set[*h];
                let (g, heights) = (w.grid(), w.heights());
                self.positions.clear();
                self.positions
                    .extend(heights.iter().enumerate().map(|(k, &y)| {
                        let (i, j) = g.cell(k);
                        g.point(i, j, y as f32)
                    }));
            }
            Handle::Other(id, _) => changed = self.other(set, *id),
        }
        vertex_normals_into(&self.positions, &self.triangles, &mut self.normals);
        changed
    }

    fn copy(&mut self, p: &[Vec3]) {
        self.positions.clear();
        self.positions.extend_from_slice(p);
    }

    /// A user effect: its `frame_meshes`, concatenated.
    fn other(&mut self, set: &EffectSet, id: EffectId) -> bool {
        self.frame_meshes.clear();
        if let Some((_, e)) = set.iter().find(|(i, _)| *i == id) {
            e.frame_meshes(&mut self.frame_meshes);
        }
        let old = std::mem::take(&mut self.triangles);
        self.positions.clear();
        for m in &self.frame_meshes {
            let base = self.positions.len() as u32;
            self.triangles
                .extend(m.triangles.iter().map(|t| t.map(|v| v + base)));
            self.positions.extend_from_slice(&m.positions);
        }
        old != self.triangles
    }
}

fn to_arrays(v: &[Vec3]) -> Vec<[f32; 3]> {
    v.iter().map(|p| p.to_array()).collect()
}

/// Texture coordinates from the positions projected on the two longest sides of their bounding
/// box, scaled to `[0, 1]`.
fn planar_uvs(p: &[Vec3]) -> Vec<[f32; 2]> {
    let (lo, hi) = p.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), &q| (lo.min(q), hi.max(q)),
    );
    let ext = (hi - lo).max(Vec3::splat(f32::MIN_POSITIVE));
    let mut axes = [0usize, 1, 2];
    axes.sort_by(|&a, &b| ext[b].total_cmp(&ext[a]));
    let (u, v) = (axes[0].min(axes[1]), axes[0].max(axes[1]));
    p.iter()
        .map(|q| [(q[u] - lo[u]) / ext[u], (q[v] - lo[v]) / ext[v]])
        .collect()
}

fn write_vec3(mesh: &mut Mesh, attribute: bevy::mesh::MeshVertexAttribute, src: &[Vec3]) -> bool {
    match mesh.try_attribute_mut_option(attribute) {
        Ok(Some(VertexAttributeValues::Float32x3(v))) => {
            v.clear();
            v.extend(src.iter().map(|p| p.to_array()));
            true
        }
        _ => false,
    }
}

/// Rewrites every live effect's mesh asset in place.
pub(crate) fn sync_meshes(
    mut bodies: Query<&mut PliantBody>,
    contexts: Query<&PliantEffects>,
    mut meshes: ResMut<Assets<Mesh>>,
) {
    for mut body in &mut bodies {
        let Some(live) = body.live_mut() else {
            continue;
        };
        let Ok(p) = contexts.get(live.context) else {
            continue;
        };
        if p.effects.iter().all(|(i, _)| i != live.handle.id()) {
            continue;
        }
        let topology_changed = live.render.refresh(&p.effects, &live.handle);
        let Some(mut mesh) = meshes.get_mut(live.render.mesh.id()) else {
            continue;
        };
        let st = &live.render;
        let ok = write_vec3(&mut mesh, Mesh::ATTRIBUTE_POSITION, &st.positions)
            && write_vec3(&mut mesh, Mesh::ATTRIBUTE_NORMAL, &st.normals);
        if !ok {
            log::error!(
                "bevy_pliant: the mesh of an effect has no position or normal attribute in the \
                 main world (was it created with RenderAssetUsages::RENDER_WORLD only?)"
            );
        }
        if topology_changed {
            mesh.insert_indices(Indices::U32(
                st.triangles.iter().flatten().copied().collect(),
            ));
            mesh.insert_attribute(Mesh::ATTRIBUTE_UV_0, vec![[0.0f32; 2]; st.positions.len()]);
        }
    }
}
