//! Index-parallel loops with a serial fallback (feature `parallel`), shared by every effect.
//!
//! Every loop writes only its own element (or chunk), and sums are added in chunk order, so
//! results are bitwise the same for any thread count, and with or without `parallel`. Whether a
//! loop is split at all is decided by its [`Grain`]: waking rayon's workers costs tens of
//! microseconds, more than a short loop of cheap elements takes. The grains are the only
//! thresholds, and they live here, each with the loop it was measured on.

// Which helpers a build uses depends on the solver features it compiles.
#![cfg_attr(
    not(all(feature = "cloth", feature = "fem", feature = "water")),
    allow(dead_code)
)]

/// When a loop is worth splitting: below `serial_below` elements it runs on the calling thread,
/// and each rayon task gets at least `min_len` elements.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Grain {
    #[cfg_attr(not(feature = "parallel"), allow(dead_code))]
    serial_below: usize,
    #[cfg_attr(not(feature = "parallel"), allow(dead_code))]
    min_len: usize,
}

impl Grain {
    /// Split from `serial_below` elements on, at least `min_len` per task.
    const fn new(serial_below: usize, min_len: usize) -> Grain {
        Grain {
            serial_below,
            min_len,
        }
    }

    /// Whether a loop over `n` elements is split (always `false` without `parallel`).
    pub(crate) fn splits(self, n: usize) -> bool {
        cfg!(feature = "parallel") && split(n >= self.serial_below)
    }

    /// Per-vertex and per-tet work of a few hundred flops (FEM forces and updates, surface
    /// contact pairs).
    pub(crate) const ELEMENT: Grain = Grain {
        serial_below: 512,
        min_len: 128,
    };
    /// One signed-distance query per element (particle contacts, cloth clamps): small sets are
    /// queried serially.
    pub(crate) const QUERY: Grain = Grain {
        serial_below: 1025,
        min_len: 256,
    };
    /// Fixed-size chunks of cloth vertices (256 each): split from five chunks on, two chunks
    /// per task at least.
    pub(crate) const CHUNK: Grain = Grain {
        serial_below: 5,
        min_len: 2,
    };
    /// One collider's footprint on a height field per element (a vertical line, a clip or two
    /// ray casts, through each of tens to thousands of columns): split from two colliders on,
    /// one per task (water has split these since it was written; not measured separately).
    pub(crate) const COLLIDER: Grain = Grain::new(2, 1);
    /// Water regions (one conjugate-gradient solve each), counted in columns over all regions
    /// with [`for_each_weighted`]: split from 600 columns on, one region per task (water's
    /// threshold since it was written; not measured separately).
    pub(crate) const REGIONS: Grain = Grain::new(600, 1);
    /// Rows of a height field, about `4096 / nx` rows per task (a water column is a handful of
    /// flops).
    pub(crate) const fn rows(nx: usize) -> Grain {
        let min_len = if nx == 0 { 1 } else { 4096usize.div_ceil(nx) };
        Grain {
            serial_below: 0,
            min_len: if min_len == 0 { 1 } else { min_len },
        }
    }
}

