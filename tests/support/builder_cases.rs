//! Builders fed arbitrary parameters: a decoder that turns a stream of bytes into one builder
//! call (which builder, every parameter it takes), shared by the deterministic test
//! `tests/fuzz_builders.rs` (bytes from a seeded generator) and the cargo-fuzz target
//! `fuzz/fuzz_targets/builders.rs` (bytes from libFuzzer through `arbitrary::Unstructured`).
//!
//! Values are drawn mostly from lists of the ones that break things (0, -1, NaN, infinities,
//! `f32::MAX`, subnormals, 1e-6, 1e19, `u32::MAX`, each cap and one past it), the rest raw.
//! Sizes past the caps are drawn, but not the largest sizes the caps accept: a 4-million-vertex
//! cloth is legal and slow, and would only measure the machine. A case that builds is stepped
//! for two frames over a ground with a dynamic box on it when its counts are small (all at
//! most 16); what the effect pushed on the box must leave it finite.

#![allow(dead_code)]

use pliant::cloth::{
    Chebyshev, ClothBuilder, ClothParameters, ClothSolver, DiagonalHessian, SpectralRadius,
    StrainLimits, TriangleContacts,
};
use pliant::coupling::ContactParameters;
use pliant::fem::{FemBody, FemParameters, Material, Model, Smoothing, TetMesh};
use pliant::math::Matrix;
use pliant::mesh::{Mass, TriMesh};
use pliant::prelude::*;
use pliant::rigid::{
    ImpulseBody, ImpulseParameters, MassModel, ShapeMatchBody, ShapeMatchParameters,
};
use pliant::validate::{MAX_FOOTPRINT_SAMPLES, MAX_ITERATIONS, MAX_SUBSTEPS, MAX_WAVE_STEPS};
use pliant::water::{
    CgParameters, ShallowWater, ShallowWaterParameters, WaterDrag, WaveCoefficients,
};
use pliant::PliantError;

/// Where the bytes come from.
pub trait Source {
    /// The next byte (0 once the source is exhausted).
    fn byte(&mut self) -> u8;
}

/// The builders a case can call.
pub const KINDS: [&str; 8] = [
    "TriMesh::grid",
    "ImpulseBody",
    "ShapeMatchBody",
    "FemBody",
    "Cloth",
    "ShallowWater",
    "TetMesh::from_closed_surface",
    "TetMesh::cuboid",
];

/// What one case did.
pub struct Outcome {
    /// Which builder ([`KINDS`]).
    pub kind: &'static str,
    /// Its result.
    pub result: Result<(), PliantError>,
    /// Whether it built and was stepped.
    pub stepped: bool,
}

/// Reads values from a [`Source`], remembering whether any count or size was large.
pub struct Input<S: Source> {
    src: S,
    /// Out of 256, how often a value is drawn from the breaking ones (per case: 0, 8, 32 or
    /// 128), so that some cases are all valid and build, and others break one or many things.
    bad: u8,
    /// A count or size above 16 was drawn: the case is built but not stepped.
    pub heavy: bool,
}

const REALS: [Real; 20] = [
    0.0,
    -1.0,
    1.0e-6,
    1.0e19,
    1.0e30,
    Real::MAX,
    -Real::MAX,
    Real::MIN_POSITIVE,
    1.0e-45,
    Real::NAN,
    Real::INFINITY,
    Real::NEG_INFINITY,
    1.5,
    -0.0,
    3.0e38,
    1.0,
    2.0,
    1000.0,
    0.999,
    0.001,
];

impl<S: Source> Input<S> {
    /// A decoder over `src` (its first byte sets how often values break).
    pub fn new(mut src: S) -> Self {
        let bad = [0, 8, 32, 128][src.byte() as usize % 4];
        Self {
            src,
            bad,
            heavy: false,
        }
    }

    fn byte(&mut self) -> u8 {
        self.src.byte()
    }

    fn broken(&mut self) -> bool {
        self.byte() < self.bad
    }

    fn u32_raw(&mut self) -> u32 {
        u32::from_le_bytes([self.byte(), self.byte(), self.byte(), self.byte()])
    }

