//! What the contact pass between effects costs (issue 12): a 64 x 64 cloth (1.5 m square)
//! released vertically onto a floor, stepped in three worlds side by side (interleaved) in one
//! process. Rows, each the median over the frames of a per-frame ratio:
//!
//! - *no self-collision*: the stage-3 time of the pipeline over the cloth's own time in it
//!   (the surface pass must add nothing: target at most 1.02);
//! - *self-collision, pass only*: the time of the cloth's self-collision pass (inside its own
//!   step, [`ClothReport::self_collision`](pliant::cloth::ClothReport)) over the rest of the
//!   same cloth's step, in the same frame (target at most 1.0);
//! - *self-collision, whole*: the self-colliding cloth's stage 3 (its own substeps, one per
//!   slice, and the passes) over the plain cloth's stage 3;
//! - *two FEM cubes apart*: stage 3 over the two bodies' own time when their surfaces are far
//!   apart (the pass runs, finds nothing: target at most 1.02).
//!
//! Run: `cargo bench --bench effects_meet`.

use std::time::Duration;

use pliant::cloth::{Cloth, ClothBuilder, ClothParameters};
use pliant::fem::{FemBody, TetMesh};
use pliant::prelude::*;

fn floor(w: &mut World) {
    w.physics.insert(
        RigidBodyBuilder::fixed(),
        ColliderBuilder::cuboid(5.0, 0.5, 5.0).translation(Vector::new(0.0, -0.5, 0.0)),
    );
}

fn cloth_world(self_collision: Option<Real>) -> (World, EffectHandle<Cloth>) {
    let mut w = World::new();
    floor(&mut w);
    let n = 64;
    let s = 1.5 / (n - 1) as Real;
    let mut cloth = ClothBuilder::grid(
        Vector::new(-0.75, 0.05, 0.0),
        Vector::new(s, 0.0, 0.0),
        Vector::new(0.0, s, 0.0),
        n,
        n,
    )
    .total_mass(0.4)
    .parameters(ClothParameters {
        self_collision,
        ..ClothParameters::default()
    })
    .build()
    .unwrap();
    let x: Vec<Vector> = cloth.positions().to_vec();
    for (v, p) in cloth.velocities_mut().iter_mut().zip(&x) {
        v.z = 0.4 * (p.y * 12.0).sin() + 0.2 * (p.x * 7.0).cos();
    }
    let h = w.effects.insert(cloth);
    (w, h)
}

fn fem_world() -> World {
    let mut w = World::new();
    floor(&mut w);
    for x in [-1.0, 1.0] {
        let mesh = TetMesh::cuboid(Vector::splat(0.2), [4, 4, 4])
            .unwrap()
            .translated(Vector::new(x, 0.21, 0.0));
        w.effects
            .insert(FemBody::builder(mesh).density(300.0).build().unwrap());
    }
    w
}

fn own(w: &World) -> Duration {
    w.timings().effects.iter().map(|e| e.after_rigid).sum()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn main() {
    let (frames, warmup) = (60, 10);
    let (mut plain, _) = cloth_world(None);
    let (mut selfc, cloth_h) = cloth_world(Some(0.008));
    let mut fem = fem_world();
    let (mut r_plain, mut r_self, mut r_fem) = (Vec::new(), Vec::new(), Vec::new());
    let (mut t_plain, mut t_pass, mut r_whole) = (Vec::new(), Vec::new(), Vec::new());
    for f in 0..frames + warmup {
        plain.step();
        selfc.step();
        fem.step();
        if f < warmup {
            continue;
        }
        let cloth = own(&plain).as_secs_f64();
        r_plain.push(plain.timings().after_rigid.as_secs_f64() / cloth);
        let report = *selfc.effects[cloth_h].report();
        let pass = report.self_collision.time.as_secs_f64();
        r_self.push(pass / (report.time.as_secs_f64() - pass));
        r_whole.push(
            selfc.timings().after_rigid.as_secs_f64() / plain.timings().after_rigid.as_secs_f64(),
        );
        t_plain.push(cloth * 1e3);
        t_pass.push(pass * 1e3);
        r_fem.push(fem.timings().after_rigid.as_secs_f64() / own(&fem).as_secs_f64());
    }
    println!("effects_meet: medians over {frames} frames");
    println!(
        "  64 x 64 cloth, no self-collision: stage 3 / cloth's own step   {:.3}  (cloth {:.2} ms)",
        median(r_plain),
        median(t_plain)
    );
    println!(
        "  64 x 64 cloth, self-collision: its pass / the rest of its step  {:.3}  (pass {:.2} ms)",
        median(r_self),
        median(t_pass)
    );
    println!(
        "  64 x 64 cloth, self-collision: whole stage 3 / plain cloth's    {:.3}",
        median(r_whole)
    );
    println!(
        "  two FEM cubes apart: stage 3 / the bodies' own steps           {:.3}",
        median(r_fem)
    );
}
