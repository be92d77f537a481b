//! Dormand–Prince 5(4) for delay-differential systems with constant delays.
//!
//! The integrator is written for this project after Hairer, Nørsett & Wanner,
//! *Solving Ordinary Differential Equations I* (2nd ed., 1993), §II.4–II.6 and their
//! code DOPRI5: seven stages with FSAL, the embedded 4th-order error estimate, the
//! 4th-order continuous extension (dense output) and PI step-size control (§IV.2).
//! Delayed values come from [`History`]: dense-output segments of the state and point
//! samples of algebraic "aux" values, both trimmed to the largest delay, so memory is
//! bounded however long the run.

mod history;

pub use history::{History, Past};

use thiserror::Error;

/// A delay-differential system `y'(t) = f(t, y(t), y(t - τ_1), …)`.
///
/// Besides the state, a system may declare `aux_dim` algebraic values (for example the
/// position of a massless contact point) that it computes from the current state and
/// the past; the solver samples them at every accepted step so that the system can
/// read them back at delayed times.
pub trait DelaySystem {
    /// Length of the state vector.
    fn dim(&self) -> usize;
    /// The constant delays, in seconds. Empty for an ODE.
    fn delays(&self) -> Vec<f64>;
    /// Whether `rhs` reads delayed *states* (not only aux values). If it does not,
    /// no dense-output segments are stored.
    fn reads_delayed_state(&self) -> bool {
        true
    }
    /// Number of algebraic values stored with the history.
    fn aux_dim(&self) -> usize {
        0
    }
    /// The right-hand side.
    fn rhs(&self, t: f64, y: &[f64], past: &Past<'_, Self>, dydt: &mut [f64]);
    /// The algebraic values at `(t, y)`.
    fn aux(&self, _t: f64, _y: &[f64], _past: &Past<'_, Self>, _out: &mut [f64]) {}
    /// `rhs` and `aux` at the same point; a system whose two share their work (as a
    /// contact solve) overrides it to do that work once.
    fn rhs_and_aux(
        &self,
        t: f64,
        y: &[f64],
        past: &Past<'_, Self>,
        dydt: &mut [f64],
        aux: &mut [f64],
    ) {
        self.rhs(t, y, past, dydt);
        self.aux(t, y, past, aux);
    }
    /// Component `i` of the initial function (the state for `t ≤ t0`).
    fn initial_state(&self, t: f64, i: usize) -> f64;
    /// Component `j` of the aux values for `t ≤ t0`.
    fn initial_aux(&self, _t: f64, _j: usize) -> f64 {
        0.0
    }
}

/// How the step size is chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StepControl {
    /// Constant step `h_s` (shortened only to land on stops and breaking points).
    Fixed { h_s: f64 },
    /// Error-controlled steps with mixed tolerance `atol + rtol·|y|`, at most `h_max_s`.
    Adaptive { rtol: f64, atol: f64, h_max_s: f64 },
}

/// Solver failures. Each names the simulated time at which it happened.
#[derive(Debug, Error, PartialEq)]
pub enum SolverError {
    #[error(
        "step size underflow at t = {t} s: the problem is too stiff or discontinuous for the tolerances"
    )]
    StepSizeUnderflow { t: f64 },
    #[error("the state is no longer finite at t = {t} s")]
    NonFinite { t: f64 },
    #[error(
        "the step at t = {t} s is longer than a delay and its fixed-point iteration did not converge; use a shorter step"
    )]
    DelayIteration { t: f64 },
}

/// Counters of the work done so far.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Stats {
    pub accepted_steps: u64,
    pub rejected_steps: u64,
    pub rhs_evaluations: u64,
}

// Butcher tableau of DOPRI5 (Hairer et al., Table II.5.2).
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
// Error weights: 5th-order minus embedded 4th-order weights.
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
// Continuous extension (Hairer's CONTD5 coefficients).
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

/// Discontinuities of the initial function propagate as breaking points `t0 + k·τ`;
/// each is one order smoother than the last, so beyond the method's order they no
/// longer hurt accuracy (Bellen & Zennaro, *Numerical Methods for DDEs*, §3.1).
const BREAKING_ORDER: u32 = 5;
/// Fixed-point iterations allowed for a step longer than a delay.
const MAX_DELAY_ITERATIONS: usize = 50;

