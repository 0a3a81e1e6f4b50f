//! A plain rapier scene with its own `PhysicsPipeline::step` loop (a ramp, a stack of boxes, a
//! ball rolling down the ramp, a pit), to which pliant adds a cloth banner pinned to two posts, a
//! jelly block and a small pool in a few clearly marked lines. The ball rolls down the ramp,
//! flies off its end through the banner, lands on the jelly, rolls off into the pool and floats.
//!
//! ```text
//! cargo run --release --example rapier_game -- [--seconds 7] [--out out/rapier_game]
//! ```
//!
//! Everything outside the `pliant` blocks is ordinary rapier code, as in a game that owns its
//! loop: pliant's `EffectSet::step` takes the place of the game's `PhysicsPipeline::step` call,
//! with the same arguments.

use std::path::PathBuf;

use rapier3d::prelude::*;

#[path = "common/mod.rs"]
mod common;

// ---- pliant (1/3): the crate ---------------------------------------------------------------
use pliant::cloth::{ClothBuilder, ClothParameters};
use pliant::export::{Camera, Frame, PreviewSettings, SceneRecorder, SceneRecorderOptions};
use pliant::fem::{FemBody, FemParameters, Material, TetMesh};
use pliant::water::ShallowWater;
use pliant::EffectSet;
// ---------------------------------------------------------------------------------------------

/// A rapier world as a game keeps it: its own sets and pipeline.
struct Game {
    gravity: Vector,
    params: IntegrationParameters,
    pipeline: PhysicsPipeline,
    islands: IslandManager,
    broad_phase: BroadPhaseBvh,
    narrow_phase: NarrowPhase,
    bodies: RigidBodySet,
    colliders: ColliderSet,
    impulse_joints: ImpulseJointSet,
    multibody_joints: MultibodyJointSet,
    soft_bodies: SoftBodySet,
    ccd: CCDSolver,
}

impl Game {
    fn new() -> Self {
        Self {
            gravity: Vector::new(0.0, -9.81, 0.0),
            params: IntegrationParameters::default(),
            pipeline: PhysicsPipeline::new(),
            islands: IslandManager::new(),
            broad_phase: BroadPhaseBvh::new(),
            narrow_phase: NarrowPhase::new(),
            bodies: RigidBodySet::new(),
            colliders: ColliderSet::new(),
            impulse_joints: ImpulseJointSet::new(),
            multibody_joints: MultibodyJointSet::new(),
            soft_bodies: SoftBodySet::new(),
            ccd: CCDSolver::new(),
        }
    }

    fn fixed(&mut self, pose: Pose, collider: ColliderBuilder) {
        let h = self.bodies.insert(RigidBodyBuilder::fixed().pose(pose));
        self.colliders
            .insert_with_parent(collider, h, &mut self.bodies);
    }

    // ---- pliant (3/3): one call in place of rapier's `self.pipeline.step(..)` ----------------
    fn step(&mut self, effects: &mut EffectSet) -> Result<(), pliant::PliantError> {
        effects.step(
            &mut self.pipeline,
            self.gravity,
            &self.params,
            &mut self.islands,
            &mut self.broad_phase,
            &mut self.narrow_phase,
            &mut self.bodies,
            &mut self.colliders,
            &mut self.impulse_joints,
            &mut self.multibody_joints,
            &mut self.soft_bodies,
            &mut self.ccd,
            &(),
            &(),
        )
    }
    // -----------------------------------------------------------------------------------------
}

/// The ramp's top and bottom ends (centre line of its top face).
const RAMP_TOP: Vector = Vector::new(-9.0, 3.0, 0.0);
const RAMP_END: Vector = Vector::new(-5.5, 1.4, 0.0);
const BALL_RADIUS: Real = 0.3;
/// The ground ends here; beyond it is the pit with the pool.
const PIT_X: Real = -1.0;

const HELP: &str = "\
rapier_game: a plain rapier loop with a pliant banner, jelly and pool

USAGE: cargo run --release --example rapier_game -- [OPTIONS]

OPTIONS:
  --seconds S   simulated time (default 7)
  --out DIR     output folder (default out/rapier_game)
  -h, --help    this text
";

fn main() {
    let mut cli = common::Cli::new(HELP);
    let seconds = cli.seconds(7.0);
    let out = cli.out("rapier_game");
    cli.finish();
    common::run(|| run(seconds, out));
}

