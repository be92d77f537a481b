//! Twin runs: the gain per pass measured with the full simulator, independently of
//! the linearisation (docs/model.md §8.6).
//!
//! Two runs of the same scene at steady infeed, with the same forcing; one meets a
//! stock surface seeded with a small waviness at the frequency in question. Their
//! difference is the seed's linear response, dominated after a few passes by the
//! characteristic root nearest the seed's frequency. Its Fourier coefficient at that
//! frequency over each pass changes from pass to pass by the root's multiplier
//! e^{s·τ_p}: its modulus is the gain per pass, its phase the root's offset from the
//! seed's frequency. The first passes are skipped: there the machine is still settling into the
//! cut, and the waviness carries the start's transient.

use std::f64::consts::PI;

use nalgebra::Complex;
use serde::Serialize;

use super::{Process, StabilityError, root_near};
use crate::jobs;
use crate::model::{self, Model, Waviness};
use crate::scene::{Mode, Scene, Solver};
use crate::sim::{self, Progress, Simulation};

/// The seed's amplitude: small enough for the difference to stay linear.
pub const SEED_M: f64 = 1e-9;
/// Passes of steady infeed in a twin run, and how many of them settle the cut.
pub const PASSES: u32 = 30;
pub const SKIP: u32 = 10;
/// The base run's own waviness, relative to the operating depth, beyond which the
/// passes no longer count.
const LINEAR_LIMIT: f64 = 0.1;
/// Fewer linear passes than this measure nothing.
const MIN_PASSES: usize = 6;

/// One twin measurement.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct TwinRun {
    pub frequency_hz: f64,
    pub seed_m: f64,
    pub passes: u32,
    /// Amplitude of the difference at the frequency over each pass (m).
    pub amplitude_per_pass_m: Vec<f64>,
    /// The measured gain per pass: the geometric mean of the pass-to-pass ratios of
    /// the passes after `skip` (the settling asked for, shortened to a third of the
    /// linear passes if they end early).
    pub gain_per_pass: f64,
    /// The frequency of the mode that the seed excited, from the phase its
    /// coefficient gains per pass.
    pub mode_frequency_hz: f64,
    pub skip: u32,
    /// The passes that counted end here (the run's end, or where the base run left
    /// the linear range).
    pub linear_passes: u32,
    /// What the linear analysis gives for the root nearest the seed (the same
    /// operating point): its multiplier e^{Re s·τ_p} and its frequency.
    pub analysis_gain_per_pass: f64,
    pub analysis_frequency_hz: f64,
    /// The setting the runs stepped at ([`twin_solver`]).
    pub solver: Solver,
}

/// The scene of a twin run: steady infeed for `passes` passes, no unbalance (the
/// operating point of the linearisation), no timed events. The runs start already
/// in the cut ([`Model::in_steady_cut`]). At an operating depth `depth_m` the set
/// depth is the one whose steady infeed cuts it (a0 plus the wheel's wear per pass,
/// docs/model.md §8.1); otherwise the scene's own.
pub fn twin_scene(scene: &Scene, mode: Mode, opts: &TwinOptions) -> Result<Scene, StabilityError> {
    let &TwinOptions {
        passes,
        depth_m,
        longest_step_s,
        ..
    } = opts;
    let mut s = scene.clone();
    if let Some(a0) = depth_m {
        let p = Process::new(scene, mode, Some(a0))?;
        let wear_per_pass =
            p.wear_m_per_n * p.point().force_n * p.workpiece_delay_s() / p.wheel_delay_s();
        s.process.depth_of_cut_mm = (a0 + wear_per_pass) * 1e3;
    }
    s.wheel.eccentricity_um = 0.0;
    s.process.grinding_passes = passes;
    s.process.start = crate::scene::Start::SteadyCut;
    s.events.clear();
    // The seed waviness and the surface read back are indexed by time. About a flat
    // surface the surface by position linearises to the same thing (the shift of
    // where it is read multiplies the surface's slope, zero there: §9.4), so the
    // twins measure the gain of either.
    s.process.surface = crate::scene::SurfaceIndex::Time;
    let tau = model::workpiece_delay_s(&s);
    s.t_end_s = f64::from(passes) * tau;
    s.solver = twin_solver(tau, longest_step_s);
    Ok(s)
}

/// The twin runs' setting, whatever the scene's: fixed steps of `longest_step_s`
/// (by default the `accurate` preset's), shortened where they do not divide the pass
/// `tau_s` to the next that does (the runs are compared pass by pass on the step
/// grid, docs/model.md §8.6).
pub fn twin_solver(tau_s: f64, longest_step_s: f64) -> Solver {
    let per_pass = tau_s / longest_step_s;
    if (per_pass - per_pass.round()).abs() <= 1e-9 * per_pass {
        Solver::fixed(longest_step_s)
    } else {
        Solver::fixed(tau_s / per_pass.ceil())
    }
}

/// ζ(t) on the step grid of a run of `model` (the right-hand value at pass starts).
fn surface(scene: &Scene, model: Model) -> Result<Vec<f64>, StabilityError> {
    let h = scene.solver.step_s;
    let n = (scene.t_end_s / h).round() as usize;
    let mut out = vec![0.0; n + 1];
    let mut sim =
        Simulation::with_model(scene, model).map_err(|e| StabilityError::Twin(format!("{e}")))?;
    loop {
        let s = sim.sample();
        let k = s.t_s / h;
        let i = k.round();
        if (k - i).abs() < 1e-6 && (i as usize) <= n {
            out[i as usize] = s.surface_m;
        }
        if sim.done() {
            break;
        }
        sim.advance()
            .map_err(|e| StabilityError::Twin(format!("{e}")))?;
    }
    Ok(out)
}