#[cfg(feature = "parallel")]
thread_local! {
    /// Set while this thread runs one of several effects side by side ([`side_by_side`]): the
    /// effect's own loops then stay on this thread.
    static SERIAL: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Whether a loop the grain would split is split on this thread.
#[cfg_attr(not(feature = "parallel"), allow(dead_code))]
fn split(by_grain: bool) -> bool {
    #[cfg(feature = "parallel")]
    {
        by_grain && !SERIAL.with(|s| s.get())
    }
    #[cfg(not(feature = "parallel"))]
    {
        by_grain
    }
}

/// Runs `f` with every loop of this module kept on the calling thread.
#[cfg(feature = "parallel")]
fn serially<R>(f: impl FnOnce() -> R) -> R {
    let was = SERIAL.with(|s| s.replace(true));
    let r = f();
    SERIAL.with(|s| s.set(was));
    r
}

/// `f(i, &mut a[i], &mut b[i])` for every `i`, for whole units of work of milliseconds each
/// (effects of one stage). `weight(i, ..)` is the unit's expected cost (its last time), `None`
/// for an empty unit.
///
/// With several non-empty units, at least two threads in rayon's current pool and no unit
/// heavier than an even share of the total, the units run side by side heaviest first: each
/// thread takes the next unit off one shared queue, and runs it with its own loops serial.
/// Splitting the units' loops as well made them slower, not faster: a thread waiting for its
/// stolen half of a loop steals a whole other unit meanwhile, so the first unit's loop waits
/// for the second unit (a 32 x 32 cloth beside a FEM body took 3 to 5 ms instead of 1 to 1.7).
/// Otherwise (one unit, or one that dominates) the units run one after another, each with its
/// loops split as usual. Either way each unit writes only its own elements, so results are
/// bitwise the same.
pub(crate) fn side_by_side<A: Send, B: Send>(
    a: &mut [A],
    b: &mut [B],
    weight: impl Fn(usize, &A, &B) -> Option<f64>,
    f: impl Fn(usize, &mut A, &mut B) + Sync + Send,
) {
    #[cfg(feature = "parallel")]
    {
        let threads = rayon::current_num_threads();
        let weights: Vec<Option<f64>> = a
            .iter()
            .zip(b.iter())
            .enumerate()
            .map(|(i, (x, y))| weight(i, x, y).map(|w| w.max(1e-9)))
            .collect();
        let units = weights.iter().flatten().count();
        let total: f64 = weights.iter().flatten().sum();
        let heaviest = weights.iter().flatten().fold(0.0f64, |m, &w| m.max(w));
        if threads >= 2 && units >= 2 && heaviest * threads as f64 <= total * (1.0 + 1e-6) {
            use std::sync::atomic::{AtomicUsize, Ordering};
            use std::sync::Mutex;
            type Unit<'u, A, B> = (usize, &'u mut A, &'u mut B);
            let mut order: Vec<Unit<A, B>> = a
                .iter_mut()
                .zip(b.iter_mut())
                .enumerate()
                .map(|(i, (x, y))| (i, x, y))
                .collect();
            // Heaviest first, empty units last; ties in index order.
            order.sort_by(|(i, ..), (j, ..)| {
                let (wi, wj) = (weights[*i].unwrap_or(-1.0), weights[*j].unwrap_or(-1.0));
                wj.total_cmp(&wi).then(i.cmp(j))
            });
            let queue: Vec<Mutex<Option<Unit<A, B>>>> =
                order.into_iter().map(|u| Mutex::new(Some(u))).collect();
            let next = AtomicUsize::new(0);
            rayon::scope(|s| {
                for _ in 0..threads.min(units) {
                    s.spawn(|_| loop {
                        let k = next.fetch_add(1, Ordering::Relaxed);
                        let Some(cell) = queue.get(k) else { break };
                        let unit = cell.lock().map(|mut g| g.take()).unwrap_or(None);
                        if let Some((i, x, y)) = unit {
                            serially(|| f(i, x, y));
                        }
                    });
                }
            });
            return;
        }
    }
    let _ = weight;
    for (i, (x, y)) in a.iter_mut().zip(b.iter_mut()).enumerate() {
        f(i, x, y);
    }
}

/// Runs `f` on a worker of rayon's current pool (feature `parallel`), or here.
///
/// Effects run many short parallel loops. Started from a thread outside the pool, each one hands
/// its work to the pool and blocks until it is done, and the pool's threads spin between loops
/// beside the caller; on a 2-core machine that made a 441-vertex cloth 2 to 4 times slower than
/// the same work run on a worker (measured 1.29 and 2.50 ms against 0.50 and 0.43 ms with 2 and
/// 1 threads). One hand-over per stage (tens of microseconds) replaces all of them.
pub(crate) fn on_pool<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    #[cfg(feature = "parallel")]
    {
        rayon::scope(|_| f())
    }
    #[cfg(not(feature = "parallel"))]
    {
        f()
    }
}