/// The integrator together with the system it integrates and that system's past.
pub struct Dopri5<S: DelaySystem> {
    sys: S,
    control: StepControl,
    t: f64,
    y: Vec<f64>,
    k: [Vec<f64>; 7],
    y_stage: Vec<f64>,
    y_new: Vec<f64>,
    aux: Vec<f64>,
    dense: Vec<f64>,
    history: History,
    min_delay: f64,
    breaking_points: Vec<f64>,
    h: f64,
    err_old: f64,
    stats: Stats,
}

impl<S: DelaySystem> Dopri5<S> {
    /// Starts at `t0` from the initial function's value there.
    pub fn new(sys: S, t0: f64, control: StepControl) -> Result<Self, SolverError> {
        let n = sys.dim();
        let delays = sys.delays();
        let max_delay = delays.iter().copied().fold(0.0, f64::max);
        let min_delay = delays.iter().copied().fold(f64::INFINITY, f64::min);
        let mut breaking_points: Vec<f64> = delays
            .iter()
            .flat_map(|&tau| (1..=BREAKING_ORDER).map(move |k| t0 + f64::from(k) * tau))
            .collect();
        breaking_points.sort_by(f64::total_cmp);
        breaking_points.dedup();
        let y = (0..n).map(|i| sys.initial_state(t0, i)).collect();
        let h = match control {
            StepControl::Fixed { h_s } => h_s,
            StepControl::Adaptive { h_max_s, .. } => (1e-3 * h_max_s).max(1e-12),
        };
        let history = History::new(t0, n, sys.aux_dim(), max_delay);
        let mut solver = Self {
            control,
            t: t0,
            y,
            k: std::array::from_fn(|_| vec![0.0; n]),
            y_stage: vec![0.0; n],
            y_new: vec![0.0; n],
            aux: vec![0.0; sys.aux_dim()],
            dense: vec![0.0; 5 * n],
            history,
            min_delay,
            breaking_points,
            h,
            err_old: 1e-4,
            stats: Stats::default(),
            sys,
        };
        solver.restart()?;
        Ok(solver)
    }

