//! The report's data model, Markdown writer and log-log plots.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use plotters::prelude::*;

/// One measured setting of a solver: its cost and its error against the converged reference.
#[derive(Clone, Debug)]
pub struct Row {
    /// The solver variant (one line per variant in the plot).
    pub variant: String,
    /// The knob's value, as shown in the table.
    pub knob: String,
    /// Milliseconds per step (or per frame, as the sweep says).
    pub ms: f64,
    /// Error against the reference (the sweep says what it measures).
    pub error: f64,
    /// Extra columns (name, value), e.g. the solver's own accuracy measure.
    pub extra: Vec<(String, String)>,
}

/// A sweep of one solver's accuracy knobs.
#[derive(Clone, Debug)]
pub struct Sweep {
    /// Short id, used for the plot file name.
    pub id: &'static str,
    /// Section title.
    pub title: String,
    /// What the scene is and what the reference is.
    pub setup: String,
    /// The knob's name (table header).
    pub knob: String,
    /// What "ms" is per (step or frame).
    pub cost_unit: String,
    /// What the error measures.
    pub error_name: String,
    /// The rows, in the order measured.
    pub rows: Vec<Row>,
    /// Observations written under the table.
    pub notes: Vec<String>,
}

/// Progress lines on stderr with elapsed time.
pub struct Progress {
    start: Instant,
    done: usize,
    total: usize,
}

impl Progress {
    pub fn new(total: usize) -> Self {
        Self {
            start: Instant::now(),
            done: 0,
            total,
        }
    }

    /// Announces one unit of work.
    pub fn step(&mut self, what: &str) {
        self.done += 1;
        eprintln!(
            "[{:>3}/{}] {:>6.1} s  {what}",
            self.done,
            self.total,
            self.start.elapsed().as_secs_f64()
        );
    }
}

/// Loads a TrueType font for the plots' text (plotters draws no text without one).
pub fn register_font() -> Result<(), String> {
    let candidates = [
        std::env::var("PLIANT_FONT").ok(),
        Some("/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf".into()),
        Some("/usr/share/fonts/TTF/DejaVuSans.ttf".into()),
        Some("/usr/share/fonts/dejavu/DejaVuSans.ttf".into()),
    ];
    for path in candidates.into_iter().flatten() {
        if let Ok(bytes) = std::fs::read(&path) {
            let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
            return plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
                .map_err(|_| format!("{path} is not a usable TrueType font"));
        }
    }
    Err(
        "no TrueType font found: install fonts-dejavu-core or set PLIANT_FONT to a .ttf file"
            .into(),
    )
}

const COLORS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
];

fn variants(rows: &[Row]) -> Vec<String> {
    let mut v: Vec<String> = Vec::new();
    for r in rows {
        if !v.contains(&r.variant) {
            v.push(r.variant.clone());
        }
    }
    v
}

fn log_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite() && *v > 0.0)
        .fold((f64::MAX, f64::MIN), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if lo > hi {
        return (1e-3, 1.0);
    }
    let (lo, hi) = (lo.log10().floor(), hi.log10().ceil());
    let hi = if hi <= lo { lo + 1.0 } else { hi };
    (10f64.powf(lo), 10f64.powf(hi))
}

/// A log-axis tick label to one significant digit: `0.01`, `0.3`, `100` or `2e-5`.
fn tick(v: f64) -> String {
    if v <= 0.0 || !v.is_finite() {
        return String::new();
    }
    // One significant digit: `m * 10^e` with `m` in 1..=9.
    let mut e = v.log10().floor() as i32;
    let mut m = (v / 10f64.powi(e)).round() as i32;
    if m >= 10 {
        m = 1;
        e += 1;
    }
    if (-2..=3).contains(&e) {
        let decimals = (-e).max(0) as usize;
        format!("{:.decimals$}", m as f64 * 10f64.powi(e))
    } else {
        format!("{m}e{e}")
    }
}

