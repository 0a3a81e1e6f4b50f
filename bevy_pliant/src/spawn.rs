//! [`PliantBody`]: an effect to spawn (from its builder), built and inserted into its context's
//! `EffectSet` once the rapier bodies it is attached to exist; removed when the entity goes.

use bevy::asset::Assets;
use bevy::ecs::prelude::*;
use bevy::math::Vec3;
use bevy::mesh::{Mesh, Mesh3d};
use bevy::transform::components::Transform;
use bevy_rapier3d::prelude::{
    DefaultRapierContext, RapierContextEntityLink, RapierRigidBodySet, RigidBody,
};
use pliant::cloth::{Cloth, ClothBuilder};
use pliant::fem::{FemBody, FemBuilder};
use pliant::rigid::{ShapeMatchBody, ShapeMatchBuilder};
use pliant::water::{ShallowWater, ShallowWaterBuilder};
use pliant::{Effect, EffectHandle, EffectId, EffectSet};

use crate::step::PliantEffects;
use crate::sync::RenderState;
use crate::PliantDiagnostics;

/// Which kind of effect a [`PliantBody`] is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum PliantEffectKind {
    /// `pliant::cloth::Cloth`.
    Cloth,
    /// `pliant::fem::FemBody`.
    Fem,
    /// `pliant::rigid::ShapeMatchBody`.
    ShapeMatch,
    /// `pliant::water::ShallowWater`.
    Water,
    /// Any other effect ([`PliantBody::effect`]).
    Other,
}

enum AttachAt {
    Local(Vec3),
    Here,
}

type InsertFn = Box<dyn FnOnce(&mut EffectSet) -> (EffectId, RemoveFn) + Send + Sync>;
type RemoveFn = Box<dyn Fn(&mut EffectSet) + Send + Sync>;

enum Spec {
    Cloth(ClothBuilder),
    Fem(FemBuilder),
    ShapeMatch(ShapeMatchBuilder),
    Water(ShallowWaterBuilder),
    Other(InsertFn),
}

/// The typed handle of a live effect.
pub(crate) enum Handle {
    Cloth(EffectHandle<Cloth>),
    Fem(EffectHandle<FemBody>),
    ShapeMatch(EffectHandle<ShapeMatchBody>),
    Water(EffectHandle<ShallowWater>),
    Other(EffectId, RemoveFn),
}

impl Handle {
    pub(crate) fn id(&self) -> EffectId {
        match self {
            Handle::Cloth(h) => h.id(),
            Handle::Fem(h) => h.id(),
            Handle::ShapeMatch(h) => h.id(),
            Handle::Water(h) => h.id(),
            Handle::Other(id, _) => *id,
        }
    }

    fn remove(&self, set: &mut EffectSet) {
        match self {
            Handle::Cloth(h) => drop(set.remove(*h)),
            Handle::Fem(h) => drop(set.remove(*h)),
            Handle::ShapeMatch(h) => drop(set.remove(*h)),
            Handle::Water(h) => drop(set.remove(*h)),
            Handle::Other(_, f) => f(set),
        }
    }
}

pub(crate) struct Live {
    pub(crate) context: Entity,
    pub(crate) handle: Handle,
    pub(crate) render: RenderState,
}

enum State {
    Pending(Spec),
    Live(Live),
    Failed(String),
}

/// An effect on an entity: spawn it with one of the constructors; the plugin builds it (after
/// bevy_rapier has created the bodies it is attached to) and inserts it into the `EffectSet` of
/// its rapier context (the entity's `RapierContextEntityLink`, else the default context). The
/// entity then gets a `Mesh3d` (a `Mesh` asset in world coordinates, rewritten in place every
/// frame; its `Transform` is set to the identity) and a [`PliantDiagnostics`]. Despawning the
/// entity, or removing this component, removes the effect.
///
/// Effects that become ready in the same tick are inserted in entity order.
#[derive(Component)]
pub struct PliantBody {
    state: State,
    kind: PliantEffectKind,
    attachments: Vec<(u32, Entity, AttachAt)>,
    uvs: Option<Vec<[f32; 2]>>,
}