    /// Re-evaluates the derivative and aux values at the current point. Call it after
    /// changing the system (a new pass, a new set depth), since the FSAL derivative
    /// of the last step belongs to the old system.
    pub fn restart(&mut self) -> Result<(), SolverError> {
        // A changed system may have other delays: the history keeps the longest span
        // asked for, so that nothing a delay can reach is dropped.
        let delays = self.sys.delays();
        self.history
            .widen(delays.iter().copied().fold(0.0, f64::max));
        self.min_delay = delays.iter().copied().fold(f64::INFINITY, f64::min);
        let past = Past::new(&self.sys, &self.history, None);
        self.sys
            .rhs_and_aux(self.t, &self.y, &past, &mut self.k[0], &mut self.aux);
        self.stats.rhs_evaluations += 1;
        self.history.record_aux(self.t, &self.aux);
        if self.k[0].iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(SolverError::NonFinite { t: self.t })
        }
    }

    /// Replaces the current state, as an impulse would (the past stays as it was).
    pub fn set_state(&mut self, y: &[f64]) -> Result<(), SolverError> {
        self.y.copy_from_slice(y);
        self.restart()
    }

    pub fn t(&self) -> f64 {
        self.t
    }
    pub fn y(&self) -> &[f64] {
        &self.y
    }
    /// The derivative at the current point.
    pub fn dydt(&self) -> &[f64] {
        &self.k[0]
    }
    pub fn system(&self) -> &S {
        &self.sys
    }
    /// Mutable access to the system; call [`Dopri5::restart`] after a change.
    pub fn system_mut(&mut self) -> &mut S {
        &mut self.sys
    }
    pub fn stats(&self) -> Stats {
        self.stats
    }
    /// The past as the system sees it, for evaluating outputs at the current point.
    pub fn past(&self) -> Past<'_, S> {
        Past::new(&self.sys, &self.history, None)
    }
    /// Memory held by the history, in stored `f64` values.
    pub fn history_len(&self) -> usize {
        self.history.stored_values()
    }
    /// The state at `t` in the past (or the initial function before `t0`).
    pub fn state_at(&self, t: f64, i: usize) -> f64 {
        self.past().state(t, i)
    }

    /// Takes one accepted step, landing exactly on `t_stop` if it is within reach.
    pub fn step(&mut self, t_stop: f64) -> Result<(), SolverError> {
        let n = self.y.len();
        loop {
            let h_wanted = match self.control {
                StepControl::Fixed { h_s } => h_s,
                StepControl::Adaptive { h_max_s, .. } => self.h.min(h_max_s),
            };
            // Aux values are sampled only at step ends, so a step must not reach past
            // the newest sample when read back one delay later.
            let h_wanted = if self.sys.aux_dim() > 0 {
                h_wanted.min(self.min_delay)
            } else {
                h_wanted
            };
            let target = self.next_target(t_stop);
            let lands = self.t + h_wanted * (1.0 + 1e-9) >= target;
            let h = if lands { target - self.t } else { h_wanted };
            if h <= 1e-14 * self.t.abs().max(1.0) {
                return Err(SolverError::StepSizeUnderflow { t: self.t });
            }

            self.attempt(h)?;

            let err = match self.control {
                StepControl::Fixed { .. } => 0.0,
                StepControl::Adaptive { rtol, atol, .. } => self.error_norm(h, rtol, atol),
            };
            if !err.is_finite() || self.y_new.iter().any(|v| !v.is_finite()) {
                if matches!(self.control, StepControl::Fixed { .. }) {
                    return Err(SolverError::NonFinite { t: self.t });
                }
                self.h = 0.25 * h;
                self.stats.rejected_steps += 1;
                continue;
            }
            if err > 1.0 {
                // Step rejected: shrink without the PI memory (Hairer's DOPRI5).
                self.h = h / (err.powf(0.17) / 0.9).min(5.0);
                self.stats.rejected_steps += 1;
                continue;
            }

            // Step accepted.
            let t_new = if lands { target } else { self.t + h };
            if self.sys.reads_delayed_state() {
                let mut dense = std::mem::take(&mut self.dense);
                self.dense_coefficients(h, &mut dense);
                self.history.push_segment(self.t, h, &dense);
                self.dense = dense;
            }
            self.t = t_new;
            std::mem::swap(&mut self.y, &mut self.y_new);
            self.k.swap(0, 6);
            self.history.record_aux(self.t, &self.aux);
            self.history.trim(self.t);
            self.stats.accepted_steps += 1;
            if lands {
                while self.breaking_points.first().is_some_and(|&b| b <= self.t) {
                    self.breaking_points.remove(0);
                }
            }
            if let StepControl::Adaptive { .. } = self.control {
                // PI controller, β = 0.04 (Hairer et al., §IV.2, eq. 2.43c).
                let fac =
                    (err.max(1e-10).powf(0.17) / self.err_old.powf(0.04) / 0.9).clamp(0.2, 10.0);
                self.err_old = err.max(1e-4);
                if !lands || h >= h_wanted * 0.999 {
                    self.h = h / fac;
                }
            }
            debug_assert_eq!(self.y.len(), n);
            return Ok(());
        }
    }

    fn next_target(&self, t_stop: f64) -> f64 {
        self.breaking_points
            .iter()
            .copied()
            .find(|&b| b > self.t * (1.0 + 1e-15) + 1e-15)
            .map_or(t_stop, |b| b.min(t_stop))
    }

    /// Computes the stages of a step of size `h` into `k[1..7]` and `y_new`. When the
    /// step is longer than a delay, the delayed values inside the step come from the
    /// step's own dense output, iterated to a fixed point.
    fn attempt(&mut self, h: f64) -> Result<(), SolverError> {
        let iterate = self.sys.reads_delayed_state() && h > self.min_delay;
        let mut provisional: Option<history::Segment> = None;
        for _ in 0..MAX_DELAY_ITERATIONS {
            self.stages(h, provisional.as_ref());
            if !iterate {
                return Ok(());
            }
            let mut coefficients = vec![0.0; 5 * self.y.len()];
            self.dense_coefficients(h, &mut coefficients);
            let segment = history::Segment {
                t: self.t,
                h,
                coefficients,
            };
            let converged = provisional.as_ref().is_some_and(|old| {
                old.coefficients
                    .iter()
                    .zip(&segment.coefficients)
                    .all(|(a, b)| (a - b).abs() <= 1e-14 * (1.0 + a.abs()))
            });
            provisional = Some(segment);
            if converged {
                return Ok(());
            }
        }
        Err(SolverError::DelayIteration { t: self.t })
    }

    fn stages(&mut self, h: f64, provisional: Option<&history::Segment>) {
        let (t, n) = (self.t, self.y.len());
        let past = Past::new(&self.sys, &self.history, provisional);
        let (k0, rest) = self.k.split_at_mut(1);
        let [k2, k3, k4, k5, k6, k7] = rest else {
            unreachable!("seven stages")
        };
        // PERF: slicing everything to `n` first lets the loops run without bounds checks.
        let (k1, k2, k3, k4, k5, k6, k7) = (
            &k0[0][..n],
            &mut k2[..n],
            &mut k3[..n],
            &mut k4[..n],
            &mut k5[..n],
            &mut k6[..n],
            &mut k7[..n],
        );
        let (y, ys, yn) = (&self.y[..n], &mut self.y_stage[..n], &mut self.y_new[..n]);
        let aux = &mut self.aux;
        let sys = &self.sys;
        for i in 0..n {
            ys[i] = y[i] + h * A21 * k1[i];
        }
        sys.rhs(t + C2 * h, ys, &past, k2);
        for i in 0..n {
            ys[i] = y[i] + h * (A31 * k1[i] + A32 * k2[i]);
        }
        sys.rhs(t + C3 * h, ys, &past, k3);
        for i in 0..n {
            ys[i] = y[i] + h * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i]);
        }
        sys.rhs(t + C4 * h, ys, &past, k4);
        for i in 0..n {
            ys[i] = y[i] + h * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i]);
        }
        sys.rhs(t + C5 * h, ys, &past, k5);
        for i in 0..n {
            ys[i] =
                y[i] + h * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i] + A65 * k5[i]);
        }
        sys.rhs(t + h, ys, &past, k6);
        for i in 0..n {
            yn[i] =
                y[i] + h * (A71 * k1[i] + A73 * k3[i] + A74 * k4[i] + A75 * k5[i] + A76 * k6[i]);
        }
        // The last stage is the next step's first (FSAL) and its aux values are the
        // ones recorded if the step is accepted.
        sys.rhs_and_aux(t + h, yn, &past, k7, aux);
        self.stats.rhs_evaluations += 6;
    }

    /// RMS norm of the embedded error estimate, scaled by `atol + rtol·max(|y|, |y_new|)`.
    fn error_norm(&self, h: f64, rtol: f64, atol: f64) -> f64 {
        let k = &self.k;
        let sum: f64 = (0..self.y.len())
            .map(|i| {
                let e = h
                    * (E1 * k[0][i]
                        + E3 * k[2][i]
                        + E4 * k[3][i]
                        + E5 * k[4][i]
                        + E6 * k[5][i]
                        + E7 * k[6][i]);
                let scale = atol + rtol * self.y[i].abs().max(self.y_new[i].abs());
                (e / scale).powi(2)
            })
            .sum();
        (sum / self.y.len() as f64).sqrt()
    }

    /// The five coefficient vectors of the continuous extension of the step just
    /// computed (Hairer's CONTD5), laid out one after another in `c`.
    fn dense_coefficients(&self, h: f64, c: &mut [f64]) {
        let n = self.y.len();
        let k = &self.k;
        for i in 0..n {
            let dy = self.y_new[i] - self.y[i];
            let bspl = h * k[0][i] - dy;
            c[i] = self.y[i];
            c[n + i] = dy;
            c[2 * n + i] = bspl;
            c[3 * n + i] = dy - h * k[6][i] - bspl;
            c[4 * n + i] = h
                * (D1 * k[0][i]
                    + D3 * k[2][i]
                    + D4 * k[3][i]
                    + D5 * k[4][i]
                    + D6 * k[5][i]
                    + D7 * k[6][i]);
        }
    }
}