/// How a set of twin runs is made.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TwinOptions {
    /// The seed's amplitude (m).
    pub seed_m: f64,
    pub passes: u32,
    /// Passes skipped before the gain is measured.
    pub skip: u32,
    /// The operating depth a0 (m); the scene's steady infeed when `None`.
    pub depth_m: Option<f64>,
    /// The runs' step, or the next shorter that divides the pass ([`twin_solver`]).
    /// At the `accurate` preset's (the default) the gains at the rightmost roots
    /// agree with runs at the `reference` preset's to about 1e-5 on the paper scenes
    /// and 1e-4 on the low-damping what-if, where the twins and the analysis differ by
    /// ten times that.
    pub longest_step_s: f64,
}

impl Default for TwinOptions {
    fn default() -> Self {
        Self {
            seed_m: SEED_M,
            passes: PASSES,
            skip: SKIP,
            depth_m: None,
            longest_step_s: Solver::ACCURATE.step_s,
        }
    }
}

/// Measures the gain per pass at each of `frequencies_hz` in `mode`, all runs in
/// parallel; the runs after `skip` passes count.
/// `progress` is told the runs finished (the base run and one per frequency).
pub fn measure(
    scene: &Scene,
    mode: Mode,
    frequencies_hz: &[f64],
    opts: &TwinOptions,
    progress: Option<&Progress>,
) -> Result<Vec<TwinRun>, StabilityError> {
    let TwinOptions {
        seed_m,
        passes,
        skip,
        ..
    } = *opts;
    let s = twin_scene(scene, mode, opts)?;
    if skip + 2 > passes {
        return Err(StabilityError::Twin(format!(
            "{passes} passes leave nothing to measure after skipping {skip}"
        )));
    }
    let process = Process::new(&s, mode, None)?;
    let mut jobs: Vec<Option<f64>> = vec![None];
    jobs.extend(frequencies_hz.iter().map(|&f| Some(f)));
    let runs = jobs::run_jobs(&jobs, progress, |job| {
        let m = sim::initial_model(&s, mode);
        let m = match *job {
            Some(f) => m.with_stock_waviness(Waviness {
                amplitude_m: seed_m,
                frequency_hz: f,
            }),
            None => m,
        };
        surface(&s, m)
    });
    let mut runs = runs.into_iter().map(|r| r.result);
    let base = runs
        .next()
        .ok_or_else(|| StabilityError::Twin("no base run".into()))??;
    let h = s.solver.step_s;
    let per_pass = (model::workpiece_delay_s(&s) / h).round() as usize;
    frequencies_hz
        .iter()
        .zip(runs)
        .map(|(&f, seeded)| {
            let seeded = seeded?;
            let w = 2.0 * PI * f;
            // One pass is a whole window: a neighbouring root, about 1/τ_p away,
            // leaks into it by sinc(π·Δf·τ_p), a few per cent of an already small
            // share.
            let dft = |x: &dyn Fn(usize) -> f64| -> Vec<Complex<f64>> {
                (0..passes as usize)
                    .map(|k| {
                        (0..per_pass)
                            .map(|i| {
                                let j = k * per_pass + i;
                                x(j) * Complex::from_polar(1.0, -w * j as f64 * h)
                            })
                            .sum::<Complex<f64>>()
                            * (2.0 / per_pass as f64)
                    })
                    .collect()
            };
            let coefficients = dft(&|j| seeded[j] - base[j]);
            // The difference is linear in the seed while the run it is taken about
            // stays near the operating point: count the passes until the base run's
            // own waviness at f reaches a tenth of the depth.
            // The seed's own response must stay small too: grown to a tenth of the
            // depth, it makes the seeded run cut a different process (at a
            // spark-out depth of 0.3 µm within ten passes).
            let own = dft(&|j| base[j]);
            let limit = LINEAR_LIMIT * process.point().depth_m;
            let linear = own
                .iter()
                .zip(&coefficients)
                .position(|(c, d)| c.norm() > limit || d.norm() > limit)
                .unwrap_or(passes as usize);
            // A base run that leaves the linear range early (a fast-growing process
            // forced by the exciter) shortens the settling instead.
            if linear < MIN_PASSES {
                return Err(StabilityError::Twin(format!(
                    "the base run's own waviness at {f:.2} Hz leaves the linear range in pass {linear}, too soon to measure"
                )));
            }
            let skip = (skip as usize).min(linear / 3);
            let (first, last) = (coefficients[skip], coefficients[linear - 1]);
            let spans = (linear - 1 - skip) as f64;
            let gain = (last.norm() / first.norm()).powf(1.0 / spans);
            // The phase that the coefficient gains per pass is the mode's offset from
            // the window's frequency: arg(c_{k+1}/c_k) = 2π·(f_mode − f)·τ_p.
            let turn: f64 = (skip..linear - 1)
                .map(|k| (coefficients[k + 1] / coefficients[k]).arg())
                .sum::<f64>()
                / spans;
            let tau = per_pass as f64 * h;
            let root = root_near(&process, f)?;
            Ok(TwinRun {
                frequency_hz: f,
                seed_m,
                passes,
                amplitude_per_pass_m: coefficients.iter().map(|c| c.norm()).collect(),
                gain_per_pass: gain,
                mode_frequency_hz: f + turn / (2.0 * PI * tau),
                skip: skip as u32,
                linear_passes: linear as u32,
                analysis_gain_per_pass: (root.re * tau).exp(),
                analysis_frequency_hz: root.frequency_hz,
                solver: s.solver.clone(),
            })
        })
        .collect()
}