    /// One of `list`.
    pub fn pick<T: Copy>(&mut self, list: &[T]) -> T {
        list[self.byte() as usize % list.len()]
    }

    /// A coin.
    pub fn flag(&mut self) -> bool {
        self.byte() & 1 == 1
    }

    fn breaking_real(&mut self) -> Real {
        if self.flag() {
            self.pick(&REALS)
        } else {
            Real::from_bits(self.u32_raw())
        }
    }

    /// A positive real, `0.05..=12.8`, or a breaking one.
    pub fn real(&mut self) -> Real {
        if self.broken() {
            self.breaking_real()
        } else {
            (self.byte() as Real + 1.0) * 0.05
        }
    }

    /// One of the `good` values, or a breaking one.
    pub fn or_real(&mut self, good: &[Real]) -> Real {
        if self.broken() {
            self.breaking_real()
        } else {
            self.pick(good)
        }
    }

    /// A coefficient in `[0, 1]`, or a breaking one.
    pub fn unit(&mut self) -> Real {
        if self.broken() {
            self.breaking_real()
        } else {
            self.byte() as Real / 255.0
        }
    }

    /// A count, `1..=8`, or a breaking one: 0, the caps and one past them, `u32::MAX`, raw.
    pub fn count(&mut self) -> u32 {
        let n = if self.broken() {
            match self.byte() {
                0..=199 => self.pick(&[
                    0,
                    17,
                    65,
                    MAX_SUBSTEPS,
                    MAX_SUBSTEPS + 1,
                    MAX_ITERATIONS,
                    MAX_ITERATIONS + 1,
                    MAX_WAVE_STEPS + 1,
                    MAX_FOOTPRINT_SAMPLES + 1,
                    u32::MAX,
                ]),
                _ => self.u32_raw(),
            }
        } else {
            1 + self.byte() as u32 % 8
        };
        self.heavy |= n > 16;
        n
    }

    /// A grid size, `2..=8`, or a breaking one: 0, 1, 33, and sizes past every cap (never the
    /// largest accepted).
    pub fn size(&mut self) -> u32 {
        let n = if self.broken() {
            self.pick(&[0, 1, 33, 2049, 1 << 31, u32::MAX])
        } else {
            2 + self.byte() as u32 % 7
        };
        self.heavy |= n > 16;
        n
    }

    /// A small vector, or three breaking reals.
    pub fn vector(&mut self) -> Vector {
        if self.broken() {
            Vector::new(
                self.breaking_real(),
                self.breaking_real(),
                self.breaking_real(),
            )
        } else {
            let mut c = || (self.byte() as Real - 128.0) / 64.0;
            Vector::new(c(), c(), c())
        }
    }

    /// A pose a little above the ground, turned or not; or a broken one (a zero, scaled or raw
    /// quaternion, a breaking translation).
    pub fn pose(&mut self) -> Pose {
        if self.broken() {
            let q = match self.byte() % 3 {
                0 => Rotation::from_xyzw(0.0, 0.0, 0.0, 0.0),
                1 => Rotation::from_xyzw(3.0, 0.0, 0.0, 0.0),
                _ => Rotation::from_xyzw(
                    self.breaking_real(),
                    self.breaking_real(),
                    self.breaking_real(),
                    self.breaking_real(),
                ),
            };
            Pose::from_parts(self.vector(), q)
        } else {
            let angle = self.byte() as Real / 40.0;
            Pose::from_parts(
                Vector::new(0.0, 1.0, 0.0),
                Rotation::from_axis_angle(Vector::X, angle),
            )
        }
    }

    /// Restitution and friction.
    pub fn material(&mut self) -> ContactMaterial {
        ContactMaterial {
            restitution: self.unit(),
            friction: self.unit(),
            ..ContactMaterial::default()
        }
    }

    /// Contact parameters.
    pub fn contact(&mut self) -> ContactParameters {
        ContactParameters {
            material: self.material(),
            thickness: self.or_real(&[0.01, 0.0]),
            resting_speed: self.unit(),
        }
    }

