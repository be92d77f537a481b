//! Amplitude–frequency response of the idle spindle at the contact point (Fig. 7),
//! computed twice: by a time-domain sweep of the full model and from the complex
//! receptance of the same M, C, K, G.

use std::f64::consts::PI;

use serde::Serialize;
use thiserror::Error;

use crate::model::{Axis, Model, NQ, TestForce, Vec8};
use crate::scene::Scene;
use crate::sim::{Progress, step_control};
use crate::solver::{Dopri5, SolverError};

#[derive(Debug, Error, PartialEq)]
pub enum FrfError {
    #[error(
        "the frequency response needs an idle machine: set process.in_contact = false (as scenes/idle-spindle.toml does)"
    )]
    NotIdle,
    #[error("frequencies must be positive and finite, got {0} Hz")]
    BadFrequency(f64),
    #[error("sweep at {freq_hz} Hz failed")]
    Solver {
        freq_hz: f64,
        #[source]
        source: SolverError,
    },
}

#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct FrfPoint {
    pub freq_hz: f64,
    pub amp_sweep_m_per_n: f64,
    pub amp_modal_m_per_n: f64,
}

#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Frf {
    pub points: Vec<FrfPoint>,
    pub peak_sweep_hz: f64,
    pub peak_modal_hz: f64,
}

/// Shortest measuring window; each window is a whole number of forcing periods.
const WINDOW_S: f64 = 0.05;
/// The sweep amplitude is taken once two successive windows agree this closely.
const STEADY_REL: f64 = 1e-7;
/// Samples of the response per period in each window.
const SAMPLES_PER_PERIOD: f64 = 32.0;
/// Give up waiting for a steady state after this much simulated time.
const MAX_SETTLE_S: f64 = 20.0;

/// `1 Hz .. to_hz` in steps, as the command line asks for it.
pub fn frequency_grid(from_hz: f64, to_hz: f64, step_hz: f64) -> Result<Vec<f64>, FrfError> {
    for f in [from_hz, to_hz, step_hz] {
        if !(f.is_finite() && f > 0.0) {
            return Err(FrfError::BadFrequency(f));
        }
    }
    let n = ((to_hz - from_hz) / step_hz + 1e-9).floor().max(0.0) as usize;
    Ok((0..=n).map(|i| from_hz + i as f64 * step_hz).collect())
}

