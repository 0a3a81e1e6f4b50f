//! FEM hard cases: rapier boxes on soft and stiff FEM blocks at several mass ratios, at dt 1/60
//! with default [`FemParameters`] (only the material's `E` and `nu` and the masses set).

use pliant::fem::{FemBody, FemParameters, Material, TetMesh};
use pliant::prelude::*;

/// The block: 0.8 x 0.4 x 0.8 m, 8 x 4 x 8 cells, 256 kg (1000 kg/m³), on a fixed floor.
const HALF: Vector = Vector::new(0.4, 0.2, 0.4);
const BLOCK_MASS: Real = 256.0;
/// A gap between the box bottom and the block top under it above this (the contact thickness
/// plus 5 mm) after first contact counts as lifting off (m).
const LIFT_OFF: Real = 0.015;

fn floor(world: &mut World) {
    world.physics.insert(
        RigidBodyBuilder::fixed().translation(Vector::new(0.0, -0.5, 0.0)),
        ColliderBuilder::cuboid(20.0, 0.5, 20.0),
    );
}

fn params(e: Real) -> FemParameters {
    FemParameters {
        material: Material::from_young_poisson(e, 0.4).unwrap(),
        ..FemParameters::default()
    }
}

/// A world with the floor and a block of `params` resting on it (bottom at the floor's
/// contact thickness).
fn block_world(params: FemParameters, half: Vector, cells: [u32; 3]) -> (World, EffectHandle<FemBody>) {
    let mut world = World::new();
    floor(&mut world);
    let mesh = TetMesh::cuboid(half, cells)
        .unwrap()
        .translated(Vector::new(0.0, half.y + params.contact.thickness, 0.0));
    let h = world.effects.insert(
        FemBody::builder(mesh)
            .density(BLOCK_MASS / (8.0 * half.x * half.y * half.z))
            .parameters(params)
            .build()
            .unwrap(),
    );
    (world, h)
}

/// Highest block vertex within `r` of `(x, z)`.
fn top_near(b: &FemBody, x: Real, z: Real, r: Real) -> Real {
    b.positions()
        .iter()
        .filter(|p| (p.x - x).abs() < r && (p.z - z).abs() < r)
        .map(|p| p.y)
        .fold(Real::MIN, Real::max)
}

/// What a box-on-block run measured.
struct BoxRun {
    /// Box centre heights, one per frame.
    heights: Vec<Real>,
    /// Largest gap between the box bottom and the block top under it after first contact (m).
    max_gap: Real,
    /// Deepest the box bottom went below the undeformed block top (m).
    sink: Real,
    /// Box bottom minus the block top under it at the end (m).
    final_gap: Real,
    /// Largest horizontal distance of the box centre from the block's axis (m).
    max_offset: Real,
    /// Box tilt at the end (rad).
    tilt: Real,
    /// Peak-to-peak box height over the last second (m).
    jitter: Real,
    /// Box speed at the end (m/s).
    speed: Real,
    healthy: bool,
}

impl BoxRun {
    fn print(&self, name: &str) {
        println!("{}", self.summary(name));
    }

    fn summary(&self, name: &str) -> String {
        format!(
            "{name}: jitter {:.2} mm, max gap {:.1} mm, sink {:.1} mm, final gap {:.1} mm, \
             offset {:.1} mm, tilt {:.3} rad, speed {:.4} m/s, healthy {}",
            1e3 * self.jitter,
            1e3 * self.max_gap,
            1e3 * self.sink,
            1e3 * self.final_gap,
            1e3 * self.max_offset,
            self.tilt,
            self.speed,
            self.healthy
        )
    }

    /// Stays on top, never lifts off, jitter below 2 mm over the last second.
    fn assert_rests(&self, name: &str) {
        let s = self.summary(name);
        assert!(self.healthy, "block stopped: {s}");
        assert!(self.max_offset < 0.3, "box left the block: {s}");
        assert!(self.tilt < 0.2, "box tipped: {s}");
        assert!(self.max_gap < LIFT_OFF, "box lifted off: {s}");
        assert!(self.final_gap > -0.02, "box sank in: {s}");
        assert!(self.jitter < 0.002, "jitter: {s}");
    }
}