/// `out[i] = f(i)` for every `i`.
pub(crate) fn fill<T: Send>(grain: Grain, out: &mut [T], f: impl Fn(usize) -> T + Sync + Send) {
    #[cfg(feature = "parallel")]
    if split(out.len() >= grain.serial_below) {
        use rayon::prelude::*;
        out.par_iter_mut()
            .with_min_len(grain.min_len)
            .enumerate()
            .for_each(|(i, x)| *x = f(i));
        return;
    }
    let _ = grain;
    for (i, x) in out.iter_mut().enumerate() {
        *x = f(i);
    }
}

/// `f(i, &mut a[i], &mut b[i])` for every `i`.
pub(crate) fn for_each2<A: Send, B: Send>(
    grain: Grain,
    a: &mut [A],
    b: &mut [B],
    f: impl Fn(usize, &mut A, &mut B) + Sync + Send,
) {
    #[cfg(feature = "parallel")]
    if split(a.len() >= grain.serial_below) {
        use rayon::prelude::*;
        a.par_iter_mut()
            .zip(b.par_iter_mut())
            .with_min_len(grain.min_len)
            .enumerate()
            .for_each(|(i, (x, y))| f(i, x, y));
        return;
    }
    let _ = grain;
    for (i, (x, y)) in a.iter_mut().zip(b.iter_mut()).enumerate() {
        f(i, x, y);
    }
}

/// `f(&mut x)` for every element of `out`, for elements of uneven work: split when there are
/// several and `work`, their total in the grain's unit, reaches the grain.
pub(crate) fn for_each_weighted<T: Send>(
    grain: Grain,
    out: &mut [T],
    work: usize,
    f: impl Fn(&mut T) + Sync + Send,
) {
    #[cfg(feature = "parallel")]
    if split(out.len() > 1 && work >= grain.serial_below) {
        use rayon::prelude::*;
        out.par_iter_mut().with_min_len(grain.min_len).for_each(f);
        return;
    }
    let _ = (grain, work);
    out.iter_mut().for_each(f);
}

/// The `Some` results of `f(i)` for `i` in `0..n`, in index order.
pub(crate) fn filter_map<T: Send>(
    grain: Grain,
    n: usize,
    f: impl Fn(usize) -> Option<T> + Sync + Send,
) -> Vec<T> {
    #[cfg(feature = "parallel")]
    if split(n >= grain.serial_below) {
        use rayon::prelude::*;
        return (0..n)
            .into_par_iter()
            .with_min_len(grain.min_len)
            .filter_map(f)
            .collect();
    }
    let _ = grain;
    (0..n).filter_map(f).collect()
}

/// `f(c, chunk)` for every chunk `c` of `chunk` elements of `out` (the last may be shorter).
pub(crate) fn for_each_chunk<T: Send>(
    grain: Grain,
    out: &mut [T],
    chunk: usize,
    f: impl Fn(usize, &mut [T]) + Sync + Send,
) {
    #[cfg(feature = "parallel")]
    if split(out.len().div_ceil(chunk) >= grain.serial_below) {
        use rayon::prelude::*;
        out.par_chunks_mut(chunk)
            .with_min_len(grain.min_len)
            .enumerate()
            .for_each(|(c, o)| f(c, o));
        return;
    }
    let _ = grain;
    for (c, o) in out.chunks_mut(chunk).enumerate() {
        f(c, o);
    }
}

