//! Work against precision: what each solver setting costs for the error it makes.
//!
//! After the work-precision diagrams of DiffEqDevTools.jl (Rackauckas & Nie, *J. Open
//! Res. Softw.* 5, 2017): each setting of a range (fixed steps; adaptive tolerances)
//! runs the scene; its error is the largest |z_rel − z_rel_ref| over the samples the
//! run itself gives (at its step ends, where the viewer, the metrics and the reports
//! read it), with the reference, a run at a far finer fixed step beside it, read
//! there from its dense output; its work is its right-hand-side evaluations and its
//! wall time (the median of timed runs that only step, as `bench` times them). The
//! reference's own error is bounded by the same measure of a run at twice its step:
//! for a 5th-order method about a 31st of it.
//!
//! Each run's error is also kept in time, as its largest value in windows of
//! [`ERROR_WINDOW_S`]: where the error is made (the entry into the cut, each pass
//! start) and how long it lasts, which is what decides whether steps graded towards
//! those places could lower it.
//!
//! The settings may go beyond the step the scene checks allow (h·ω ≤ 1 for the fastest
//! mode, [`crate::model::check`]): that bound is an accuracy choice, and the diagram is
//! what tells whether a longer step still meets an error. A setting whose run fails
//! (unstable, or a delay shorter than its step) is reported with its failure.
//!
//! [`convergence`]: super::convergence

use std::time::Instant;

use serde::Serialize;

use crate::scene::{Method, Scene, Solver};
use crate::sim::{SimError, Simulation};

/// The reference run's fixed step (s): 20 times finer than the paper's, whose error
/// (5e-6 µm in z_rel on the paper scenes) it divides by about 20⁵.
pub const REFERENCE_STEP_S: f64 = 5e-6;

/// The fixed steps measured (s), from h·ω = 2 on the 630 Hz tilt mode (DOPRI5's
/// stability limit is near 3.3) down to a quarter of the paper's step. Each divides
/// the paper scenes' 0.15 s pass, so that no pass start splits a step: a step that
/// does not (7e-5 s) errs three times more than the longer 1e-4 s, by the short step
/// it takes before each pass start.
pub const FIXED_STEPS_S: [f64; 13] = [
    5e-4, 4e-4, 3e-4, 2.5e-4, 2e-4, 1.5e-4, 1e-4, 7.5e-5, 6e-5, 5e-5, 4e-5, 3e-5, 2.5e-5,
];

/// The adaptive relative tolerances measured; the absolute one is `rtol · 1e-6` (m,
/// m/s: the scenes' own ratio), the largest step [`ADAPTIVE_MAX_STEP_S`].
pub const ADAPTIVE_RTOLS: [f64; 7] = [1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9];

/// The largest adaptive step (s): h·ω = 2.4 on the 630 Hz tilt mode, inside DOPRI5's
/// stability region, so that the error control and not the cap sets the steps.
pub const ADAPTIVE_MAX_STEP_S: f64 = 6e-4;

/// The width of the windows in which a run's error is kept in time (s): about a
/// quarter of the time in which the error's ringing after a pass start decays by e on
/// the paper runs (some 20 ms); 200 windows in their second.
pub const ERROR_WINDOW_S: f64 = 0.005;

/// One setting's run.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Point {
    /// `fixed` or `adaptive`.
    pub method: &'static str,
    /// The fixed step, or the largest adaptive step (s).
    pub step_s: f64,
    pub rtol: Option<f64>,
    pub atol: Option<f64>,
    pub steps: u64,
    pub rhs_evaluations: u64,
    /// The median of the timed runs, and the fastest (s).
    pub wall_s: f64,
    pub wall_s_min: f64,
    /// The largest |z_rel − z_rel_ref| over the run's samples (µm), and where (s).
    pub error_z_rel_um: f64,
    pub error_at_s: f64,
    /// The largest |z_rel − z_rel_ref| in each window of [`ERROR_WINDOW_S`] from the
    /// run's start (µm).
    pub error_in_time_um: Vec<f64>,
    /// Why the run failed, if it did (then the figures above are zero).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub failed: Option<String>,
}

/// The whole diagram.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct WorkPrecision {
    pub mode: &'static str,
    pub sim_time_s: f64,
    pub reference_step_s: f64,
    /// |z_rel_ref − z_rel at twice the reference step| over the run (µm): the
    /// reference's own error is about a 31st of it.
    pub reference_check_um: f64,
    /// Where the passes after the first start (s), from the reference run.
    pub pass_starts_s: Vec<f64>,
    pub repeats: u32,
    pub points: Vec<Point>,
}

impl Point {
    /// The setting this point ran.
    pub fn solver(&self) -> Solver {
        match (self.rtol, self.atol) {
            (Some(rtol), Some(atol)) => Solver {
                method: Method::Adaptive,
                step_s: self.step_s,
                rtol,
                atol,
            },
            _ => Solver::fixed(self.step_s),
        }
    }
}

/// The settings measured: [`FIXED_STEPS_S`], then [`ADAPTIVE_RTOLS`].
pub fn settings() -> Vec<Solver> {
    let fixed_steps = FIXED_STEPS_S.iter().map(|&step_s| Solver::fixed(step_s));
    let adaptive = ADAPTIVE_RTOLS.iter().map(|&rtol| Solver {
        method: Method::Adaptive,
        step_s: ADAPTIVE_MAX_STEP_S,
        rtol,
        atol: rtol * 1e-6,
    });
    fixed_steps.chain(adaptive).collect()
}

/// The scene with other solver settings.
fn with_solver(scene: &Scene, solver: &Solver) -> Scene {
    let mut s = scene.clone();
    s.solver = solver.clone();
    s
}