    /// A vertex-mass specification.
    pub fn mass(&mut self) -> Mass {
        match self.byte() % 5 {
            0 => Mass::Density(self.or_real(&[1000.0, 300.0, 0.3])),
            1 => Mass::Total(self.real()),
            2 => Mass::PerVertex(self.real()),
            3 => {
                let n = self.pick(&[0usize, 1, 8, 9, 25, 27]);
                Mass::List((0..n).map(|_| self.real()).collect())
            }
            _ => Mass::PerVertex(1.0),
        }
    }

    /// A triangle mesh: a cube of some size, a grid, or an inside-out cube.
    pub fn tri_mesh(&mut self) -> Result<TriMesh, PliantError> {
        match self.byte() % 4 {
            0 => TriMesh::cuboid(Vector::splat(self.or_real(&[0.25, 0.05]))),
            1 => TriMesh::cuboid(Vector::splat(self.pick(&[0.5, 0.1, 1.0e-3, 1.0e-7]))),
            2 => {
                let (nu, nv) = (self.size(), self.size());
                TriMesh::grid(Vector::ZERO, Vector::X * 0.1, Vector::Z * 0.1, nu, nv)
            }
            _ => {
                let cube = TriMesh::cuboid(Vector::splat(0.5))?;
                let flipped = cube
                    .triangles()
                    .iter()
                    .map(|t| [t[0], t[2], t[1]])
                    .collect();
                TriMesh::new(cube.positions().to_vec(), flipped)
            }
        }
    }

    fn impulse(&mut self) -> ImpulseParameters {
        ImpulseParameters {
            material: self.material(),
            linear_damping: self.unit(),
            angular_damping: self.unit(),
            resting_speed: self.flag().then(|| self.unit()),
            contact_iterations: self.count(),
            substeps: self.count(),
            position_correction: self.unit(),
            penetration_slop: self.unit(),
            contact_margin: self.unit(),
            gravity_scale: self.or_real(&[1.0, 0.0]),
            ..ImpulseParameters::default()
        }
    }

    fn shape_match(&mut self) -> ShapeMatchParameters {
        ShapeMatchParameters {
            beta: self.unit(),
            stiffness: self.unit(),
            material: self.material(),
            linear_damping: self.unit(),
            resting_speed: self.flag().then(|| self.unit()),
            substeps: self.count(),
            contact_iterations: self.count(),
            penetration_slop: self.unit(),
            contact_margin: self.unit(),
            gravity_scale: self.unit(),
            ..ShapeMatchParameters::default()
        }
    }

    fn fem(&mut self) -> FemParameters {
        let mut p = FemParameters::default();
        let model = self.pick(&[
            Model::StVkGreen,
            Model::StVk,
            Model::NeoHookean,
            Model::Corotated,
        ]);
        let (lambda, mu) = (self.or_real(&[2.0e4, 1.0e5]), self.or_real(&[5.0e3, 2.0e4]));
        if let Ok(m) = Material::from_lame(lambda, mu) {
            p.material = m.with_model(model);
        }
        p.substeps = self.count();
        p.auto_substeps = self.flag().then(|| self.unit());
        p.max_substeps = self.count();
        p.damping = self.unit();
        p.air_drag = self.unit();
        p.rigid_frame = self.flag();
        p.smoothing = Smoothing {
            beta: self.unit(),
            interval: self.or_real(&[0.003, 0.01]),
        };
        p.contact = self.contact();
        p.surface.iterations = self.count();
        p.surface.push_out = self.unit();
        p.surface.max_push_speed = self.unit();
        p.gravity_scale = self.unit();
        p.instability_ratio = self.or_real(&[10.0, Real::INFINITY]);
        p
    }

