//! Unit tests of the FEM module: the kernel and materials ([`kernel`]), the body's gather loop
//! and its step-time checks ([`body`]), meshes, generators and loaders ([`mesh`]).

use crate::math::{Real, Vector};

mod body;
mod kernel;
mod mesh;

/// A small deterministic generator (xorshift64*), uniform in [-1, 1).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> Real {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let r = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D);
        ((r >> 40) as f64 / (1u64 << 23) as f64 - 1.0) as Real
    }
    fn vec(&mut self) -> Vector {
        Vector::new(self.next(), self.next(), self.next())
    }
}