/// A run's error against the reference, and its work.
struct Measured {
    /// The largest |z_rel − z_rel_ref| over the samples (µm), and where (s).
    error_um: f64,
    at_s: f64,
    /// The largest in each window of [`ERROR_WINDOW_S`] (µm).
    in_time_um: Vec<f64>,
    steps: u64,
    evaluations: u64,
    /// Where the reference's passes after the first start (s).
    pass_starts_s: Vec<f64>,
}

/// A run's error and work. The reference steps beside it and is read at each
/// sample's time from the step that reaches it, so that a sample at a pass's end
/// meets the reference's value at the same end (z_rel jumps there with the force).
fn error_against(scene: &Scene, reference: &Scene) -> Result<Measured, SimError> {
    let mut run = Simulation::new(scene, scene.mode)?;
    let mut truth = Simulation::new(reference, scene.mode)?;
    truth.keep_dense_output();
    let t0 = run.t();
    let windows = ((scene.t_end_s - t0) / ERROR_WINDOW_S - 1e-9)
        .ceil()
        .max(1.0) as usize;
    let mut m = Measured {
        error_um: 0.0,
        at_s: 0.0,
        in_time_um: vec![0.0; windows],
        steps: 0,
        evaluations: 0,
        pass_starts_s: Vec::new(),
    };
    let mut pass = truth.pass();
    while !run.done() {
        let before = run.t();
        run.advance()?;
        let t = run.t();
        if t == before {
            continue;
        }
        while truth.t() < t && !truth.done() {
            truth.advance()?;
            if truth.pass() != pass {
                pass = truth.pass();
                m.pass_starts_s.push(truth.t());
            }
        }
        let e = (run.sample().z_rel_m - truth.sample_at(t)?.z_rel_m).abs() * 1e6;
        if e.is_nan() || e > m.error_um {
            (m.error_um, m.at_s) = (e, t);
        }
        // A sample on a window's end belongs to the window it ends.
        let window = (((t - t0) / ERROR_WINDOW_S).ceil() as usize).clamp(1, windows) - 1;
        let w = &mut m.in_time_um[window];
        if e.is_nan() || e > *w {
            *w = e;
        }
    }
    let stats = run.stats();
    (m.steps, m.evaluations) = (stats.accepted_steps, stats.rhs_evaluations);
    Ok(m)
}

/// Runs that only step, timed (as `bench` times a scene).
pub struct Timed {
    /// The median and the fastest wall time (s).
    pub wall_s: f64,
    pub wall_s_min: f64,
    /// The last run, for its counters.
    pub last: Simulation,
}

impl std::fmt::Debug for Timed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Timed")
            .field("wall_s", &self.wall_s)
            .field("wall_s_min", &self.wall_s_min)
            .finish_non_exhaustive()
    }
}

/// `repeats` (at least one) runs of `scene` in its own mode that only step.
pub fn timed(scene: &Scene, repeats: u32) -> Result<Timed, SimError> {
    let mut walls = Vec::new();
    let mut run = || -> Result<Simulation, SimError> {
        let start = Instant::now();
        let mut sim = Simulation::new(scene, scene.mode)?;
        while !sim.done() {
            sim.advance()?;
        }
        walls.push(start.elapsed().as_secs_f64());
        Ok(sim)
    };
    let mut last = run()?;
    for _ in 1..repeats {
        last = run()?;
    }
    walls.sort_by(f64::total_cmp);
    Ok(Timed {
        wall_s: walls[walls.len() / 2],
        wall_s_min: walls[0],
        last,
    })
}

/// Measures every setting of `solvers` on `scene` (in its own mode), one run after
/// the other so that the wall times do not share the cores.
pub fn measure(scene: &Scene, solvers: &[Solver], repeats: u32) -> Result<WorkPrecision, SimError> {
    let reference = with_solver(scene, &Solver::fixed(REFERENCE_STEP_S));
    let check = error_against(
        &with_solver(scene, &Solver::fixed(2.0 * REFERENCE_STEP_S)),
        &reference,
    )?;
    let mut points = Vec::new();
    for solver in solvers {
        let s = with_solver(scene, solver);
        let adaptive = solver.method == Method::Adaptive;
        let mut point = Point {
            method: if adaptive { "adaptive" } else { "fixed" },
            step_s: solver.step_s,
            rtol: adaptive.then_some(solver.rtol),
            atol: adaptive.then_some(solver.atol),
            steps: 0,
            rhs_evaluations: 0,
            wall_s: 0.0,
            wall_s_min: 0.0,
            error_z_rel_um: 0.0,
            error_at_s: 0.0,
            error_in_time_um: Vec::new(),
            failed: None,
        };
        match error_against(&s, &reference).and_then(|e| Ok((e, timed(&s, repeats)?))) {
            Ok((m, t)) => {
                point.steps = m.steps;
                point.rhs_evaluations = m.evaluations;
                point.wall_s = t.wall_s;
                point.wall_s_min = t.wall_s_min;
                point.error_z_rel_um = m.error_um;
                point.error_at_s = m.at_s;
                point.error_in_time_um = m.in_time_um;
            }
            Err(e) => point.failed = Some(e.to_string()),
        }
        points.push(point);
    }
    Ok(WorkPrecision {
        mode: scene.mode.name(),
        sim_time_s: scene.t_end_s,
        reference_step_s: REFERENCE_STEP_S,
        reference_check_um: check.error_um,
        pass_starts_s: check.pass_starts_s,
        repeats: repeats.max(1),
        points,
    })
}