/// A `size` box of `mass` kg dropped from `drop` m above the block top, `frames` frames.
fn box_on_block(
    world: &mut World,
    h: EffectHandle<FemBody>,
    size: Real,
    mass: Real,
    drop: Real,
    frames: usize,
) -> BoxRun {
    let top0 = top_near(&world.effects[h], 0.0, 0.0, 10.0);
    let half = size / 2.0;
    let density = mass / (size * size * size);
    let (bh, _) = world.physics.insert(
        RigidBodyBuilder::dynamic().translation(Vector::new(0.0, top0 + half + drop, 0.0)),
        ColliderBuilder::cuboid(half, half, half).density(density),
    );
    let mut run = BoxRun {
        heights: Vec::new(),
        max_gap: 0.0,
        sink: 0.0,
        final_gap: 0.0,
        max_offset: 0.0,
        tilt: 0.0,
        jitter: 0.0,
        speed: 0.0,
        healthy: true,
    };
    let mut touched = false;
    for _ in 0..frames {
        world.step();
        let rb = &world.physics.bodies[bh];
        let c = rb.translation();
        let b = &world.effects[h];
        let bottom = c.y - half;
        let top = top_near(b, c.x, c.z, 0.8 * half);
        let gap = bottom - top;
        if gap < 0.005 {
            touched = true;
        }
        if touched {
            run.max_gap = run.max_gap.max(gap);
        }
        run.sink = run.sink.max(top0 - bottom);
        run.max_offset = run.max_offset.max(Vector::new(c.x, 0.0, c.z).length());
        run.heights.push(c.y);
        run.final_gap = gap;
        run.healthy &= b.health().is_active();
    }
    let rb = &world.physics.bodies[bh];
    run.tilt = (rb.rotation() * Vector::Y).angle_between(Vector::Y);
    run.speed = rb.linvel().length();
    let last = &run.heights[run.heights.len().saturating_sub(60)..];
    let (lo, hi) = last
        .iter()
        .fold((Real::MAX, Real::MIN), |(a, b), &y| (a.min(y), b.max(y)));
    run.jitter = hi - lo;
    run
}

fn ratio_case(e: Real, ratio: Real) -> BoxRun {
    let (mut world, h) = block_world(params(e), HALF, [8, 4, 8]);
    let run = box_on_block(&mut world, h, 0.5, ratio * BLOCK_MASS, 0.01, 300);
    run.print(&format!("E {e:.0} Pa, box : block {ratio} : 1"));
    run
}

#[test]
fn box_on_block_500k_10_to_1() {
    ratio_case(5.0e5, 10.0).assert_rests("500 kPa 10 : 1");
}

#[test]
fn box_on_block_500k_1_to_1() {
    ratio_case(5.0e5, 1.0).assert_rests("500 kPa 1 : 1");
}

#[test]
fn box_on_block_500k_01_to_1() {
    ratio_case(5.0e5, 0.1).assert_rests("500 kPa 0.1 : 1");
}

#[test]
fn box_on_block_50k_10_to_1() {
    ratio_case(5.0e4, 10.0).assert_rests("50 kPa 10 : 1");
}

#[test]
fn box_on_block_50k_1_to_1() {
    ratio_case(5.0e4, 1.0).assert_rests("50 kPa 1 : 1");
}

#[test]
fn box_on_block_50k_01_to_1() {
    ratio_case(5.0e4, 0.1).assert_rests("50 kPa 0.1 : 1");
}

#[test]
#[ignore]
fn debug_box() {
    let e: Real = std::env::var("E").map_or(5.0e5, |v| v.parse().unwrap());
    let ratio: Real = std::env::var("RATIO").map_or(1.0, |v| v.parse().unwrap());
    let mut p = params(e);
    if let Ok(a) = std::env::var("AUTO") {
        p.auto_substeps = Some(a.parse().unwrap());
    }
    if let Ok(a) = std::env::var("DAMP") {
        p.damping = a.parse().unwrap();
    }
    let (mut world, h) = block_world(p, HALF, [8, 4, 8]);
    let top0 = top_near(&world.effects[h], 0.0, 0.0, 10.0);
    let (bh, _) = world.physics.insert(
        RigidBodyBuilder::dynamic().translation(Vector::new(0.0, top0 + 0.25 + 0.01, 0.0)),
        ColliderBuilder::cuboid(0.25, 0.25, 0.25).density(ratio * 256.0 / 0.125),
    );
    println!("substeps {}", world.effects[h].substeps(1.0 / 60.0));
    for f in 0..120 {
        world.step();
        let rb = &world.physics.bodies[bh];
        let b = &world.effects[h];
        let top = top_near(b, 0.0, 0.0, 0.2);
        let mid = b.positions().iter().filter(|p| p.x.abs() < 0.01 && p.z.abs() < 0.01).map(|p| p.y).fold(Real::MIN, Real::max);
        println!(
            "{f} y {:.4} vy {:.4} top {:.4} mid {:.4} gap {:.4} contacts {} {} J {:.3} inv {} n {}",
            rb.translation().y,
            rb.linvel().y,
            top,
            mid,
            rb.translation().y - 0.25 - top,
            b.report().contacts,
            b.report().surface_contacts,
            b.report().min_volume_ratio,
            b.report().inverted_tets,
            b.substeps(1.0 / 60.0)
        );
        if (10..16).contains(&f) {
            let x = b.positions();
            let mut worst = (Real::MAX, Vector::ZERO);
            for (t, r) in b.tets().iter().zip(b.tet_rest()) {
                let p = t.map(|i| x[i as usize]);
                let v = (p[1] - p[0]).cross(p[2] - p[0]).dot(p[3] - p[0]) / 6.0;
                let j = v / r.volume;
                if j < worst.0 {
                    worst = (j, (p[0] + p[1] + p[2] + p[3]) / 4.0);
                }
            }
            println!("   worst J {:.3} at {:?}", worst.0, worst.1);
        }
        if !b.health().is_active() {
            println!("{:?}", b.health());
            break;
        }
    }
}
