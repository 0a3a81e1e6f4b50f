use pliant::math::{rotation_svd, rotation_svd_jacobi, rotation_svd_jacobi_from, Matrix};
use std::time::Instant;
fn main() {
    let fs: Vec<Matrix> = (0..10000).map(|i| { let t = i as f32 * 0.001; Matrix::from_cols_array(&[1.0 + 0.1*t.sin(), 0.05*t.cos(), 0.02, 0.03*t, 0.9, 0.01, 0.0, 0.02*t.sin(), 1.1]) }).collect();
    for _ in 0..3 {
        let t0 = Instant::now(); let mut acc = 0.0; for f in &fs { acc += rotation_svd(*f).sigma.x; } let a = t0.elapsed();
        let t0 = Instant::now(); for f in &fs { acc += rotation_svd_jacobi(*f).sigma.x; } let b = t0.elapsed();
        let t0 = Instant::now(); let mut g = Matrix::IDENTITY; for f in &fs { let s = rotation_svd_jacobi_from(*f, g); g = s.v; acc += s.sigma.x; } let c = t0.elapsed();
        println!("nalgebra {:.0} ns, jacobi {:.0} ns warm {:.0} ({acc})", a.as_nanos() as f64 / 1e4, b.as_nanos() as f64 / 1e4, c.as_nanos() as f64 / 1e4);
    }
}
