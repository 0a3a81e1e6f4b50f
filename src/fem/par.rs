//! Index-parallel loops with a serial fallback (feature `parallel`). Every loop writes only its
//! own element, so results do not depend on the thread count.

/// Elements per rayon task: below this a loop is not worth splitting.
#[cfg(feature = "parallel")]
const MIN_LEN: usize = 128;

/// Loops over fewer elements than this run on the calling thread (waking the pool costs more).
#[cfg(feature = "parallel")]
const SERIAL_BELOW: usize = 512;

/// `out[i] = f(i)` for every `i`.
#[cfg(feature = "parallel")]
pub(crate) fn fill<T: Send>(out: &mut [T], f: impl Fn(usize) -> T + Sync + Send) {
    use rayon::prelude::*;
    if out.len() < SERIAL_BELOW {
        for (i, x) in out.iter_mut().enumerate() {
            *x = f(i);
        }
        return;
    }
    out.par_iter_mut()
        .with_min_len(MIN_LEN)
        .enumerate()
        .for_each(|(i, x)| *x = f(i));
}

/// `out[i] = f(i)` for every `i`.
#[cfg(not(feature = "parallel"))]
pub(crate) fn fill<T: Send>(out: &mut [T], f: impl Fn(usize) -> T) {
    for (i, x) in out.iter_mut().enumerate() {
        *x = f(i);
    }
}

/// `f(i, &mut a[i], &mut b[i])` for every `i`.
#[cfg(feature = "parallel")]
pub(crate) fn for_each2<A: Send, B: Send>(
    a: &mut [A],
    b: &mut [B],
    f: impl Fn(usize, &mut A, &mut B) + Sync + Send,
) {
    use rayon::prelude::*;
    if a.len() < SERIAL_BELOW {
        for (i, (x, y)) in a.iter_mut().zip(b.iter_mut()).enumerate() {
            f(i, x, y);
        }
        return;
    }
    a.par_iter_mut()
        .zip(b.par_iter_mut())
        .with_min_len(MIN_LEN)
        .enumerate()
        .for_each(|(i, (x, y))| f(i, x, y));
}

/// `f(i, &mut a[i], &mut b[i])` for every `i`.
#[cfg(not(feature = "parallel"))]
pub(crate) fn for_each2<A: Send, B: Send>(
    a: &mut [A],
    b: &mut [B],
    f: impl Fn(usize, &mut A, &mut B),
) {
    for (i, (x, y)) in a.iter_mut().zip(b.iter_mut()).enumerate() {
        f(i, x, y);
    }
}

/// The `Some` results of `f(i)` for `i` in `0..n`, in index order.
#[cfg(feature = "parallel")]
pub(crate) fn filter_map<T: Send>(
    n: usize,
    f: impl Fn(usize) -> Option<T> + Sync + Send,
) -> Vec<T> {
    use rayon::prelude::*;
    if n < SERIAL_BELOW {
        return (0..n).filter_map(f).collect();
    }
    (0..n)
        .into_par_iter()
        .with_min_len(MIN_LEN)
        .filter_map(f)
        .collect()
}

/// The `Some` results of `f(i)` for `i` in `0..n`, in index order.
#[cfg(not(feature = "parallel"))]
pub(crate) fn filter_map<T: Send>(n: usize, f: impl Fn(usize) -> Option<T>) -> Vec<T> {
    (0..n).filter_map(f).collect()
}
