//! Refinement study: is the step small enough to trust a figure?
//!
//! The scene runs at its own solver settings and at two refinements of them (fixed
//! steps h, h/2, h/4; adaptive tolerances rtol, rtol/100, rtol/10⁴, atol alike). The
//! runs are compared at common times (the grid of the scene's step, read from each
//! run's dense output), and the error of the scene's own settings is estimated by
//! Richardson extrapolation: with successive differences d₁ = |y₀ − y₁| and
//! d₂ = |y₁ − y₂| falling by r = d₁/d₂ per level, the error of y₀ is about
//! d₁·r/(r − 1). For a method of order p on halved steps, r ≈ 2^p; a ratio near 2,
//! or one that does not exceed 1, points to an unresolved discontinuity.

use std::time::Instant;

use serde::Serialize;

use crate::jobs;
use crate::scene::{Method, Mode, Scene};
use crate::sim::{Metrics, Progress, RunMetrics, Sample, SimError, Simulation};

/// Ratio of successive differences below which a quantity is not converging.
const CONVERGING_RATIO: f64 = 1.5;
/// Half-width of the window around each pass start checked on its own.
pub const PASS_START_WINDOW_S: f64 = 2e-3;
/// A window's difference below this fraction of the run's largest is rounding level,
/// and its ratio says nothing.
const NEGLIGIBLE: f64 = 1e-3;

/// One run of the study.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Level {
    pub step_s: f64,
    /// `None` for fixed steps.
    pub rtol: Option<f64>,
    pub atol: Option<f64>,
    pub steps: u64,
    pub rhs_evaluations: u64,
    pub breaking_points: u64,
    pub wall_s: f64,
}

/// How one quantity changes under refinement.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct QuantityConvergence {
    /// Name with unit, as in the samples and metrics (`z_rel_um`, `f_n_n`, …).
    pub quantity: &'static str,
    /// Largest |level 0 − level 1| over the run (over the passes for per-pass figures).
    pub difference_1: f64,
    /// Largest |level 1 − level 2|.
    pub difference_2: f64,
    /// `difference_1 / difference_2`: about 2^p for halved steps of order p.
    pub ratio: f64,
    /// Where `difference_1` is largest (s; for per-pass figures, the pass's end).
    pub at_s: f64,
    /// Richardson estimate of the error of the scene's own settings; `None` when the
    /// differences do not fall.
    pub error_estimate: Option<f64>,
    /// The lowest ratio in the windows of ±[`PASS_START_WINDOW_S`] around the pass
    /// starts (where the surface history jumps), over the windows whose difference
    /// is not negligible; `None` for per-run figures.
    pub lowest_ratio_at_pass_starts: Option<f64>,
    /// The pass start of that window (s).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lowest_ratio_pass_start_s: Option<f64>,
}

impl QuantityConvergence {
    /// The error estimate as text, or why there is none.
    pub fn error_text(&self) -> String {
        self.error_estimate
            .map_or_else(|| "not converging".to_string(), |e| format!("{e:.1e}"))
    }

    /// The lowest ratio around the pass starts as text (a dash for per-run figures).
    pub fn pass_start_ratio_text(&self) -> String {
        self.lowest_ratio_at_pass_starts
            .map_or_else(|| "–".to_string(), |r| format!("{r:.1}"))
    }

    /// Where the quantity does not converge, in words: over the run, or around a
    /// pass start (every ratio it reports counts).
    pub fn not_converging(&self) -> Vec<String> {
        let mut out = Vec::new();
        if self.difference_1 > 0.0 && self.ratio <= CONVERGING_RATIO {
            out.push(format!(
                "{}: ratio {:.2} over the run (largest difference at {:.4} s)",
                self.quantity, self.ratio, self.at_s
            ));
        }
        if let (Some(r), Some(t)) = (
            self.lowest_ratio_at_pass_starts,
            self.lowest_ratio_pass_start_s,
        ) && r <= CONVERGING_RATIO
        {
            out.push(format!(
                "{}: ratio {r:.2} around the pass start at {t:.4} s",
                self.quantity
            ));
        }
        out
    }
}

/// The whole study.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Convergence {
    pub mode: &'static str,
    /// `fixed` or `adaptive`.
    pub method: &'static str,
    pub levels: Vec<Level>,
    pub quantities: Vec<QuantityConvergence>,
    /// Every ratio reported, over the run and around the pass starts, shows the
    /// differences falling by more than 1.5 per level.
    pub converging: bool,
    /// Where they do not, in words (empty when converging).
    pub not_converging: Vec<String>,
}