/// Runs `f(first_index, chunk)` over chunks of `chunk` elements of `out` and returns the sum of
/// the returned partials, added in chunk order (`partials` is scratch).
pub(crate) fn map_chunks<T: Send>(
    grain: Grain,
    out: &mut [T],
    chunk: usize,
    partials: &mut Vec<f64>,
    f: impl Fn(usize, &mut [T]) -> f64 + Sync + Send,
) -> f64 {
    #[cfg(feature = "parallel")]
    if split(out.len().div_ceil(chunk) >= grain.serial_below) {
        use rayon::prelude::*;
        out.par_chunks_mut(chunk)
            .enumerate()
            .with_min_len(grain.min_len)
            .map(|(c, o)| f(c * chunk, o))
            .collect_into_vec(partials);
        return partials.iter().sum();
    }
    let _ = grain;
    partials.clear();
    partials.extend(
        out.chunks_mut(chunk)
            .enumerate()
            .map(|(c, o)| f(c * chunk, o)),
    );
    partials.iter().sum()
}

/// [`map_chunks`] over two outputs split in lockstep.
pub(crate) fn map_chunks2<A: Send, B: Send>(
    grain: Grain,
    a: &mut [A],
    b: &mut [B],
    chunk: usize,
    partials: &mut Vec<f64>,
    f: impl Fn(usize, &mut [A], &mut [B]) -> f64 + Sync + Send,
) -> f64 {
    #[cfg(feature = "parallel")]
    if split(a.len().div_ceil(chunk) >= grain.serial_below) {
        use rayon::prelude::*;
        a.par_chunks_mut(chunk)
            .zip(b.par_chunks_mut(chunk))
            .enumerate()
            .with_min_len(grain.min_len)
            .map(|(c, (oa, ob))| f(c * chunk, oa, ob))
            .collect_into_vec(partials);
        return partials.iter().sum();
    }
    let _ = grain;
    partials.clear();
    partials.extend(
        a.chunks_mut(chunk)
            .zip(b.chunks_mut(chunk))
            .enumerate()
            .map(|(c, (oa, ob))| f(c * chunk, oa, ob)),
    );
    partials.iter().sum()
}

/// Sums `f(range)` over chunks of `chunk` indices of `0..n`, adding the chunk sums in chunk
/// order (`partials` is scratch).
pub(crate) fn sum_chunks(
    grain: Grain,
    n: usize,
    chunk: usize,
    partials: &mut Vec<f64>,
    f: impl Fn(std::ops::Range<usize>) -> f64 + Sync + Send,
) -> f64 {
    let chunks = n.div_ceil(chunk);
    let range = |c: usize| c * chunk..((c + 1) * chunk).min(n);
    #[cfg(feature = "parallel")]
    if split(chunks >= grain.serial_below) {
        use rayon::prelude::*;
        (0..chunks)
            .into_par_iter()
            .with_min_len(grain.min_len)
            .map(|c| f(range(c)))
            .collect_into_vec(partials);
        return partials.iter().sum();
    }
    let _ = grain;
    partials.clear();
    partials.extend((0..chunks).map(|c| f(range(c))));
    partials.iter().sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Chunked sums are added in chunk order, serial or split.
    #[test]
    fn chunked_sums_do_not_depend_on_the_split() {
        let mut out = vec![0.0f64; 5000];
        let mut partials = Vec::new();
        let f = |first: usize, o: &mut [f64]| {
            let mut s = 0.0;
            for (k, x) in o.iter_mut().enumerate() {
                *x = ((first + k) as f64).sqrt();
                s += *x;
            }
            s
        };
        let split = map_chunks(Grain::CHUNK, &mut out, 64, &mut partials, f);
        let serial = map_chunks(
            Grain {
                serial_below: usize::MAX,
                min_len: 1,
            },
            &mut out,
            64,
            &mut partials,
            f,
        );
        assert_eq!(split.to_bits(), serial.to_bits());
        let s = sum_chunks(Grain::CHUNK, 5000, 64, &mut partials, |r| {
            r.map(|i| i as f64).sum()
        });
        assert_eq!(s, 4999.0 * 5000.0 / 2.0);
        let v = filter_map(Grain::QUERY, 3000, |i| (i % 7 == 0).then_some(i));
        assert!(v.windows(2).all(|w| w[0] < w[1]) && v.len() == 429);
    }
}
