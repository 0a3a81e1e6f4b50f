//! The coupling layer: contacts between pliant's bodies and rapier's colliders, resolved with
//! equal and opposite impulses.
//!
//! It sits above the pipeline and beside the effects: it asks the geometry layer
//! ([`crate::collision`], which answers questions and pushes nothing) where the colliders are,
//! moves the effect's particles out of them, and queues the reactions on rapier's bodies in the
//! [`StepContext`](crate::StepContext)'s ledger. Effects call it; they never import each other.
//!
//! - [`ContactParameters`]: how an effect's particles touch colliders (material, thickness,
//!   resting threshold), validated in one place ([`ContactParameters::validate`]).
//! - [`particle_candidates`]: the colliders an effect's particles can reach this step (one
//!   broad-phase query per effect and step).
//! - [`resolve_particle_contacts`] and its variants at a substep's time and swept along each
//!   particle's motion.
//!
//! # FEM soft bodies and rapier bodies: co-integration
//!
//! A [`FemBody`](crate::fem::FemBody) (with the default
//! [`SurfaceCoupling`](crate::fem::SurfaceCoupling)) integrates the motion of every dynamic
//! rapier body it touches inside its own substeps, instead of leaving it on the path rapier's
//! step gave it:
//!
//! - **When the contact is computed.** Every substep, between the body's boundary triangles and
//!   the dynamic collider at that substep's time: rapier's pose rewound along the body's
//!   velocity, *plus* the displacement and rotation the contacts of the earlier substeps of this
//!   frame gave it (a "shadow" of the body, moving with its updated velocity).
//! - **How.** A velocity pass (projected Gauss–Seidel on the accumulated normal impulse, `>= 0`,
//!   and Coulomb friction, with the triangle's inverse mass and the body's inverse mass matrix),
//!   then a position pass that removes the penetration below the contact thickness by moving
//!   the triangle's vertices and the body's shadow apart in proportion to their inverse masses
//!   (no velocity change, no momentum).
//! - **When each side feels it.** The soft vertices at once, in the substep (the solve works
//!   on per-vertex velocity changes, added once at its end). The rapier body through the
//!   ledger at the end of the stage: the impulses of all the frame's substeps, summed in f64
//!   and queued once (its velocity), and the displacement its shadow has beyond rapier's path
//!   ([`StepContext::displace_body`](crate::StepContext::displace_body)), so it ends the frame
//!   where the substepped motion has it, not one frame late.
//! - **Why it rests.** A resting body is caught within the substep its gravity-driven path
//!   reaches the contact thickness, and stays there: its end-of-frame position no longer sinks
//!   by the frame's `g dt²` nor bounces on a lagged correction. Its velocity after the stage
//!   holds the support rapier's next gravity step uses up. The position pass removes only a
//!   tenth of the depth per substep ([`SurfaceCoupling::push_out`](crate::fem::SurfaceCoupling),
//!   default `0.1`): it moves vertices without a force, and at `0.5` those moves fed a slow
//!   walk of a heavy box along the mesh's diagonal (2560 kg on a 256 kg, 500 kPa block: 100 mm
//!   and 0.06 rad in 5 s, at dt 1/60 and 1/240 alike, for a flat and a tall box alike; 2 mm at
//!   `0.1`). The bounce of a heavy body on the block (the body-on-block spring) is damped by the
//!   strain-rate damping ([`FemParameters::strain_damping`](crate::fem::FemParameters)), which
//!   acts on the block's rate of deformation and so on that spring. Measured (tests/coupling,
//!   jitter over the last second of 5 s): box : block 0.1, 0.5, 1, 2 and 5 : 1 on 500 kPa
//!   below 0.1 mm, 0.1 and 1 : 1 on 50 kPa below 1.5 mm; 10 : 1 on 500 kPa 1.45 mm (3.9 mm
//!   without the support below).
//! - **Support before rapier's step** ([`SurfaceCoupling::support`](crate::fem::SurfaceCoupling),
//!   default on). In stage 1 each dynamic body the contacts touched gets the mean force and
//!   torque (about its centre of mass) they gave it, the weaker of the last two frames'; at
//!   every substep of stage 3 its shadow gives that support's share of the substep back
//!   (`F dt_sub`, `T dt_sub`, in velocity and in the summed impulse), so over the frame the body
//!   receives exactly the contacts' impulses and the support may fall to nothing (a body that
//!   leaves the surface gets it all back) as well as rise. rapier's own contacts between that
//!   body and bodies stacked on it then see the support in the same step: two 25.6 kg boxes on
//!   a 500 kPa block rest (0.1 mm jitter; without the support the top one walked 128 mm), three
//!   stand (2.2 mm jitter; toppled before). A load shared evenly over the substeps also stops
//!   the once-per-frame blow of a body caught at the first substep. The weaker of two frames
//!   keeps it stable: a support pushed too strong lets the body leave the surface in the
//!   frame's first substeps, the contacts then give less and the next support is too weak
//!   (a two-frame swing a light box sliding to rest on a thin slab showed at 0.06 m/s).
//! - **Why it adds no energy and keeps momentum.** Every impulse is applied equal and opposite
//!   to the triangle's vertices and the body; the position pass and the displacement exchange
//!   no momentum and only remove penetration. Damping acts on deformation only: the body's
//!   linear and angular momentum after the internal forces and the damping are set, in f64, to
//!   their values at the substep's start plus gravity's, and the vertex update works on the
//!   velocities relative to the body's mean velocity, so f32 rounding does not drift either
//!   (the last rounding residual of the linear momentum goes to one vertex per substep).
//!   Measured (tests/coupling): a box pushed into a free block at 1 m/s, gravity off, never has
//!   more kinetic plus elastic energy than at the start; the pair's momentum stays within
//!   3e-10 to 1e-7 relative over 1 s (before: 5e-6 to 1.2e-5).
//! - **What was tried and not kept.** Two or three passes of the strain-rate damping per
//!   substep (applied after the elastic update) and a per-vertex limit half as strict both made
//!   the heavy box's walk worse (offset 40 to 220 mm); a larger `strain_damping` does not damp
//!   the bounce more (3.6 mm at 0.1 s): the per-vertex limit caps it.
//! - **Limits.** Vertices do not test dynamic colliders (the triangles do); a body touched by
//!   two FEM bodies gets each one's displacement; rapier's own contacts between bodies stacked
//!   on the FEM body still see the support one frame late (stacks of two and three topple); a
//!   sharp heavy box (load above about 0.3 E) collapses the corner elements of a coarse mesh
//!   and goes through.