/// Error against time, log-log, one line per (label, rows) series.
pub fn plot(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[(String, Vec<(f64, f64)>)],
) -> Result<(), String> {
    let err = |e: &dyn std::fmt::Display| format!("plot {}: {e}", path.display());
    let root = BitMapBackend::new(path, (900, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    draw_panel(&root, title, x_label, y_label, series, 22).map_err(|e| err(&e))?;
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

type Area<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;

fn draw_panel(
    area: &Area<'_>,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[(String, Vec<(f64, f64)>)],
    title_size: u32,
) -> Result<(), String> {
    let err = |e: &dyn std::fmt::Display| e.to_string();
    let xs = log_range(series.iter().flat_map(|(_, p)| p.iter().map(|q| q.0)));
    let ys = log_range(series.iter().flat_map(|(_, p)| p.iter().map(|q| q.1)));
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", title_size))
        .margin(14)
        .x_label_area_size(44)
        .y_label_area_size(70)
        .build_cartesian_2d((xs.0..xs.1).log_scale(), (ys.0..ys.1).log_scale())
        .map_err(|e| err(&e))?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(|e| err(&e))?;
    // plotters labels a log axis at its inner powers of ten only: the axes' starts go
    // unlabelled, and an x axis spanning one decade would show a single number. Label the
    // starts, and 2, 3 and 5 times the start of a one-decade x axis.
    {
        use plotters::style::text_anchor::{HPos, Pos, VPos};
        let font = ("sans-serif", 14).into_font();
        let below = TextStyle::from(font.clone()).pos(Pos::new(HPos::Center, VPos::Top));
        let left = TextStyle::from(font).pos(Pos::new(HPos::Right, VPos::Center));
        let base = area.get_base_pixel();
        let at = |x: f64, y: f64| {
            let (px, py) = chart.backend_coord(&(x, y));
            (px - base.0, py - base.1)
        };
        // Whether plotters labels an axis starting at `v` there itself (its first key point is
        // `10^ceil(log10 v)`, which rounding puts at `v` or a decade above).
        let labelled = |v: f64| 10f64.powf((v.ln() / 10f64.ln()).ceil()) <= v * (1.0 + 1e-9);
        let one_decade = xs.1 <= xs.0 * 10.0 * (1.0 + 1e-9);
        let multiples: &[f64] = match (one_decade, labelled(xs.0)) {
            (true, true) => &[2.0, 3.0, 5.0],
            (true, false) => &[1.0, 2.0, 3.0, 5.0],
            (false, true) => &[],
            (false, false) => &[1.0],
        };
        for m in multiples {
            let (px, py) = at(xs.0 * m, ys.0);
            area.draw(&Text::new(tick(xs.0 * m), (px, py + 6), below.clone()))
                .map_err(|e| err(&e))?;
        }
        if !labelled(ys.0) {
            let (px, py) = at(xs.0, ys.0);
            area.draw(&Text::new(tick(ys.0), (px - 6, py), left))
                .map_err(|e| err(&e))?;
        }
    }
    for (i, (label, points)) in series.iter().enumerate() {
        let color = COLORS[i % COLORS.len()];
        let pts: Vec<(f64, f64)> = points
            .iter()
            .copied()
            .filter(|(x, y)| *x > 0.0 && *y > 0.0 && x.is_finite() && y.is_finite())
            .collect();
        chart
            .draw_series(LineSeries::new(pts.clone(), color.stroke_width(2)))
            .map_err(|e| err(&e))?
            .label(label.clone())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 22, y)], color.stroke_width(2))
            });
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, 4, color.filled())))
            .map_err(|e| err(&e))?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .label_font(("sans-serif", 13))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(|e| err(&e))?;
    Ok(())
}

fn series_of(s: &Sweep) -> Vec<(String, Vec<(f64, f64)>)> {
    variants(&s.rows)
        .into_iter()
        .map(|v| {
            // By cost, so each line runs left to right.
            let mut pts: Vec<(f64, f64)> = s
                .rows
                .iter()
                .filter(|r| r.variant == v)
                .map(|r| (r.ms, r.error))
                .collect();
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            (v, pts)
        })
        .collect()
}

/// The headline figure: one panel per sweep in a grid of two columns.
pub fn plot_grid(path: &Path, sweeps: &[&Sweep]) -> Result<(), String> {
    let err = |e: &dyn std::fmt::Display| format!("plot {}: {e}", path.display());
    let rows = sweeps.len().div_ceil(2).max(1);
    let root = BitMapBackend::new(path, (1400, 440 * rows as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let panels = root.split_evenly((rows, 2));
    for (area, s) in panels.iter().zip(sweeps) {
        draw_panel(
            area,
            &s.title,
            &format!("ms per {}", s.cost_unit),
            &s.error_name,
            &series_of(s),
            18,
        )
        .map_err(|e| err(&e))?;
    }
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

/// The plot of one sweep: a line per variant.
pub fn plot_sweep(dir: &Path, s: &Sweep) -> Result<PathBuf, String> {
    let path = dir.join(format!("{}.png", s.id));
    plot(
        &path,
        &s.title,
        &format!("ms per {}", s.cost_unit),
        &s.error_name,
        &series_of(s),
    )?;
    Ok(path)
}

/// The Markdown section of one sweep.
pub fn markdown(s: &Sweep, plot_file: &str) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "## {}\n\n{}\n", s.title, s.setup);
    let extra: Vec<String> = s
        .rows
        .first()
        .map(|r| r.extra.iter().map(|(k, _)| k.clone()).collect())
        .unwrap_or_default();
    let _ = write!(
        out,
        "| variant | {} | ms per {} | {} |",
        s.knob, s.cost_unit, s.error_name
    );
    for e in &extra {
        let _ = write!(out, " {e} |");
    }
    let _ = writeln!(out);
    let _ = write!(out, "|---|---:|---:|---:|");
    for _ in &extra {
        let _ = write!(out, "---:|");
    }
    let _ = writeln!(out);
    for r in &s.rows {
        let _ = write!(
            out,
            "| {} | {} | {:.3} | {:.3e} |",
            r.variant, r.knob, r.ms, r.error
        );
        for (_, v) in &r.extra {
            let _ = write!(out, " {v} |");
        }
        let _ = writeln!(out);
    }
    let _ = writeln!(out, "\n![{}]({plot_file})\n", s.title);
    for n in &s.notes {
        let _ = writeln!(out, "- {n}");
    }
    let _ = writeln!(out);
    out
}