impl PliantBody {
    fn new(kind: PliantEffectKind, spec: Spec) -> Self {
        Self {
            state: State::Pending(spec),
            kind,
            attachments: Vec::new(),
            uvs: None,
        }
    }

    /// A cloth. Pins to fixed points stay in the builder (`pin`, `pin_at`); attachments to
    /// bodies are given here as entities ([`PliantBody::attach`], [`PliantBody::attach_here`]).
    pub fn cloth(builder: ClothBuilder) -> Self {
        Self::new(PliantEffectKind::Cloth, Spec::Cloth(builder))
    }

    /// A FEM soft body (its mesh: the boundary surface).
    pub fn fem(builder: FemBuilder) -> Self {
        Self::new(PliantEffectKind::Fem, Spec::Fem(builder))
    }

    /// A shape-matching body.
    pub fn shape_match(builder: ShapeMatchBuilder) -> Self {
        Self::new(PliantEffectKind::ShapeMatch, Spec::ShapeMatch(builder))
    }

    /// A shallow-water region (its mesh: the surface, one vertex per column).
    pub fn water(builder: ShallowWaterBuilder) -> Self {
        Self::new(PliantEffectKind::Water, Spec::Water(builder))
    }

    /// Any effect, already built (a user effect). Its mesh is built from
    /// `Effect::frame_meshes` each frame (which allocates; the four built-in kinds do not).
    pub fn effect<T: Effect>(effect: T) -> Self {
        let insert: InsertFn = Box::new(move |set: &mut EffectSet| {
            let h = set.insert(effect);
            let remove: RemoveFn = Box::new(move |s: &mut EffectSet| drop(s.remove(h)));
            (h.id(), remove)
        });
        Self::new(PliantEffectKind::Other, Spec::Other(insert))
    }

    /// Attaches cloth vertex `vertex` to the rigid body of `body` at `local` (m, the body's
    /// frame); the vertex is moved there at the first step (`ClothBuilder::attach`). The body
    /// must be in the same rapier context. Only for cloth (other kinds fail to build).
    pub fn attach(mut self, vertex: u32, body: Entity, local: Vec3) -> Self {
        self.attachments
            .push((vertex, body, AttachAt::Local(local)));
        self
    }

    /// Attaches cloth vertex `vertex` to the rigid body of `body` where the vertex is when the
    /// effect is built (`ClothBuilder::attach_here` with the body's pose then).
    pub fn attach_here(mut self, vertex: u32, body: Entity) -> Self {
        self.attachments.push((vertex, body, AttachAt::Here));
        self
    }

    /// Texture coordinates of the mesh, one per vertex of the mesh this plugin builds (cloth,
    /// shape matching: the effect's vertices; FEM: the boundary vertices in increasing order;
    /// water: the columns). Default: the vertices' initial positions projected on the two
    /// longest sides of their bounding box, scaled to `[0, 1]` (water: `(i / (nx - 1),
    /// j / (nz - 1))`). For a grid cloth, `pliant::mesh::RenderMesh::grid(nu, nv).uvs` gives
    /// the grid's own.
    pub fn with_uvs(mut self, uvs: Vec<[f32; 2]>) -> Self {
        self.uvs = Some(uvs);
        self
    }

    /// The kind of effect.
    pub fn kind(&self) -> PliantEffectKind {
        self.kind
    }

    /// `true` once the effect is in its context's `EffectSet`.
    pub fn is_live(&self) -> bool {
        matches!(self.state, State::Live(_))
    }

    /// The build error, if building failed.
    pub fn error(&self) -> Option<&str> {
        match &self.state {
            State::Failed(e) => Some(e),
            _ => None,
        }
    }

    /// The context entity whose [`PliantEffects`] holds the effect, once live.
    pub fn context(&self) -> Option<Entity> {
        self.live().map(|l| l.context)
    }

    /// The effect's id in its context's `EffectSet`, once live.
    pub fn effect_id(&self) -> Option<EffectId> {
        self.live().map(|l| l.handle.id())
    }