    fn cloth(&mut self) -> ClothParameters {
        let rho = match self.byte() % 3 {
            0 => SpectralRadius::Fixed(self.unit()),
            1 => SpectralRadius::Adaptive {
                initial: self.unit(),
                max: self.unit(),
            },
            _ => SpectralRadius::Estimated {
                initial: self.unit(),
                max: self.unit(),
            },
        };
        let solver = if self.flag() {
            ClothSolver::Implicit {
                iterations: self.count(),
                chebyshev: self.flag().then(|| Chebyshev {
                    rho,
                    delay: self.count(),
                }),
                hessian: self.pick(&[DiagonalHessian::Classic, DiagonalHessian::Degree]),
            }
        } else {
            ClothSolver::Pbd {
                iterations: self.count(),
                alpha: self.unit(),
                strain_limits: StrainLimits {
                    compress: self.unit(),
                    stretch: self.unit(),
                },
            }
        };
        ClothParameters {
            solver,
            stiffness: self.or_real(&[8000.0, 100.0]),
            bending_stiffness: self.unit(),
            spring_damping: self.unit(),
            linear_damping: self.unit(),
            substeps: self.count(),
            contact: self.contact(),
            swept_contacts: self.flag(),
            triangle_contacts: self.pick(&[
                TriangleContacts::Off,
                TriangleContacts::Static,
                TriangleContacts::All,
            ]),
            sweep_reach: self.unit(),
            gravity_scale: self.unit(),
            ..ClothParameters::default()
        }
    }

    fn water(&mut self) -> ShallowWaterParameters {
        ShallowWaterParameters {
            wave_speed: self.or_real(&[3.0, 1.0e6]),
            damping: self.unit(),
            push_rate: self.or_real(&[30.0, 0.0]),
            courant: self.unit(),
            min_wave_steps: self.count(),
            per_step: self.flag().then(|| WaveCoefficients {
                rate: self.unit(),
                damping: self.unit(),
                gamma: self.unit(),
                wave_steps: self.count(),
            }),
            cg: CgParameters {
                tolerance: self.unit(),
                max_iterations: self.count(),
            },
            footprint_samples: self.count(),
            density: self.or_real(&[1000.0, 0.0]),
            drag: WaterDrag {
                vertical: self.unit(),
                horizontal: self.unit(),
            },
            ..ShallowWaterParameters::default()
        }
    }
}

/// A world with a ground and one dynamic box, for the cases that build.
fn world() -> (World, RigidBodyHandle) {
    let mut w = World::new();
    w.physics.insert(
        RigidBodyBuilder::fixed(),
        ColliderBuilder::cuboid(5.0, 0.5, 5.0).translation(Vector::new(0.0, -0.5, 0.0)),
    );
    let (b, _) = w.physics.insert(
        RigidBodyBuilder::dynamic().translation(Vector::new(0.0, 0.6, 0.0)),
        ColliderBuilder::cuboid(0.1, 0.1, 0.1),
    );
    (w, b)
}

/// Steps `effect` for two frames in [`world`] unless the case is heavy; panics if the box ends
/// non-finite.
fn step_one<E: pliant::world::Effect + 'static, S: Source>(input: &Input<S>, effect: E) -> bool {
    if input.heavy {
        return false;
    }
    let (mut w, b) = world();
    w.effects.insert(effect);
    for _ in 0..2 {
        w.step();
    }
    let body = &w.physics.bodies[b];
    assert!(
        body.translation().is_finite() && body.linvel().is_finite() && body.angvel().is_finite(),
        "the box turned non-finite: {:?} {:?}",
        body.translation(),
        body.linvel()
    );
    true
}

