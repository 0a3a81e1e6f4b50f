//! The shallow-water effect per frame: the classic 100 x 100 pool with 2 cubes (the
//! `pool_ripples` scene, pushed cube and drop included) and a 256 x 256 pool with 10 floating
//! boxes, each on 1 and on 2 rayon threads, run side by side (interleaved frame by frame) in one
//! process. Reports medians and the 1-to-2-thread speedup, and checks that both thread counts
//! simulated bitwise the same thing. Target: at most 1 ms per frame for the classic scene.
//!
//! Run: `cargo bench --bench water` (add `-- --frames N` to change the measured frames).

#[path = "../examples/pool_ripples/scene.rs"]
mod scene;

use std::time::Duration;

use pliant::water::ShallowWaterParameters;
use pliant::Effect;
use scene::Pool;

/// The water's stage measures, in its diagnostics.
const STAGES: [&str; 6] = [
    "ms_bodies",
    "ms_levels",
    "ms_forces",
    "ms_wave_kernel",
    "ms_coupling",
    "ms_summary",
];

#[derive(Default)]
struct Times {
    total: Vec<Duration>,
    water: Vec<Duration>,
    rigid: Vec<Duration>,
    stages: [Vec<f64>; 6],
}

fn median_f(v: &[f64]) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn median(v: &[Duration]) -> f64 {
    let mut v = v.to_vec();
    v.sort_unstable();
    v[v.len() / 2].as_secs_f64() * 1e3
}

struct Result {
    name: &'static str,
    threads: [usize; 2],
    times: [Times; 2],
}

fn pools() -> [rayon::ThreadPool; 2] {
    [1, 2].map(|n| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .expect("thread pool")
    })
}

fn bench(name: &'static str, make: impl Fn() -> Pool, warmup: usize, frames: usize) -> Result {
    let thread_pools = pools();
    let mut scenes = [make(), make()];
    let mut times = [Times::default(), Times::default()];
    for f in 0..warmup + frames {
        // Alternate which one goes first so drifts in machine load hit both alike.
        let order = if f % 2 == 0 { [0, 1] } else { [1, 0] };
        for k in order {
            thread_pools[k].install(|| scenes[k].step());
            if f >= warmup {
                let t = scenes[k].world.timings();
                times[k].total.push(t.total);
                times[k].water.push(t.before_rigid);
                times[k].rigid.push(t.rigid);
                let d = scenes[k].world.effects[scenes[k].water].diagnostics();
                for (s, name) in STAGES.iter().enumerate() {
                    times[k].stages[s].push(d.measure(name).unwrap_or(0.0));
                }
            }
        }
    }
    // Both thread counts must have simulated the same thing, bitwise.
    let [a, b] = &scenes;
    assert_eq!(
        a.world.effects[a.water].heights(),
        b.world.effects[b.water].heights(),
        "{name}: 1 and 2 threads differ"
    );
    for (&x, &y) in a.bodies.iter().zip(&b.bodies) {
        assert_eq!(
            a.world.physics.bodies[x].position(),
            b.world.physics.bodies[y].position()
        );
    }
    Result {
        name,
        threads: [1, 2],
        times,
    }
}

/// How much two threads gain on this machine right now: the same independent arithmetic on a
/// 1-thread and a 2-thread rayon pool (1.0: only one core is free, 2.0: two are).
fn machine_parallelism() -> f64 {
    fn spin(n: u64) -> u64 {
        let mut s = 1u64;
        for i in 0..n {
            s = std::hint::black_box(s.wrapping_mul(6364136223846793005).wrapping_add(i));
        }
        s
    }
    let [one, two] = pools();
    let n = 40_000_000;
    let mut best = [f64::MAX; 2];
    for _ in 0..3 {
        for (k, pool) in [&one, &two].into_iter().enumerate() {
            let t = std::time::Instant::now();
            let (a, b) = pool.install(|| rayon::join(|| spin(n), || spin(n)));
            std::hint::black_box(a ^ b);
            best[k] = best[k].min(t.elapsed().as_secs_f64());
        }
    }
    best[0] / best[1]
}

fn main() {
    let mut args = pico_args::Arguments::from_env();
    // Accept and ignore cargo-bench's own arguments (e.g. `--bench`).
    let _ = args.contains("--bench");
    let frames: usize = args
        .opt_value_from_str("--frames")
        .ok()
        .flatten()
        .unwrap_or(600);
    let params = ShallowWaterParameters::classic();
    let before = machine_parallelism();
    let results = [
        bench(
            "100 x 100, 2 cubes (pool_ripples)",
            || Pool::classic(params),
            60,
            frames,
        ),
        bench(
            "256 x 256, 10 floating boxes",
            || Pool::large(256, params),
            30,
            frames / 3,
        ),
    ];
    println!(
        "water per frame (dt 1/60 s, 8 wave steps), median ms over the measured frames, \
         1 and 2 threads interleaved"
    );
    println!("| scene | threads | whole step | water | rapier | speedup 1 -> 2 (whole / water) |");
    println!("|---|---:|---:|---:|---:|---:|");
    for r in &results {
        let t1 = (median(&r.times[0].total), median(&r.times[0].water));
        for (k, t) in r.times.iter().enumerate() {
            let (total, water) = (median(&t.total), median(&t.water));
            let speedup = if k == 0 {
                "-".to_string()
            } else {
                format!("{:.2} / {:.2}", t1.0 / total, t1.1 / water)
            };
            println!(
                "| {} | {} | {:.3} | {:.3} | {:.3} | {speedup} |",
                r.name,
                r.threads[k],
                total,
                water,
                median(&t.rigid)
            );
        }
    }
    println!();
    println!("the water's stages, median ms per frame:");
    println!(
        "| scene | threads | rays + regions | levels | forces | wave kernel | coupling | summary |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|---:|");
    for r in &results {
        for (k, t) in r.times.iter().enumerate() {
            print!("| {} | {} |", r.name, r.threads[k]);
            for s in &t.stages {
                print!(" {:.3} |", median_f(s));
            }
            println!();
        }
    }
    let after = machine_parallelism();
    println!(
        "machine check: two independent compute threads ran {before:.2}x (before) and \
         {after:.2}x (after) as fast as one; the speedups above cannot exceed that"
    );
    let classic = median(&results[0].times[1].total);
    println!(
        "classic scene on 2 threads: {classic:.3} ms per frame (target <= 1 ms: {})",
        if classic <= 1.0 { "met" } else { "missed" }
    );
}
