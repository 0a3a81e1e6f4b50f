//! Error-against-cost curves of the comparison benchmarks and the time ratio at matched error,
//! shared by `cloth_vs_rapier`, `fem_vs_rapier`, `coupling_vs_rapier` and the accuracy report.
//!
//! A curve is one simulator's sweep of its accuracy knob: points of (median ms per step, error).
//! The cost of reaching an error `e` on a curve is read off its Pareto front (the points no
//! cheaper point beats), interpolated linearly in log-log between the two front points that
//! bracket `e`. An error below the front's best is not reached (`None`); one above the cheapest
//! point's error costs what that point costs (the knob goes no lower: an upper bound).

#![allow(dead_code)]

/// One setting of a simulator's accuracy knob, measured.
#[derive(Clone, Debug)]
pub struct Point {
    /// The knob's value as printed (e.g. `"8 substeps"`).
    pub knob: String,
    /// Median milliseconds per step (or per frame).
    pub ms: f64,
    /// Error against the simulator's own converged reference.
    pub error: f64,
    /// Whether this is the simulator's default setting.
    pub default: bool,
}

/// One simulator's sweep.
#[derive(Clone, Debug)]
pub struct Curve {
    /// The simulator (e.g. `"pliant neo-hookean"`).
    pub name: String,
    /// The points in the order measured.
    pub points: Vec<Point>,
}

impl Curve {
    pub fn new(name: impl Into<String>) -> Curve {
        Curve {
            name: name.into(),
            points: Vec::new(),
        }
    }

    /// The default setting's point, if the sweep has one.
    pub fn default_point(&self) -> Option<&Point> {
        self.points.iter().find(|p| p.default)
    }

    /// The Pareto front: by increasing cost, each point better than every cheaper one.
    fn front(&self) -> Vec<(f64, f64)> {
        let mut pts: Vec<(f64, f64)> = self
            .points
            .iter()
            .filter(|p| p.ms > 0.0 && p.error.is_finite() && p.error >= 0.0)
            .map(|p| (p.ms, p.error.max(1e-12)))
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut front: Vec<(f64, f64)> = Vec::new();
        for p in pts {
            if front.last().is_none_or(|q| p.1 < q.1) {
                front.push(p);
            }
        }
        front
    }

    /// The cost (ms) of reaching error `e` on this curve (see the module docs), and whether it
    /// is an upper bound (the cheapest setting already does better).
    pub fn cost_at(&self, e: f64) -> Option<(f64, bool)> {
        let e = e.max(1e-12);
        let front = self.front();
        let first = *front.first()?;
        if e >= first.1 {
            return Some((first.0, e > first.1));
        }
        for w in front.windows(2) {
            let ((c0, e0), (c1, e1)) = (w[0], w[1]);
            if e <= e0 && e >= e1 {
                let t = (e.ln() - e0.ln()) / (e1.ln() - e0.ln());
                return Some(((c0.ln() + t * (c1.ln() - c0.ln())).exp(), false));
            }
        }
        None
    }
}

/// How `ours` compares with `theirs` at matched error, as printed lines: at `theirs`'s default
/// error, at `ours`'s default error, and the at-defaults ratio beside them.
pub fn matched_lines(scene: &str, ours: &Curve, theirs: &Curve) -> Vec<String> {
    let mut out = Vec::new();
    let (Some(od), Some(td)) = (ours.default_point(), theirs.default_point()) else {
        return out;
    };
    out.push(format!(
        "{scene}: at defaults {} {:.3} ms (error {:.3e}) vs {} {:.3} ms (error {:.3e}): {:.2}x",
        ours.name,
        od.ms,
        od.error,
        theirs.name,
        td.ms,
        td.error,
        td.ms / od.ms
    ));
    for (what, e) in [
        (format!("{}'s default error", theirs.name), td.error),
        (format!("{}'s default error", ours.name), od.error),
    ] {
        let line = match (ours.cost_at(e), theirs.cost_at(e)) {
            (Some((a, ab)), Some((b, bb))) => format!(
                "{scene}: at matched error {e:.3e} ({what}): {} {}{a:.3} ms, {} {}{b:.3} ms: ratio {:.2}x{}",
                ours.name,
                if ab { "<= " } else { "" },
                theirs.name,
                if bb { "<= " } else { "" },
                b / a,
                if ab || bb { " (a bound: a cheapest setting already does better)" } else { "" }
            ),
            (None, Some((b, _))) => format!(
                "{scene}: at matched error {e:.3e} ({what}): {} does not reach it in the sweep; {} {b:.3} ms",
                ours.name, theirs.name
            ),
            (Some((a, _)), None) => format!(
                "{scene}: at matched error {e:.3e} ({what}): {} {a:.3} ms; {} does not reach it in the sweep",
                ours.name, theirs.name
            ),
            (None, None) => format!("{scene}: at matched error {e:.3e} ({what}): neither reaches it"),
        };
        out.push(line);
    }
    out
}

/// The curve as Markdown rows `| scene | simulator | knob | ms | error |`.
pub fn rows(scene: &str, c: &Curve) -> Vec<String> {
    c.points
        .iter()
        .map(|p| {
            format!(
                "| {scene} | {} | {}{} | {:.3} | {:.3e} |",
                c.name,
                p.knob,
                if p.default { " (default)" } else { "" },
                p.ms,
                p.error
            )
        })
        .collect()
}

/// The median of `v` (sorted in place); 0 for an empty slice.
pub fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

/// The accuracy check a benchmark enforces on its own simulator's curve (no timing): every point
/// finite, and the default setting closer to the converged reference than the coarsest setting
/// of the sweep (the knob converges). Panics with the numbers otherwise.
pub fn assert_converges(c: &Curve) {
    for p in &c.points {
        assert!(p.error.is_finite(), "{}: {} diverged", c.name, p.knob);
    }
    let coarsest = c
        .points
        .iter()
        .max_by(|a, b| a.error.total_cmp(&b.error))
        .expect("points");
    let d = c.default_point().expect("a default point");
    assert!(
        c.points.len() == 1 || d.error < coarsest.error,
        "{}: the default ({}, error {:.3e}) is no closer to the reference than {} ({:.3e})",
        c.name,
        d.knob,
        d.error,
        coarsest.knob,
        coarsest.error
    );
}