//! # Rigid bodies: ImpulseBody and ShapeMatchBody
//!
//! pliant's rigid bodies ([`ImpulseBody`](crate::rigid::ImpulseBody),
//! [`ShapeMatchBody`](crate::rigid::ShapeMatchBody)) keep **persistent contacts**: one per body
//! point (mesh vertex or particle) inside a collider, keyed by `(point, collider)`, with the
//! accumulated impulse `lambda` (normal and friction) it carried in the last substep.
//!
//! - **How the force is computed.** Each substep, the contacts are solved together by projected
//!   Gauss-Seidel on velocities (up to `contact_iterations` passes, fewer once no impulse
//!   changes by more than 1e-4 of the largest: a warm-started resting body takes one or two,
//!   an impact all of them): the normal impulse is kept `>= 0`
//!   and brings the approach speed to the restitution target (0 below the resting threshold),
//!   the friction impulse stays inside Coulomb's cone `|lambda_t| <= mu lambda_n` on the
//!   accumulated impulse. It starts from the kept impulses (warm start), and each pass may lower
//!   an impulse as well as raise it. A dynamic rapier body's own response (its `M^-1` and
//!   `I^-1` at the contact point) is part of the solve, so an impact shares momentum the way a
//!   two-body collision does. A position pass then pushes the depth beyond the slop out of the
//!   colliders (pliant's body moves; rapier's bodies are not moved).
//! - **When each side feels it.** The pliant body gets every impulse in its own substeps
//!   (stage 3). A dynamic rapier body gets, in stage 1, the reaction of the last substep's
//!   contacts as a *force* (`-lambda / dt_sub` at the contact point) for rapier's step, so
//!   rapier's solver carries the pliant body's weight down to what the rapier body rests on
//!   within that same step, instead of integrating gravity into it first and being pushed back a
//!   frame later. In stage 3 the solve treats that force as paid: the rapier body gets
//!   `-(lambda - p)` as an impulse per contact and substep (`p`: the force's share of the
//!   substep), and `+p` back for a contact that has gone.
//! - **Why it balances and rests.** The pliant body receives `sum lambda`, the rapier body
//!   `-F dt - sum (lambda - p) = -sum lambda`: momentum balances exactly (to f32 rounding: 1e-9
//!   to 1e-6 relative across a collision, gravity off). In resting contact `lambda` equals the
//!   force already paid, the stage-3 impulse is zero and nothing is lagged; a contact that
//!   separates takes its support back in the same frame. Friction solved per contact brings the
//!   tangential velocity to zero at every contact of a resting body, so it does not creep (the
//!   old averaged single contact point crept 11 to 73 mm in 2 s on 10 to 25 degree ramps).
//! - **Energy.** Impacts are solved with the restitution target and the two bodies' masses, so a
//!   collision (gravity off) loses energy as a two-body collision with that restitution does;
//!   the support force is the last substep's impulse, which is small right after an impact (the
//!   impact is taken in its first substep).
//! - **Held rapier bodies** (`held_supports`, on by default, off in the classic presets). In
//!   the solve a dynamic rapier body is not taken as free when rapier's last step had it resting
//!   on something: its solver contacts with fixed bodies (or with dynamic bodies resting on
//!   fixed ones), those not opening, hold it along their normals and, where they stick (slide
//!   slower than 1 cm/s), along the surface. The body then gives way in the solve only in the
//!   directions those contacts leave free, its velocity into what holds it is not seen
//!   (rapier's next step stops it), and the held part of the impulses it is sent, which rapier's
//!   contacts would carry on down to the fixed bodies, is not sent: the free part is, and what
//!   the holds take along the surface beyond what friction under the body can take (its mean
//!   friction coefficient times its weight, its stage-1 load and the pressing part). Momentum
//!   still balances where nothing holds (a collision in the air, gravity off), and the held
//!   share goes to the fixed bodies, as in rapier. For a held body the stage-1 support is the
//!   smaller of the last substep's impulse and the frame's mean (an impact in the last substep
//!   is not support), and its load is blended from frame to frame (`M += (E - M) / 8`, the
//!   difference pushed along the held directions only), so a compliant stack does not see its
//!   load switched on and off as the contacts come and go. Without holds, a light box under a
//!   heavy body shares the body's slip and tilt every frame and rapier then stops the box and
//!   not the body: a cube ten times a box's mass on a stack of two or three walked 66 to 121 mm
//!   off the axis in 5 s; held, under 2 mm, and twenty times under 3.2 mm, with jitter under
//!   0.05 mm.
//! - **Known limit.** The pliant body's inertia is invisible to rapier's step: its support is
//!   one frame old, and rapier's stack sees it as an external force.
//!
//! # Cloth
//!
//! A [`Cloth`](crate::cloth::Cloth) meets rapier's colliders in [`Stage::AfterRigid`](crate::Stage),
//! at each substep, in three layers (see the [cloth module](crate::cloth) for the details):
//!
//! 1. *Clamps inside the solve*: vertices within twice the thickness of a collider are held on
//!    its tangent plane; against a dynamic body each carries its share of the body's effective
//!    mass (mass splitting), and the clamp's multiplier goes to the body as an impulse, so a
//!    heavy body on a light cloth is carried by the springs' tension.
//! 2. *Vertex contacts after the solve*: [`resolve_particle_contacts_swept`] keeps every vertex
//!    the thickness outside every collider, swept along its motion, with mass-split reactions.
//! 3. *Triangle contacts* (on by default,
//!    [`ClothParameters::triangle_contacts`](crate::cloth::ClothParameters::triangle_contacts)):
//!    parry's contact query between each nearby cloth triangle and the collider's shape (any
//!    rapier shape). The triangle moves out of the shape by the overlap (vertices by
//!    barycentric weights); the body's share of that overlap (by inverse masses) becomes an
//!    impulse on the vertices and, opposite, on a dynamic body; an inelastic impulse with
//!    Coulomb friction removes the approach, the body receiving exactly the momentum the
//!    vertices received. Each contact's overlap is re-evaluated after the earlier ones of the
//!    pass (shared vertices, impulses already queued on a dynamic body), so nothing is pushed
//!    twice: that is what keeps a light body in a pocket of many triangles from being thrown
//!    out.
//!
//! After the solve and before these contacts, *tethers* and strain passes
//! ([`ClothParameters::stretch_limit`](crate::cloth::ClothParameters::stretch_limit), on by
//! default at 10 %) keep every vertex within `1.1` times its rest distance of its nearest fixed
//! pins and shorten springs stretched beyond it, a vertex pressed against a dynamic body
//! counting with the body's share of mass: a caught body cannot push a pinned cloth beyond
//! that, which is what lets it come to rest instead of bouncing on a deep, lagged rebound.
//!
//! Every reaction reaches rapier through the ledger after rapier's step, so a body feels the
//! cloth one frame late (the lag of [`World::step`](crate::World::step)'s contract, unchanged).
//!
//! **Co-integration** (opt-in,
//! [`ClothParameters::co_integrate`](crate::cloth::ClothParameters::co_integrate)): the FEM's
//! shadows and stage-1 support (module `shadow`, shared by both) for the bodies the cloth
//! touches. The cloth queues its reactions on the ledger as it goes, so a body's velocity
//! within the frame is rapier's plus what the cloth queued so far
//! ([`StepContext::body_velocity_at`](crate::StepContext::body_velocity_at)); at the start of
//! every solver step each shadow moves on with that velocity change and gives back its share
//! of the stage-1 support, and the cloth's contact queries (clamps, vertex and triangle
//! contacts, which then run after every solver step) meet the body's colliders at rapier's
//! pose rewound to that time *plus* the shadow's displacement and rotation. At the end of the
//! frame the displacement is queued ([`StepContext::displace_body`](crate::StepContext::displace_body))
//! and the contacts' mean force becomes the next stage 1's support (the weaker of the last two
//! frames). On the fabric trampoline (0.3 kg/m², 7 solver steps per frame) it catches the
//! ball, the 10 kg box and the box corner-first with both solvers and no cut (without it the
//! box goes through), but they keep bouncing (0.46–1.34 m/s after 10 s).
//!
//! **Damping and resting.** How long a cloth keeps bouncing under a body is set by
//! [`ClothParameters::spring_damping`](crate::cloth::ClothParameters::spring_damping) (a rate,
//! default 100 /s, both solvers): it damps the springs' stretching rate only, with
//! impulses equal and opposite on each spring's ends, so a cloth in free flight is not slowed
//! and a collision keeps its momentum. Air drag on absolute velocities is the separate
//! [`ClothParameters::linear_damping`](crate::cloth::ClothParameters::linear_damping), off by
//! default (the classic preset keeps its 0.303 /s). An implicit cloth that nothing holds (no
//! pin, no contact) gets its momentum exactly
//! ([`ClothParameters::exact_free_flight`](crate::cloth::ClothParameters::exact_free_flight):
//! the unconverged uniform mode of the Jacobi iterations is corrected), so free flight is exact
//! to f32 rounding.
//!
//! Measured at the defaults (1 kg per vertex, dt 1/60; `tests/coupling/cloth.rs`, 21 x 21
//! trampoline over 4 x 4 m pinned at its corners, bodies dropped 1 m): every body is caught
//! (none below the cloth, both solvers); 10 kg boxes face-down and corner-first come to rest
//! (0.01–0.05 m/s in the last second of 10 s; a 50 kg box too with the implicit solver), but a
//! box's face cuts up to 0.03 m into the cloth (limit thickness + 5 mm = 0.025 m) and the 1 kg
//! ball keeps rolling in its pocket (0.18–0.87 m/s). Known limits: a light cloth (areal
//! density, grams per vertex) at the default stiffness does not converge in the implicit
//! solver's iterations and lets a heavy body tear through (see
//! [`ClothBuilder::mass`](crate::cloth::ClothBuilder::mass); the opt-in
//! [`ClothParameters::max_stiffness_ratio`](crate::cloth::ClothParameters::max_stiffness_ratio)
//! makes such a cloth converge and hold its shape, but its solver steps against a body that
//! rapier moves once per frame let a 10 kg box through, unless the bodies are co-integrated,
//! above); gravity off, a ball thrown into a free
//! cloth of 0.05 kg per vertex transiently raises the total energy (12.5 J to 76.5 J implicit,
//! 98 J PBD: springs left stretched by the unconverged solve). A PBD cloth's clamps bound
//! their impulses on a body by what stops its approach and carries its weight
//! ([`ClothParameters::pbd_balanced`](crate::cloth::ClothParameters::pbd_balanced)); without
//! the bound a ball rolling across a PBD trampoline was thrown off at 81 m/s.
//!
//! # Effects against effects
//!
//! Effects meet each other through the surfaces they publish ([`Effect::surface`](crate::Effect::surface):
//! cloth, FEM bodies' boundaries, shape-matching bodies' particles), never through each other's
//! types. When two published surfaces' bounding boxes, grown by how far their vertices can go
//! in the frame, overlap (or a cloth asks for self-collision), the pipeline cuts stage 3 into
//! slices: at least as many as the most substeps of those effects, more when vertices move
//! farther than half their contact distance per slice (up to
//! [`SurfaceContactParameters::max_slices`]). Each effect advances the substeps of a slice
//! ([`Effect::after_rigid_slice`](crate::Effect::after_rigid_slice); a cloth of fewer substeps
//! takes one per slice), then [`resolve_surface_contacts`] resolves vertex–triangle contacts
//! between them with equal and opposite impulses, in a fixed order, so a stack of soft bodies is
//! held within the frame and runs are bitwise the same for any thread count. A scene whose
//! surfaces stay apart pays one pass over their vertices per frame (the bounding boxes); an
//! effect that publishes nothing pays nothing.

mod mass_split;
mod particles;
pub(crate) mod rigid;
pub(crate) mod shadow;
mod surface_grid;
mod surfaces;

pub(crate) use mass_split::MassSplit;
#[cfg(feature = "cloth")]
pub(crate) use surface_grid::closest_on_triangle;

pub use particles::{
    particle_candidates, resolve_particle_contacts, resolve_particle_contacts_at,
    resolve_particle_contacts_swept, ContactParameters, ContactStats,
};
pub use surfaces::{
    resolve_surface_contacts, SurfaceContactParameters, SurfaceContactStats, SurfaceMut,
};
