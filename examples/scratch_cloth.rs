use pliant::cloth::*;
use pliant::prelude::*;
fn main() {
    let mut w = World::new();
    w.physics.gravity = Vector::new(0.0, -9.8, 0.0);
    w.physics.integration_parameters.dt = 1.0 / 30.0;
    let h = w
        .effects
        .insert(ClothBuilder::classic(0.0).build().unwrap());
    for _ in 0..15 {
        w.step();
    }
    println!("implicit strain {:?}", w.effects[h].edge_strain());
    let snap = w.effects.remove(h).unwrap();
    for its in [32, 128, 512, 2000, 8000, 32000] {
        for alpha in [0.2, 0.0001] {
            let mut c = snap.clone();
            c.params.solver = ClothSolver::Pbd {
                iterations: its,
                alpha,
                strain_limits: StrainLimits::default(),
            };
            let mut w = World::new();
            w.physics.gravity = Vector::new(0.0, -9.8, 0.0);
            w.physics.integration_parameters.dt = 1.0 / 30.0;
            let h = w.effects.insert(c);
            w.step();
            println!(
                "pbd {its} a{alpha} strain {:?} corr {:.2e}",
                w.effects[h].edge_strain(),
                w.effects[h].report().pbd_correction
            );
        }
    }
}