fn run(seconds: Real, out: PathBuf) -> Result<(), pliant::PliantError> {
    let mut game = Game::new();

    // The ground, up to the pit's edge at x = PIT_X.
    game.fixed(
        Pose::from_translation(Vector::new(PIT_X - 6.0, -0.5, 0.0)),
        ColliderBuilder::cuboid(6.0, 0.5, 4.0).friction(0.8),
    );
    // The pit: floor 1 m down, walls on the three other sides.
    let (pit_len, pit_half_z) = (4.0, 2.0);
    let pit_cx = PIT_X + pit_len / 2.0;
    game.fixed(
        Pose::from_translation(Vector::new(pit_cx, -1.1, 0.0)),
        ColliderBuilder::cuboid(pit_len / 2.0 + 0.1, 0.1, pit_half_z + 0.1),
    );
    game.fixed(
        Pose::from_translation(Vector::new(PIT_X + pit_len + 0.1, -0.5, 0.0)),
        ColliderBuilder::cuboid(0.1, 0.5, pit_half_z + 0.2),
    );
    for z in [-1.0, 1.0] {
        game.fixed(
            Pose::from_translation(Vector::new(pit_cx, -0.5, z * (pit_half_z + 0.1))),
            ColliderBuilder::cuboid(pit_len / 2.0 + 0.2, 0.5, 0.1),
        );
    }
    // The ramp.
    let along = RAMP_END - RAMP_TOP;
    let angle = along.y.atan2(along.x);
    let ramp_pose = Pose::from_parts(
        (RAMP_TOP + RAMP_END) * 0.5 - Vector::new(-angle.sin(), angle.cos(), 0.0) * 0.1,
        Rotation::from_axis_angle(Vector::Z, angle),
    );
    game.fixed(
        ramp_pose,
        ColliderBuilder::cuboid(along.length() / 2.0, 0.1, 0.7).friction(0.9),
    );
    // A stack of boxes beside the ramp.
    for (row, n) in [(0, 3), (1, 2), (2, 1)] {
        for i in 0..n {
            let x = -7.0 + (i as Real - (n - 1) as Real / 2.0) * 0.42;
            let y = 0.2 + row as Real * 0.4;
            let h = game
                .bodies
                .insert(RigidBodyBuilder::dynamic().translation(Vector::new(x, y, 2.0)));
            game.colliders.insert_with_parent(
                ColliderBuilder::cuboid(0.2, 0.2, 0.2).density(300.0),
                h,
                &mut game.bodies,
            );
        }
    }
    // The ball at the top of the ramp: light enough to float.
    let ball = game.bodies.insert(
        RigidBodyBuilder::dynamic()
            .translation(RAMP_TOP + Vector::new(0.3, BALL_RADIUS + 0.15, 0.0))
            .ccd_enabled(true),
    );
    game.colliders.insert_with_parent(
        ColliderBuilder::ball(BALL_RADIUS)
            .density(450.0)
            .friction(0.8)
            .restitution(0.2),
        ball,
        &mut game.bodies,
    );
    // Two posts for the banner, just past the ramp's end.
    let banner_x = -5.0;
    let post_top = 2.1;
    for z in [-0.9, 0.9] {
        game.fixed(
            Pose::from_translation(Vector::new(banner_x, post_top / 2.0, z)),
            ColliderBuilder::cylinder(post_top / 2.0, 0.05),
        );
    }

    // ---- pliant (2/3): the banner, the jelly and the pool ------------------------------------
    let mut effects = EffectSet::new();
    // A 1.7 x 1.2 m banner hanging from the two posts' tops, pinned at its top corners.
    let (nu, nv) = (18u32, 13u32);
    let (width, height) = (1.7, 1.2);
    let banner = ClothBuilder::grid(
        Vector::new(banner_x, post_top, -width / 2.0),
        Vector::new(0.0, 0.0, width / (nu - 1) as Real),
        Vector::new(0.0, -height / (nv - 1) as Real, 0.0),
        nu,
        nv,
    )
    .total_mass(0.6)
    .pin(0)
    .pin(nu - 1)
    .parameters(ClothParameters {
        stiffness: 600.0,
        ..ClothParameters::default()
    })
    .build()?;
    let banner = effects.insert(banner);
    let banner_rest_x: Vec<Real> = effects[banner].positions().iter().map(|p| p.x).collect();
    // A jelly block where the ball lands, 1.4 x 0.6 x 1.2 m.
    let jelly = TetMesh::cuboid(Vector::new(0.7, 0.3, 0.6), [7, 3, 6])?
        .translated(Vector::new(-4.1, 0.31, 0.0));
    let mut fem = FemParameters {
        material: Material::from_young_poisson(3.0e4, 0.3)?,
        substeps: 10,
        ..FemParameters::default()
    };
    fem.damping = 3.0;
    // The staggered surface coupling of before: with co-integration on, the 51 kg ball rolling
    // over the jelly's edge at 2 m/s is kicked down and sideways (4 m/s in one frame) and ends
    // inside the jelly on the ground (not reproduced in an isolated ball-on-jelly scene).
    fem.surface.co_integrate = false;
    effects.insert(
        FemBody::builder(jelly)
            .density(250.0)
            .parameters(fem)
            .build()?,
    );
    // The pool filling the pit: 40 x 40 columns of 0.1 m, water 0.8 m deep.
    let pool = ShallowWater::builder(40, 40, pit_len / 40.0)
        .origin(Vector::new(PIT_X, -1.0, -pit_half_z))
        .rest_depth(0.8)
        .build()?;
    effects.insert(pool);
    // -----------------------------------------------------------------------------------------

    let options = SceneRecorderOptions {
        preview: PreviewSettings {
            width: 800,
            height: 500,
            supersampling: 2,
            camera: Camera::fit_from(
                Vector::new(-9.0, -0.3, -1.2),
                Vector::new(2.6, 2.4, 2.2),
                Vector::new(0.3, 0.5, 1.0),
                36.0,
                1.6,
            ),
            grid_y: 0.005,
            ..Default::default()
        },
        fit_camera: false,
        preview_stride: 3,
        ..Default::default()
    };
    let mut recorder = SceneRecorder::new(&out, options)?;
    let frames = (seconds / game.params.dt).round() as usize;
    let mut events = Vec::new();
    let mut stage = 0;
    // How hard the ball hits the banner: the most cloth contacts in a frame, the farthest any
    // banner vertex is pushed along the ball's flight (+x) and the ball's forward speed before and after.
    let mut banner_contacts = 0usize;
    let mut banner_push: Real = 0.0;
    let mut speed_at_banner: (Real, Real) = (0.0, 0.0);
    for f in 0..frames {
        game.step(&mut effects)?;
        let t = (f + 1) as Real * game.params.dt;
        recorder.capture(&Frame::of_sets(&effects, &game.bodies, &game.colliders, t))?;
        let p = game.bodies[ball].translation();
        let v = game.bodies[ball].linvel();
        if stage <= 1 {
            let cloth = &effects[banner];
            banner_contacts = banner_contacts.max(cloth.report().contacts);
            for (q, x0) in cloth.positions().iter().zip(&banner_rest_x) {
                banner_push = banner_push.max(q.x - x0);
            }
        }
        if stage == 0 {
            speed_at_banner.0 = v.x;
        } else if stage == 1 && p.x < banner_x + 0.5 {
            speed_at_banner.1 = v.x;
        }
        let milestone = match stage {
            0 if p.x > banner_x - BALL_RADIUS => Some("passes the banner"),
            1 if p.x > -4.8 && p.y < 0.6 + BALL_RADIUS + 0.1 && v.y <= 0.0 => {
                Some("lands on the jelly")
            }
            2 if p.x > PIT_X + BALL_RADIUS && p.y < 0.0 => Some("falls into the pool"),
            _ => None,
        };
        if let Some(what) = milestone {
            events.push(format!(
                "{t:5.2} s  ball {what} at ({:.2}, {:.2}, {:.2})",
                p.x, p.y, p.z
            ));
            stage += 1;
        }
    }
    let outputs = recorder.finish("rapier_game")?;
    println!(
        "rapier_game: {frames} frames of {:.4} s, rapier's own loop, its step call replaced by pliant's",
        game.params.dt
    );
    for e in &events {
        println!("  {e}");
    }
    println!(
        "  the banner: up to {banner_contacts} vertices in contact (ball and posts), pushed up to {:.2} m; \
         ball forward speed {:.2} m/s before it, {:.2} m/s 0.5 m past it",
        banner_push, speed_at_banner.0, speed_at_banner.1
    );
    let p = game.bodies[ball].translation();
    let v = game.bodies[ball].linvel();
    println!(
        "  at the end the ball is at ({:.2}, {:.2}, {:.2}) moving {:.3} m/s (the pool's still surface is y = -0.20)",
        p.x, p.y, p.z, v.length()
    );
    for (_, name, d) in effects.diagnostics() {
        println!("  {name}: {:?}, {} contacts", d.health, d.contacts);
    }
    println!("{outputs}");
    Ok(())
}