/// The scene's solver settings refined `level` times.
pub fn refined(scene: &Scene, level: i32) -> Scene {
    let mut s = scene.clone();
    match s.solver.method {
        Method::Fixed => s.solver.step_s *= 0.5f64.powi(level),
        Method::Adaptive => {
            s.solver.rtol *= 0.01f64.powi(level);
            s.solver.atol *= 0.01f64.powi(level);
        }
    }
    s
}

/// The series of a run sampled at the times `k·output_step_s`.
#[derive(Default)]
struct Series {
    times: Vec<f64>,
    z_rel_um: Vec<f64>,
    f_n_n: Vec<f64>,
    depth_um: Vec<f64>,
}

/// A run's series and its metrics.
struct Trajectory {
    series: Series,
    metrics: RunMetrics,
}

impl Series {
    fn push(&mut self, s: &Sample) {
        self.times.push(s.t_s);
        self.z_rel_um.push(s.z_rel_m * 1e6);
        self.f_n_n.push(s.f_n_n);
        self.depth_um.push(s.depth_m * 1e6);
    }
}

fn trajectory(scene: &Scene, mode: Mode, output_step_s: f64) -> Result<Trajectory, SimError> {
    let start = Instant::now();
    let mut sim = Simulation::new(scene, mode)?;
    sim.keep_dense_output();
    let mut metrics = Metrics::new(scene, mode);
    let mut out = Series::default();
    let first = sim.sample();
    metrics.add(&first);
    out.push(&first);
    let mut k = 1u64;
    while !sim.done() {
        let before = sim.t();
        sim.advance()?;
        // Output times inside the step just taken, from its dense output (before a
        // pass start changes the model).
        while sim.t() > before && k as f64 * output_step_s <= sim.t() {
            out.push(&sim.sample_at(k as f64 * output_step_s)?);
            k += 1;
        }
        metrics.add(&sim.sample());
    }
    Ok(Trajectory {
        series: out,
        metrics: metrics.finish(sim.stats(), start.elapsed().as_secs_f64()),
    })
}

/// The largest difference between two series and where it is.
fn largest_difference(times: &[f64], a: &[f64], b: &[f64]) -> (f64, f64) {
    a.iter()
        .zip(b)
        .zip(times)
        .map(|((x, y), &t)| ((x - y).abs(), t))
        .fold((0.0, 0.0), |best, d| if d.0 > best.0 { d } else { best })
}

fn quantity(quantity: &'static str, d1: (f64, f64), d2: f64) -> QuantityConvergence {
    let ratio = if d2 > 0.0 {
        d1.0 / d2
    } else if d1.0 > 0.0 {
        f64::INFINITY
    } else {
        1.0
    };
    let error_estimate = if d1.0 == 0.0 {
        Some(0.0)
    } else if ratio > CONVERGING_RATIO {
        Some(if ratio.is_finite() {
            d1.0 * ratio / (ratio - 1.0)
        } else {
            d1.0
        })
    } else {
        None
    };
    QuantityConvergence {
        quantity,
        difference_1: d1.0,
        difference_2: d2,
        ratio,
        at_s: d1.1,
        error_estimate,
        lowest_ratio_at_pass_starts: None,
        lowest_ratio_pass_start_s: None,
    }
}

/// The lowest ratio `d1/d2` in the windows around `starts`, among windows whose `d1`
/// is not negligible against `largest`, and its window's start.
fn lowest_ratio_near(
    times: &[f64],
    series: [&[f64]; 3],
    starts: &[f64],
    largest: f64,
) -> Option<(f64, f64)> {
    starts
        .iter()
        .filter_map(|&start| {
            let (from, to) = (
                times.partition_point(|t| *t < start - PASS_START_WINDOW_S),
                times.partition_point(|t| *t <= start + PASS_START_WINDOW_S),
            );
            let ts = &times[from..to];
            let d1 = largest_difference(ts, &series[0][from..to], &series[1][from..to]).0;
            let d2 = largest_difference(ts, &series[1][from..to], &series[2][from..to]).0;
            (d1 > NEGLIGIBLE * largest).then(|| {
                let ratio = if d2 > 0.0 { d1 / d2 } else { f64::INFINITY };
                (ratio, start)
            })
        })
        .reduce(|a, b| if b.0 < a.0 { b } else { a })
}