/// Decodes one builder call from `src`, runs it, steps what builds (when light), and says what
/// happened. Panics only on a finding (a panic inside pliant, a non-finite rapier body).
pub fn run<S: Source>(src: S) -> Outcome {
    let mut input = Input::new(src);
    let which = input.byte() as usize % KINDS.len();
    let kind = KINDS[which];
    let mut stepped = false;
    let result: Result<(), PliantError> = (|| {
        match which {
            0 => {
                let (o, du, dv) = (input.vector(), input.vector(), input.vector());
                let (nu, nv) = (input.size(), input.size());
                TriMesh::grid(o, du, dv, nu, nv).map(|_| ())
            }
            1 => {
                let mesh = input.tri_mesh()?;
                let mass = match input.byte() % 3 {
                    0 => MassModel::Solid {
                        density: input.or_real(&[1000.0, 300.0]),
                    },
                    1 => MassModel::Vertices {
                        total_mass: input.real(),
                    },
                    _ => MassModel::Explicit {
                        mass: input.real(),
                        center_of_mass: input.vector(),
                        inertia: Matrix::from_diagonal(input.vector()),
                    },
                };
                let body = ImpulseBody::builder(mesh)
                    .mass_model(mass)
                    .pose(input.pose())
                    .linvel(input.vector())
                    .angvel(input.vector())
                    .parameters(input.impulse())
                    .build()?;
                stepped = step_one(&input, body);
                Ok(())
            }
            2 => {
                let mesh = input.tri_mesh()?;
                let body = ShapeMatchBody::builder(mesh)
                    .mass(input.mass())
                    .pose(input.pose())
                    .linvel(input.vector())
                    .angvel(input.vector())
                    .parameters(input.shape_match())
                    .build()?;
                stepped = step_one(&input, body);
                Ok(())
            }
            3 => {
                let half = input.or_real(&[0.5, 0.05, 1.0e-5, 1.0e7]);
                let cells = [input.size(), input.size(), input.size()];
                let mesh = TetMesh::cuboid(Vector::splat(half), cells)?;
                let body = FemBody::builder(mesh)
                    .mass(input.mass())
                    .pose(input.pose())
                    .linvel(input.vector())
                    .parameters(input.fem())
                    .build()?;
                stepped = step_one(&input, body);
                Ok(())
            }
            4 => {
                let (nu, nv) = (input.size(), input.size());
                let spacing = input.or_real(&[0.1, 1.0e19, 1.0e-7, 0.0]);
                let mut b = ClothBuilder::grid(
                    Vector::new(-0.5, 1.0, -0.5),
                    Vector::X * spacing,
                    Vector::Z * spacing,
                    nu,
                    nv,
                )
                .bending(input.flag())
                .mass(input.mass())
                .pose(input.pose())
                .linvel(input.vector())
                .parameters(input.cloth());
                for _ in 0..input.byte() % 3 {
                    b = if input.flag() {
                        b.pin(input.size())
                    } else {
                        b.pin_at(input.size(), input.vector())
                    };
                }
                let cloth = b.build()?;
                stepped = step_one(&input, cloth);
                Ok(())
            }
            5 => {
                let nx = input.pick(&[0usize, 1, 2, 8, 16, 1 << 32, usize::MAX, 1 << 23]);
                let nz = input.pick(&[0usize, 1, 2, 8, 16, 1 << 32, usize::MAX, 1 << 23]);
                input.heavy |= nx > 16 || nz > 16;
                let water = ShallowWater::builder(nx, nz, input.or_real(&[0.1, 0.5]))
                    .origin(Vector::new(-1.0, -1.0, -1.0) + input.vector())
                    .rest_depth(input.unit())
                    .parameters(input.water())
                    .build()?;
                stepped = step_one(&input, water);
                Ok(())
            }
            6 => {
                // Sizes well inside the cell cap, or far past it (the cap's own 4e6 cells
                // take half a gigabyte, by design).
                let surface = if input.flag() {
                    input.tri_mesh()?
                } else {
                    TriMesh::cuboid(Vector::splat(input.pick(&[0.5, 1.0e-3, 1.0e19, 3.0e38])))?
                };
                let cell = input.pick(&[0.25, 0.5, 1.0, 1.0e-6, 0.0, Real::NAN, -1.0]);
                TetMesh::from_closed_surface(&surface, cell).map(|_| ())
            }
            _ => {
                let half = input.vector();
                let cells = [input.size(), input.size(), input.size()];
                TetMesh::cuboid(half, cells).map(|_| ())
            }
        }
    })();
    if let Err(e) = &result {
        // Formatting never panics, and no error is a panic pliant only contained.
        let message = e.to_string();
        assert!(!message.contains("panicked"), "{kind}: {message}");
    }
    Outcome {
        kind,
        result,
        stepped,
    }
}
