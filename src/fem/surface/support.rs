//! Support before rapier's step (co-integrated contacts with [`SurfaceCoupling::support`]):
//! in stage 1 each supported body gets the mean force and torque the contacts gave it, and
//! every substep its shadow gives that support's share back (the shared machinery is
//! [`crate::coupling::shadow`]).

use super::{SurfaceContacts, SurfaceCoupling};
use crate::math::Real;
use crate::world::StepContext;

impl SurfaceContacts {
    /// Stage 1 (co-integrated): pushes on each dynamic body the mean force and torque the
    /// contacts gave it over the last frame, so rapier's step (its contacts between that body
    /// and the bodies resting on it) sees the support in the same step.
    pub(crate) fn push_support(&mut self, ctx: &mut StepContext<'_>, params: &SurfaceCoupling) {
        let on = params.enabled && params.co_integrate && params.support;
        self.shadows.push_support(ctx, on);
    }

    /// Drops the supports (the body is asleep): the next awake frame starts without one.
    pub(crate) fn forget_support(&mut self) {
        self.shadows.forget_support();
    }

    /// Starts a frame of substeps of `dt` (s): no body has moved off rapier's path yet; each
    /// body supported in stage 1 gets its shadow, with the support's share per substep.
    pub(crate) fn begin_frame(&mut self, ctx: &StepContext<'_>, dt: Real) {
        self.shadows.begin_frame(ctx, dt);
    }

    /// Starts a substep of `dt` (s), co-integrated: the shadows move on with the velocity the
    /// earlier substeps gave them, and give back the support's share of this substep.
    pub(crate) fn begin_substep(&mut self, dt: Real) {
        self.shadows.begin_substep(dt);
    }

    /// Ends a frame: queues the impulse each co-integrated body received over the frame's
    /// substeps and the displacement it has beyond rapier's path.
    pub(crate) fn end_frame(&mut self, ctx: &mut StepContext<'_>) {
        self.shadows.end_frame(ctx);
    }
}