/// When each pass ends (the next one starts), from the pass durations.
fn pass_ends(metrics: &RunMetrics) -> Vec<f64> {
    metrics
        .passes
        .iter()
        .scan(0.0, |end, p| {
            *end += p.duration_s;
            Some(*end)
        })
        .collect()
}

/// Runs the study for the scene's own mode; a vibratory scene also runs its
/// conventional twin at each level, for β. The runs go on all cores ([`sweep`]).
/// `progress` is told the runs finished, of all of them.
pub fn study(scene: &Scene, progress: Option<&Progress>) -> Result<Convergence, SimError> {
    let output_step_s = scene.solver.step_s;
    let mut modes = vec![scene.mode];
    if scene.mode == Mode::Vibratory {
        modes.push(Mode::Conventional);
    }
    let jobs: Vec<(i32, Mode)> = (0..3)
        .flat_map(|level| modes.iter().map(move |&m| (level, m)))
        .collect();
    let results = jobs::run_jobs(&jobs, progress, |&(level, mode)| {
        trajectory(&refined(scene, level), mode, output_step_s)
    });
    let mut own = Vec::new();
    let mut twins = Vec::new();
    for ((_, mode), r) in jobs.iter().zip(results) {
        let t = r.result?;
        if *mode == scene.mode {
            own.push(t);
        } else {
            twins.push(t);
        }
    }
    let levels = own
        .iter()
        .enumerate()
        .map(|(i, t)| {
            let sc = refined(scene, i as i32);
            let adaptive = sc.solver.method == Method::Adaptive;
            Level {
                step_s: sc.solver.step_s,
                rtol: adaptive.then_some(sc.solver.rtol),
                atol: adaptive.then_some(sc.solver.atol),
                steps: t.metrics.steps,
                rhs_evaluations: t.metrics.rhs_evaluations,
                breaking_points: t.metrics.breaking_points,
                wall_s: t.metrics.wall_s,
            }
        })
        .collect();

    let n = own.iter().map(|t| t.series.times.len()).min().unwrap_or(0);
    let times = &own[0].series.times[..n];
    let mut quantities = Vec::new();
    type Column = fn(&Series) -> &[f64];
    let columns: [(&'static str, Column); 3] = [
        ("z_rel_um", |s| &s.z_rel_um),
        ("f_n_n", |s| &s.f_n_n),
        ("depth_um", |s| &s.depth_um),
    ];
    let ends = pass_ends(&own[0].metrics);
    let starts = &ends[..ends.len().saturating_sub(1)];
    for (name, get) in columns {
        let (a, b, c) = (
            &get(&own[0].series)[..n],
            &get(&own[1].series)[..n],
            &get(&own[2].series)[..n],
        );
        let d1 = largest_difference(times, a, b);
        let d2 = largest_difference(times, b, c).0;
        let mut q = quantity(name, d1, d2);
        if let Some((ratio, start)) = lowest_ratio_near(times, [a, b, c], starts, d1.0) {
            q.lowest_ratio_at_pass_starts = Some(ratio);
            q.lowest_ratio_pass_start_s = Some(start);
        }
        quantities.push(q);
    }
    // Per-pass RMS of the relative z motion, the largest change over the passes.
    let rms =
        |t: &Trajectory| -> Vec<f64> { t.metrics.passes.iter().map(|p| p.rms_z_rel_um).collect() };
    let (r0, r1, r2) = (rms(&own[0]), rms(&own[1]), rms(&own[2]));
    let d1 = largest_difference(&ends, &r0, &r1);
    let d2 = largest_difference(&ends, &r1, &r2).0;
    quantities.push(quantity("rms_z_rel_um", d1, d2));
    if twins.len() == 3 {
        let beta = |i: usize| own[i].metrics.beta_against(&twins[i].metrics);
        let (b0, b1, b2) = (beta(0), beta(1), beta(2));
        quantities.push(quantity(
            "beta",
            ((b0 - b1).abs(), scene.t_end_s),
            (b1 - b2).abs(),
        ));
    }
    let not_converging: Vec<String> = quantities
        .iter()
        .flat_map(QuantityConvergence::not_converging)
        .collect();
    Ok(Convergence {
        mode: scene.mode.name(),
        method: match scene.solver.method {
            Method::Fixed => "fixed",
            Method::Adaptive => "adaptive",
        },
        levels,
        quantities,
        converging: not_converging.is_empty(),
        not_converging,
    })
}
