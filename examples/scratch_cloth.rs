use pliant::cloth::*;
use pliant::prelude::*;
fn main() {
    let mut world = World::new();
    world
        .physics
        .insert(RigidBodyBuilder::fixed(), ColliderBuilder::ball(0.5));
    let n = 64;
    let s = 2.0 / 63.0;
    let m = 1.0 / 4096.0;
    let mut c = ClothBuilder::grid(
        Vector::new(-1.0, 1.0, -1.0),
        Vector::new(s, 0.0, 0.0),
        Vector::new(0.0, 0.0, s),
        n,
        n,
    )
    .mass_per_vertex(m)
    .build()
    .unwrap();
    c.params.stiffness = 200.0;
    c.params.contact.thickness = 0.01;
    let h = world.effects.insert(c);
    let mut total = 0.0;
    for _ in 0..300 {
        world.step();
        total += world.effects[h].report().time.as_secs_f64();
    }
    println!("{:.3} ms/step cloth", total / 300.0 * 1e3);
}