/// The response at the wheel's contact point along `axis` to a unit harmonic force
/// there, at each frequency, on `threads` threads; `progress` is told the
/// frequencies done.
pub fn frequency_response(
    scene: &Scene,
    axis: Axis,
    freqs_hz: &[f64],
    threads: usize,
    progress: Option<&Progress>,
) -> Result<Frf, FrfError> {
    if scene.process.in_contact {
        return Err(FrfError::NotIdle);
    }
    if let Some(&f) = freqs_hz.iter().find(|f| !(f.is_finite() && **f > 0.0)) {
        return Err(FrfError::BadFrequency(f));
    }
    let model = Model::new(scene, scene.mode);
    let port = match axis {
        Axis::X => model.structure().wheel_x,
        Axis::Z => model.structure().wheel_z,
    };
    let threads = threads.clamp(1, freqs_hz.len().max(1));
    let chunk = freqs_hz.len().div_ceil(threads).max(1);
    let done = std::sync::atomic::AtomicUsize::new(0);
    let total = freqs_hz.len() as f64;
    let sweep: Vec<Result<f64, FrfError>> = std::thread::scope(|scope| {
        let handles: Vec<_> = freqs_hz
            .chunks(chunk)
            .map(|part| {
                let done = &done;
                scope.spawn(move || {
                    part.iter()
                        .map(|&f| {
                            let amplitude = sweep_amplitude(scene, axis, f);
                            let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                            if let Some(p) = progress {
                                p.report(n as f64, total);
                            }
                            amplitude
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        // A worker that panicked is a bug: re-raise it rather than lose its points.
        handles
            .into_iter()
            .flat_map(|h| {
                h.join()
                    .unwrap_or_else(|panic| std::panic::resume_unwind(panic))
            })
            .collect()
    });
    let mut points = Vec::with_capacity(freqs_hz.len());
    for (&freq_hz, amp) in freqs_hz.iter().zip(sweep) {
        points.push(FrfPoint {
            freq_hz,
            amp_sweep_m_per_n: amp?,
            amp_modal_m_per_n: model.structure().receptance(freq_hz, &port, &port).norm(),
        });
    }
    Ok(Frf {
        peak_sweep_hz: peak(&points, |p| p.amp_sweep_m_per_n),
        peak_modal_hz: peak(&points, |p| p.amp_modal_m_per_n),
        points,
    })
}

/// Steady-state amplitude per newton at `f_hz`, from the full nonlinear model run
/// from rest with the unbalance and the exciter off. The amplitude is the first
/// Fourier coefficient over whole periods, taken once successive windows agree.
pub fn sweep_amplitude(scene: &Scene, axis: Axis, f_hz: f64) -> Result<f64, FrfError> {
    let model = Model::new(scene, scene.mode).driven_by(TestForce {
        axis,
        amplitude_n: 1.0,
        frequency_hz: f_hz,
    });
    let port = match axis {
        Axis::X => model.structure().wheel_x,
        Axis::Z => model.structure().wheel_z,
    };
    let err = |source| FrfError::Solver {
        freq_hz: f_hz,
        source,
    };
    let mut solver = Dopri5::new(model, 0.0, step_control(scene)).map_err(err)?;
    solver.keep_dense_output();
    let periods = (WINDOW_S * f_hz).ceil().max(1.0);
    let window = periods / f_hz;
    let omega = 2.0 * PI * f_hz;
    // The response at equally spaced times of each window (a whole number of periods),
    // read from the dense output: the rectangle rule is exact for the first Fourier
    // coefficient of a periodic signal sampled so (to aliasing of the 32nd harmonic),
    // whatever steps the solver took.
    let samples = (SAMPLES_PER_PERIOD * periods) as u64;
    let dt = window / samples as f64;
    let mut y = vec![0.0; solver.y().len()];
    let mut previous = f64::NAN;
    let mut k = 0u64;
    loop {
        let end = (k + 1) as f64 * window;
        let (mut sin_sum, mut cos_sum) = (0.0, 0.0);
        for j in 0..samples {
            let t = k as f64 * window + j as f64 * dt;
            while solver.t() < t {
                solver.step(end).map_err(err)?;
            }
            solver.interpolate(t, &mut y).map_err(err)?;
            let x = port.dot(&Vec8::from_column_slice(&y[..NQ]));
            sin_sum += x * (omega * t).sin();
            cos_sum += x * (omega * t).cos();
        }
        k += 1;
        let amplitude = 2.0 / samples as f64 * sin_sum.hypot(cos_sum);
        if (amplitude - previous).abs() <= STEADY_REL * amplitude || end >= MAX_SETTLE_S {
            return Ok(amplitude);
        }
        previous = amplitude;
    }
}

/// Frequency of the largest amplitude, refined by a parabola through its neighbours.
pub fn peak(points: &[FrfPoint], amp: impl Fn(&FrfPoint) -> f64) -> f64 {
    let Some((i, _)) = points
        .iter()
        .enumerate()
        .max_by(|a, b| amp(a.1).total_cmp(&amp(b.1)))
    else {
        return f64::NAN;
    };
    if i == 0 || i + 1 == points.len() {
        return points[i].freq_hz;
    }
    let (a, b, c) = (amp(&points[i - 1]), amp(&points[i]), amp(&points[i + 1]));
    let h = points[i + 1].freq_hz - points[i].freq_hz;
    let denom = a - 2.0 * b + c;
    if denom == 0.0 {
        points[i].freq_hz
    } else {
        points[i].freq_hz + 0.5 * h * (a - c) / denom
    }
}

/// One complex value of a receptance (m/N), with its magnitude and phase (degrees,
/// −180 … 180), as a modal-test tool tabulates it.
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct Receptance {
    pub re_m_per_n: f64,
    pub im_m_per_n: f64,
    pub magnitude_m_per_n: f64,
    pub phase_deg: f64,
}

impl From<nalgebra::Complex<f64>> for Receptance {
    fn from(h: nalgebra::Complex<f64>) -> Self {
        Self {
            re_m_per_n: h.re,
            im_m_per_n: h.im,
            magnitude_m_per_n: h.norm(),
            phase_deg: h.arg().to_degrees(),
        }
    }
}

/// The relative receptance between wheel and workpiece at one frequency: the
/// relative displacement (wheel − workpiece) along `x` or `z` per unit force pair
/// (on the wheel, and its reaction on the workpiece) along `x` or `z`. `xz` is the
/// x displacement under a z force.
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct RelativePoint {
    pub freq_hz: f64,
    pub xx: Receptance,
    pub zz: Receptance,
    pub xz: Receptance,
    pub zx: Receptance,
}

/// The structure's relative receptance between wheel and workpiece at `freqs_hz`
/// in `mode` (table blocked or released), from its M, C, K and, at the wheel's
/// speed, G: the loop the grinding force closes, to lay over an impact test
/// between wheel and workpiece.
pub fn relative_receptance(
    scene: &Scene,
    mode: crate::scene::Mode,
    freqs_hz: &[f64],
) -> Vec<RelativePoint> {
    let s = crate::model::Structure::new(scene, mode);
    let (x, z) = (s.wheel_x - s.work_x, s.wheel_z - s.work_z);
    freqs_hz
        .iter()
        .map(|&f| RelativePoint {
            freq_hz: f,
            xx: s.receptance(f, &x, &x).into(),
            zz: s.receptance(f, &z, &z).into(),
            xz: s.receptance(f, &z, &x).into(),
            zx: s.receptance(f, &x, &z).into(),
        })
        .collect()
}