    /// The cloth's handle (`effects.effects[handle]` is the `Cloth`), once live.
    pub fn cloth_handle(&self) -> Option<EffectHandle<Cloth>> {
        match self.live().map(|l| &l.handle) {
            Some(Handle::Cloth(h)) => Some(*h),
            _ => None,
        }
    }

    /// The FEM body's handle, once live.
    pub fn fem_handle(&self) -> Option<EffectHandle<FemBody>> {
        match self.live().map(|l| &l.handle) {
            Some(Handle::Fem(h)) => Some(*h),
            _ => None,
        }
    }

    /// The shape-matching body's handle, once live.
    pub fn shape_match_handle(&self) -> Option<EffectHandle<ShapeMatchBody>> {
        match self.live().map(|l| &l.handle) {
            Some(Handle::ShapeMatch(h)) => Some(*h),
            _ => None,
        }
    }

    /// The water's handle, once live.
    pub fn water_handle(&self) -> Option<EffectHandle<ShallowWater>> {
        match self.live().map(|l| &l.handle) {
            Some(Handle::Water(h)) => Some(*h),
            _ => None,
        }
    }

    pub(crate) fn live(&self) -> Option<&Live> {
        match &self.state {
            State::Live(l) => Some(l),
            _ => None,
        }
    }

    pub(crate) fn live_mut(&mut self) -> Option<&mut Live> {
        match &mut self.state {
            State::Live(l) => Some(l),
            _ => None,
        }
    }
}

/// What an attachment's entity resolves to this tick.
enum Resolved {
    Ready(
        Vec<(
            u32,
            bevy_rapier3d::rapier::dynamics::RigidBodyHandle,
            Option<Vec3>,
        )>,
    ),
    Wait,
    Fail(String),
}

#[allow(clippy::type_complexity)]
pub(crate) fn insert_effects(
    mut commands: Commands,
    mut bodies: Query<(
        Entity,
        &mut PliantBody,
        Option<&RapierContextEntityLink>,
        Option<&Mesh3d>,
    )>,
    default_context: Query<Entity, With<DefaultRapierContext>>,
    rigid: Query<Option<&RapierContextEntityLink>, With<RigidBody>>,
    mut contexts: Query<(&mut PliantEffects, &RapierRigidBodySet)>,
    mut meshes: ResMut<Assets<Mesh>>,
) {
    let mut pending: Vec<Entity> = bodies
        .iter()
        .filter(|(_, b, _, _)| matches!(b.state, State::Pending(_)))
        .map(|(e, ..)| e)
        .collect();
    if pending.is_empty() {
        return;
    }
    pending.sort();
    let default_context = default_context.iter().next();
    for entity in pending {
        let Ok((_, mut body, link, mesh3d)) = bodies.get_mut(entity) else {
            continue;
        };
        let Some(context) = link.map(|l| l.0).or(default_context) else {
            continue; // no rapier context yet
        };
        let Ok((mut effects, rb)) = contexts.get_mut(context) else {
            continue; // the context's PliantEffects is inserted by an observer's commands
        };
        let resolved = resolve(&body.attachments, context, default_context, &rigid, rb);
        let attach = match resolved {
            Resolved::Wait => continue,
            Resolved::Fail(e) => {
                fail(&mut commands, entity, &mut body, e);
                continue;
            }
            Resolved::Ready(a) => a,
        };
        let State::Pending(spec) = std::mem::replace(&mut body.state, State::Failed(String::new()))
        else {
            continue;
        };
        if !attach.is_empty() && !matches!(spec, Spec::Cloth(_)) {
            let e = format!(
                "{:?} effects take no attachments (only cloth does)",
                body.kind
            );
            fail(&mut commands, entity, &mut body, e);
            continue;
        }
        let set = &mut effects.effects;
        let built: Result<Handle, String> = match spec {
            Spec::Cloth(mut b) => {
                for (v, h, local) in attach {
                    b = match local {
                        Some(l) => b.attach(v, h, l),
                        None => b.attach_here(v, h, rb.bodies[h].position()),
                    };
                }
                b.build()
                    .map(|c| Handle::Cloth(set.insert(c)))
                    .map_err(|e| e.to_string())
            }
            Spec::Fem(b) => b
                .build()
                .map(|c| Handle::Fem(set.insert(c)))
                .map_err(|e| e.to_string()),
            Spec::ShapeMatch(b) => b
                .build()
                .map(|c| Handle::ShapeMatch(set.insert(c)))
                .map_err(|e| e.to_string()),
            Spec::Water(b) => b
                .build()
                .map(|c| Handle::Water(set.insert(c)))
                .map_err(|e| e.to_string()),
            Spec::Other(f) => {
                let (id, remove) = f(set);
                Ok(Handle::Other(id, remove))
            }
        };
        let handle = match built {
            Ok(h) => h,
            Err(e) => {
                fail(&mut commands, entity, &mut body, e);
                continue;
            }
        };
        let uvs = body.uvs.take();
        match RenderState::new(set, &handle, uvs) {
            Ok((mesh, render)) => {
                let mesh_handle = match mesh3d {
                    Some(m) => {
                        // The entity brought its own asset: fill it rather than add one.
                        let _ = meshes.insert(m.0.id(), mesh);
                        m.0.clone()
                    }
                    None => meshes.add(mesh),
                };
                let name = effect_name(set, handle.id());
                body.state = State::Live(Live {
                    context,
                    handle,
                    render: render.with_mesh(mesh_handle.clone()),
                });
                commands.entity(entity).insert((
                    Mesh3d(mesh_handle),
                    Transform::IDENTITY,
                    PliantDiagnostics {
                        name,
                        ..Default::default()
                    },
                ));
            }
            Err(e) => {
                handle.remove(set);
                fail(&mut commands, entity, &mut body, e);
            }
        }
    }
}

