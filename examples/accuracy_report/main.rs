//! One command writes pliant's accuracy-cost report: every solver's accuracy knobs swept, each
//! setting's cost (ms) and error against a converged reference, as a Markdown report with a
//! table per solver and log-log plots of error against time; then the comparison benchmarks'
//! curves (pliant against rapier's soft bodies and rapier-cloth-core, each against its own
//! converged reference), the coupling scenes' contact knobs against penetration and jitter,
//! sleeping's thresholds against what they freeze, and the effects side by side on 1 and 2
//! threads.
//!
//! ```text
//! cargo run --release --example accuracy_report -- [--out out/report]
//! ```

#[cfg(feature = "cloth")]
mod cloth;
mod compare;
#[cfg(feature = "fem")]
mod fem;
mod impulse;
mod report;
#[cfg(feature = "water")]
mod water;

use std::path::PathBuf;

use report::{markdown, plot_sweep, Progress, Sweep};

fn main() {
    let mut args = pico_args::Arguments::from_env();
    if args.contains(["-h", "--help"]) {
        println!("accuracy_report [--out DIR]   (default out/report)");
        return;
    }
    let out: PathBuf = args
        .opt_value_from_str("--out")
        .unwrap_or(None)
        .unwrap_or_else(|| PathBuf::from("out/report"));
    if let Err(e) = run(&out) {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}

fn run(out: &std::path::Path) -> Result<(), String> {
    report::register_font()?;
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let start = std::time::Instant::now();
    #[cfg(feature = "fem")]
    let fem_steps = fem::STEPS;
    #[cfg(not(feature = "fem"))]
    let fem_steps = 0;
    #[cfg(feature = "cloth")]
    let cloth_steps = cloth::STEPS;
    #[cfg(not(feature = "cloth"))]
    let cloth_steps = 0;
    let mut progress = Progress::new(8 + cloth_steps + 15 + fem_steps + compare::STEPS);
    #[allow(unused_mut)]
    let mut sweeps: Vec<Sweep> = vec![impulse::sweep(&mut progress)];
    #[cfg(feature = "cloth")]
    sweeps.extend(cloth::sweeps(&mut progress));
    #[cfg(feature = "water")]
    sweeps.extend(water::sweeps(&mut progress));
    #[cfg(feature = "fem")]
    sweeps.push(fem::sweep(&mut progress));
    // The comparisons with rapier's soft bodies and rapier-cloth-core, and the coupling
    // scenes' contact knobs (the report needs both `cloth` and `fem`).
    sweeps.push(compare::fem_sweep(&mut progress));
    sweeps.push(compare::cloth_sweep(&mut progress));
    sweeps.extend(compare::coupling_sweeps(&mut progress));
    sweeps.push(compare::sleep_sweep(&mut progress));
    let mut md = String::from(
        "# pliant: what accuracy costs\n\nEach solver's accuracy knobs, swept on a fixed scene: \
         the cost of a setting against its error, measured against a converged reference run \
         of the same scene. Written by `cargo run --release --example accuracy_report`.\n\n\
         ![every solver: error against time](headline.png)\n\n",
    );
    // The headline: the main sweep of each solver.
    let headline: Vec<&Sweep> = ["impulse", "cloth", "fem", "water_cg"]
        .iter()
        .filter_map(|id| sweeps.iter().find(|s| s.id == *id))
        .collect();
    report::plot_grid(&out.join("headline.png"), &headline)?;
    for s in &sweeps {
        let png = plot_sweep(out, s)?;
        let name = png
            .file_name()
            .and_then(|n| n.to_str())
            .unwrap_or("plot.png");
        md.push_str(&markdown(s, name));
    }
    md.push_str(&compare::concurrency_section(&mut progress));
    md.push_str(&format!(
        "\n_Generated in {:.1} s._\n",
        start.elapsed().as_secs_f64()
    ));
    let path = out.join("report.md");
    std::fs::write(&path, md).map_err(|e| format!("{}: {e}", path.display()))?;
    println!("report written to {}", path.display());
    Ok(())
}