fn effect_name(set: &EffectSet, id: EffectId) -> &'static str {
    set.iter()
        .find(|(i, _)| *i == id)
        .map(|(_, e)| e.name())
        .unwrap_or("")
}

fn resolve(
    attachments: &[(u32, Entity, AttachAt)],
    context: Entity,
    default_context: Option<Entity>,
    rigid: &Query<Option<&RapierContextEntityLink>, With<RigidBody>>,
    rb: &RapierRigidBodySet,
) -> Resolved {
    let mut out = Vec::with_capacity(attachments.len());
    for (v, e, at) in attachments {
        let Ok(link) = rigid.get(*e) else {
            return Resolved::Fail(format!(
                "attachment of vertex {v}: entity {e} is not a bevy_rapier RigidBody"
            ));
        };
        let body_context = link.map(|l| l.0).or(default_context);
        if body_context.is_some() && body_context != Some(context) {
            return Resolved::Fail(format!(
                "attachment of vertex {v}: the body {e} is in another rapier context"
            ));
        }
        let Some(h) = rb.entity2body().get(e) else {
            return Resolved::Wait; // bevy_rapier creates it in its next SyncBackend
        };
        let local = match at {
            AttachAt::Local(l) => Some(*l),
            AttachAt::Here => None,
        };
        out.push((*v, *h, local));
    }
    Resolved::Ready(out)
}

fn fail(commands: &mut Commands, entity: Entity, body: &mut PliantBody, error: String) {
    log::error!(
        "bevy_pliant: the {:?} effect of entity {entity} was not built: {error}",
        body.kind
    );
    commands.entity(entity).insert(PliantDiagnostics {
        error: Some(error.clone()),
        ..Default::default()
    });
    body.state = State::Failed(error);
}

/// Despawning a [`PliantBody`] entity (or removing the component) removes its effect.
pub(crate) fn remove_effect(
    event: On<Remove<PliantBody>>,
    bodies: Query<&PliantBody>,
    mut sets: Query<&mut PliantEffects>,
) {
    let Ok(body) = bodies.get(event.event().entity) else {
        return;
    };
    if let Some(live) = body.live() {
        if let Ok(mut set) = sets.get_mut(live.context) {
            live.handle.remove(&mut set.effects);
        }
    }
}
