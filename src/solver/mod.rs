//! Dormand–Prince 5(4) for delay-differential systems with constant delays.
//!
//! The integrator is written for this project after Hairer, Nørsett & Wanner,
//! *Solving Ordinary Differential Equations I* (2nd ed., 1993), §II.4–II.6 and their
//! code DOPRI5: seven stages with FSAL, the embedded 4th-order error estimate, the
//! 4th-order continuous extension (dense output) and PI step-size control (§IV.2).
//! Delayed values come from [`History`]: dense-output segments of the state and point
//! samples of algebraic "aux" values, both trimmed to the largest delay, so memory is
//! bounded however long the run.
//!
//! Discontinuities are stepped onto, never across (Bellen & Zennaro, *Numerical
//! Methods for Delay Differential Equations*, 2003, ch. 4):
//! * every restart (the start, and each change the caller makes to the system) records
//!   both one-sided aux values; where a value jumps by more than the system's
//!   tolerance, its image one delay later (for each delay that reads it) becomes a
//!   breaking point, and so on from each breaking point reached. Delayed aux values
//!   do not smooth out as delayed states do, so this goes on for the whole run;
//! * sign changes of the system's event functions (loss and regain of contact) are
//!   located on the dense output and stepped onto; their kinks propagate to
//!   [`KINK_GENERATIONS`] delays;
//! * delays that read the state have the classical breaking points `t0 + k·τ`,
//!   `k ≤ 5`, each one order smoother than the last.

mod breaking;
mod history;
mod tableau;

pub use breaking::{KINK_GENERATIONS, MAX_PENDING};
pub use history::{History, Past, Side};

use breaking::{
    AUX_JUMP_NODES, BREAKING_ORDER, BreakingPoint, BreakingPoints, EVENT_GRADING, EVENT_WEIGHT,
    KINK_WEIGHT_FACTOR, REFINED_JUMP_WEIGHT,
};
use tableau::*;

use thiserror::Error;

/// What a delay reads one delay back.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reads {
    /// The state (from the dense output).
    State,
    /// The aux value with this index.
    Aux(usize),
}

/// A constant delay and what it reads.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Delay {
    pub tau_s: f64,
    pub reads: Reads,
}

/// A delay-differential system `y'(t) = f(t, y(t), y(t - τ_1), …)`.
///
/// Besides the state, a system may declare `aux_dim` algebraic values (for example the
/// position of a massless contact point) that it computes from the current state and
/// the past; the solver samples them at every accepted step so that the system can
/// read them back at delayed times.
pub trait DelaySystem {
    /// Length of the state vector.
    fn dim(&self) -> usize;
    /// The constant delays. Empty for an ODE.
    fn delays(&self) -> Vec<Delay>;
    /// Whether `rhs` reads delayed *states* (not only aux values). If it does not,
    /// no dense-output segments are stored.
    fn reads_delayed_state(&self) -> bool {
        true
    }
    /// Number of algebraic values stored with the history.
    fn aux_dim(&self) -> usize {
        0
    }
    /// `(of, into)` pairs: the history keeps aux value `into` as the running integral
    /// of aux value `of` (what `aux` writes there is replaced), so that the mean of
    /// `of` over a window is the difference of two reads, exact for any window. Its
    /// initial function must be the integral of `of`'s, so that the two meet at `t0`.
    fn aux_integrals(&self) -> Vec<(usize, usize)> {
        Vec::new()
    }
    /// A jump in aux value `j` up to this size is not propagated as a breaking point
    /// (its images cost less than the solver's error).
    fn aux_jump_tolerance(&self, _j: usize) -> f64 {
        0.0
    }
    /// The right-hand side.
    fn rhs(&self, t: f64, y: &[f64], past: &Past<'_, Self>, dydt: &mut [f64]);
    /// The algebraic values at `(t, y)`.
    fn aux(&self, _t: f64, _y: &[f64], _past: &Past<'_, Self>, _out: &mut [f64]) {}
    /// `rhs`, `aux` and `events` at the same point; a system whose three share their
    /// work (as a contact solve) overrides it to do that work once.
    fn rhs_and_aux(
        &self,
        t: f64,
        y: &[f64],
        past: &Past<'_, Self>,
        dydt: &mut [f64],
        aux: &mut [f64],
        events: &mut [f64],
    ) {
        self.rhs(t, y, past, dydt);
        self.aux(t, y, past, aux);
        self.events(t, y, past, events);
    }
    /// Number of event functions: where one changes sign, the right-hand side has a
    /// kink or a jump (for example loss of contact), so the solver steps onto it.
    fn event_dim(&self) -> usize {
        0
    }
    /// The event functions at `(t, y)`.
    fn events(&self, _t: f64, _y: &[f64], _past: &Past<'_, Self>, _out: &mut [f64]) {}
    /// Whether the right-hand side is weakly singular where event `i` changes sign
    /// (as the contact law is where contact begins), so that the steps are graded
    /// towards and away from it and from its first image one delay later
    /// ([`EVENT_GRADING`]); a plain kink is only stepped onto.
    fn event_is_singular(&self, _i: usize) -> bool {
        true
    }
    /// Called before the stages of a step of size `h` from `t`, which are evaluated at
    /// `t + c·h` for each of `nodes` (computed so): a system may prepare what depends
    /// on time alone for those times (the phases of periodic forces).
    fn step_begins(&mut self, _t: f64, _h: f64, _nodes: &[f64]) {}
    /// Called after each accepted step with its end point and aux values, and at each
    /// restart with the right-hand values: a system with a memory of its own (a
    /// surface profile) updates it here, so that every stage of a step reads the
    /// memory as the last accepted step left it.
    fn accepted(&mut self, _t: f64, _y: &[f64], _aux: &[f64]) {}
    /// Component `i` of the initial function (the state for `t ≤ t0`).
    fn initial_state(&self, t: f64, i: usize) -> f64;
    /// Component `j` of the aux values for `t < t0`.
    fn initial_aux(&self, _t: f64, _j: usize) -> f64 {
        0.0
    }
}

/// How the step size is chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StepControl {
    /// Constant step `h_s` on the grid `t0 + k·h_s`; a step that meets a stop or a
    /// breaking point is split there, and the grid goes on after it.
    Fixed { h_s: f64 },
    /// Error-controlled steps with mixed tolerance `atol + rtol·|y|`, at most `h_max_s`.
    Adaptive { rtol: f64, atol: f64, h_max_s: f64 },
}

impl StepControl {
    /// The step the control aims at: the fixed step or the largest adaptive one.
    fn nominal_step_s(self) -> f64 {
        match self {
            StepControl::Fixed { h_s } => h_s,
            StepControl::Adaptive { h_max_s, .. } => h_max_s,
        }
    }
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
    #[error(
        "no dense output to read at t = {t} s: it is kept only after keep_dense_output(), inside the last step"
    )]
    NoDenseOutput { t: f64 },
}

/// Where an accepted step ended, and what the caller must do before the next
/// (after diffsol's `OdeSolverStopReason`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepOutcome {
    /// Inside smooth ground: step on.
    Internal,
    /// On a breaking point before the stop (a delayed discontinuity, or a located
    /// loss or regain of contact): [`Dopri5::take_breaking_point`] takes its
    /// right-hand side, so that a sample can see both sides (the next step takes it
    /// otherwise).
    BreakingPoint,
    /// On the stop asked for; a breaking point may lie there too.
    Stop { breaking_point: bool },
}

/// Counters of the work done so far.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Stats {
    pub accepted_steps: u64,
    pub rejected_steps: u64,
    pub rhs_evaluations: u64,
    /// Breaking points stepped onto.
    pub breaking_points: u64,
    /// Breaking points not stepped onto because more than [`MAX_PENDING`] were
    /// pending (the weakest are dropped).
    pub dropped_breaking_points: u64,
    /// Sign changes of the event functions located and stepped onto.
    pub events: u64,
    /// Delayed reads of the past (state components and aux values).
    pub history_reads: u64,
}

/// Two times closer than this fraction of the nominal step are taken as one.
const SNAP: f64 = 1e-6;
/// Fixed-point iterations allowed for a step longer than a delay.
const MAX_DELAY_ITERATIONS: usize = 50;
/// Illinois iterations allowed to locate an event.
const MAX_EVENT_ITERATIONS: usize = 100;

/// The integrator together with the system it integrates and that system's past.
#[derive(Debug)]
pub struct Dopri5<S: DelaySystem> {
    sys: S,
    control: StepControl,
    t0: f64,
    t: f64,
    y: Vec<f64>,
    k: [Vec<f64>; 7],
    y_stage: Vec<f64>,
    y_new: Vec<f64>,
    aux: Vec<f64>,
    /// Aux values inside a step (see [`AUX_JUMP_NODES`]).
    aux_inside: Vec<f64>,
    /// The next accepted step samples the aux values inside it too.
    sample_inside_next_step: bool,
    /// Scratch dense output of the step being tried (for locating events).
    dense: Vec<f64>,
    /// Whether `dense` holds the coefficients of the step just tried.
    dense_is_current: bool,
    /// Keep the continuous extension of each accepted step for [`Dopri5::interpolate`].
    dense_output: bool,
    /// The last accepted step and its continuous extension (with `dense_output`, or
    /// for systems that read delayed states).
    last_step: history::Segment,
    history: History,
    delays: Vec<Delay>,
    min_delay: f64,
    breaking_points: BreakingPoints,
    /// The breaking point the solver stands on while the right-hand side there is
    /// still the left-hand one (the next step or a restart takes the right side).
    landed: Option<BreakingPoint>,
    /// Fixed steps: the index of the last grid point reached.
    grid_index: u64,
    /// Event functions at the current point, at the end of the step being tried, and
    /// a scratch copy; the sign each has on the current interval.
    events: Vec<f64>,
    events_new: Vec<f64>,
    events_scratch: Vec<f64>,
    events_middle: Vec<f64>,
    /// The event functions at the start of the step before, its size, and whether the
    /// solver restarted since (the three values then lie on different pieces).
    events_before: Vec<f64>,
    h_before: f64,
    restarted_since_step: bool,
    event_positive: Vec<bool>,
    h: f64,
    err_old: f64,
    stats: Stats,
}

impl<S: DelaySystem> Dopri5<S> {
    /// Starts at `t0` from the initial function's value there.
    pub fn new(sys: S, t0: f64, control: StepControl) -> Result<Self, SolverError> {
        let n = sys.dim();
        let delays = sys.delays();
        let max_delay = delays.iter().map(|d| d.tau_s).fold(0.0, f64::max);
        let mut stats = Stats::default();
        let mut breaking_points = BreakingPoints::default();
        let snap = SNAP * control.nominal_step_s();
        for d in delays.iter().filter(|d| d.reads == Reads::State) {
            for k in 1..=BREAKING_ORDER {
                let b = BreakingPoint {
                    t: t0 + f64::from(k) * d.tau_s,
                    weight: f64::INFINITY,
                    kink_generations: 0,
                    event: None,
                    singular: false,
                };
                if breaking_points.insert(b, snap) {
                    stats.dropped_breaking_points += 1;
                }
            }
        }
        let y = (0..n).map(|i| sys.initial_state(t0, i)).collect();
        let h = match control {
            StepControl::Fixed { h_s } => h_s,
            StepControl::Adaptive { h_max_s, .. } => (1e-3 * h_max_s).max(1e-12),
        };
        let (m, ne) = (sys.aux_dim(), sys.event_dim());
        let mut history = History::new(t0, n, m, max_delay);
        for (of, into) in sys.aux_integrals() {
            history.integrate(of, into);
        }
        // The initial function is the left-hand value at t0; the restart below adds
        // the right-hand one.
        let initial_aux: Vec<f64> = (0..m).map(|j| sys.initial_aux(t0, j)).collect();
        history.record_left(t0, &initial_aux);
        let mut solver = Self {
            control,
            t0,
            t: t0,
            y,
            k: std::array::from_fn(|_| vec![0.0; n]),
            y_stage: vec![0.0; n],
            y_new: vec![0.0; n],
            aux: vec![0.0; m],
            aux_inside: vec![0.0; m],
            sample_inside_next_step: false,
            dense: vec![0.0; 5 * n],
            dense_is_current: false,
            dense_output: false,
            last_step: history::Segment {
                t: t0,
                h: 0.0,
                coefficients: vec![0.0; 5 * n],
            },
            history,
            min_delay: f64::INFINITY,
            delays,
            breaking_points,
            landed: None,
            grid_index: 0,
            events: vec![0.0; ne],
            events_new: vec![0.0; ne],
            events_scratch: vec![0.0; ne],
            events_middle: vec![0.0; ne],
            events_before: vec![0.0; ne],
            h_before: h,
            restarted_since_step: true,
            event_positive: vec![false; ne],
            h,
            err_old: 1e-4,
            stats,
            sys,
        };
        solver.restart()?;
        Ok(solver)
    }

    fn snap(&self) -> f64 {
        SNAP * self.control.nominal_step_s()
    }

    /// Takes the right-hand side at the current point: re-evaluates the derivative and
    /// the aux values there and records the aux values as the right-hand limit. Call
    /// it after changing the system (a new pass, a new set depth), since the FSAL
    /// derivative of the last step belongs to the old system. Each aux value that
    /// jumps here makes its images one delay later breaking points.
    pub fn restart(&mut self) -> Result<(), SolverError> {
        // A changed system may have other delays: the history keeps the longest span
        // asked for, so that nothing a delay can reach is dropped.
        self.delays = self.sys.delays();
        self.history
            .widen(self.delays.iter().map(|d| d.tau_s).fold(0.0, f64::max));
        self.min_delay = self
            .delays
            .iter()
            .map(|d| d.tau_s)
            .fold(f64::INFINITY, f64::min);
        self.take_breaking_point()
    }

    /// [`Dopri5::restart`] for a system whose delays are unchanged, on a breaking
    /// point the solver has stepped onto (or where the system's right-hand side
    /// changed in itself): the right-hand limits, without asking the system for its
    /// delays again (which allocates, and a run meets hundreds of these).
    pub fn take_breaking_point(&mut self) -> Result<(), SolverError> {
        let past = Past::new(&self.sys, &self.history, None, Side::Right);
        self.sys.rhs_and_aux(
            self.t,
            &self.y,
            &past,
            &mut self.k[0],
            &mut self.aux,
            &mut self.events,
        );
        self.stats.rhs_evaluations += 1;
        self.restarted_since_step = true;
        if !self.events.is_empty() {
            // The event just stepped onto sits at zero: it keeps the sign it was given
            // on landing. The others take the sign of their right-hand value.
            let crossed = self.landed.and_then(|b| b.event);
            for (i, (e, positive)) in self
                .events
                .iter()
                .zip(self.event_positive.iter_mut())
                .enumerate()
            {
                if Some(i) != crossed {
                    *positive = *e > 0.0;
                }
            }
        }
        let landed = self.landed.take();
        let snap = self.snap();
        let t = self.t;
        // The right-hand values start what the next step's end continues.
        self.sys.accepted(t, &self.y, &self.aux);
        let left = self.history.record_right(t, &self.aux);
        let mut jumped = false;
        for d in &self.delays {
            let Reads::Aux(j) = d.reads else { continue };
            let (jump, scale) = left.map_or((0.0, 0.0), |l| {
                (
                    (self.aux[j] - l[j]).abs(),
                    self.aux[j].abs().max(l[j].abs()),
                )
            });
            // Below the system's tolerance, or at rounding level, a jump is none.
            let tolerance = self.sys.aux_jump_tolerance(j).max(1e-12 * scale);
            let image = if jump > tolerance {
                jumped |= jump > REFINED_JUMP_WEIGHT * tolerance;
                // The delayed read jumps there, so the derivative jumps too and comes
                // back smoother: follow it as a kink for a few generations.
                Some(BreakingPoint {
                    t: t + d.tau_s,
                    weight: jump / tolerance,
                    kink_generations: KINK_GENERATIONS,
                    event: None,
                    singular: false,
                })
            } else {
                landed
                    .filter(|b| b.kink_generations > 0)
                    .map(|b| BreakingPoint {
                        t: t + d.tau_s,
                        weight: KINK_WEIGHT_FACTOR * b.weight,
                        kink_generations: b.kink_generations - 1,
                        event: None,
                        // The singularity itself comes back one delay later; past
                        // that it is weaker by the process gain each time.
                        singular: b.singular && b.kink_generations == KINK_GENERATIONS,
                    })
            };
            if let Some(b) = image {
                if self.breaking_points.insert(b, snap) {
                    self.stats.dropped_breaking_points += 1;
                }
                if b.singular {
                    let h = self.control.nominal_step_s();
                    for k in 1..=EVENT_GRADING {
                        let d = h * 0.5f64.powi(k);
                        self.breaking_points.insert_mesh(b.t - d);
                        self.breaking_points.insert_mesh(b.t + d);
                    }
                }
            }
        }
        // The next step adds aux samples inside it (see [`AUX_JUMP_NODES`]).
        self.sample_inside_next_step |= jumped;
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
    /// The derivative at the current point (its left-hand value on a breaking point
    /// not yet restarted from).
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
        Stats {
            history_reads: self.history.reads(),
            ..self.stats
        }
    }
    /// The past as the system sees it at the current point: on a breaking point not
    /// yet restarted from, as the step that ended there saw it (left-hand limits).
    pub fn past(&self) -> Past<'_, S> {
        let side = if self.landed.is_some() {
            Side::Left
        } else {
            Side::Right
        };
        Past::new(&self.sys, &self.history, None, side)
    }
    /// Keeps the continuous extension of every accepted step from now on, for
    /// [`Dopri5::interpolate`] (it costs a few percent).
    pub fn keep_dense_output(&mut self) {
        self.dense_output = true;
    }
    /// The state at `t` inside the last accepted step, from its continuous extension
    /// (exactly the step's end value at its end); needs [`Dopri5::keep_dense_output`]
    /// unless the system reads delayed states.
    pub fn interpolate(&self, t: f64, out: &mut [f64]) -> Result<(), SolverError> {
        if t == self.t {
            out.copy_from_slice(&self.y);
            return Ok(());
        }
        let step = &self.last_step;
        let kept = self.dense_output || self.sys.reads_delayed_state();
        if !kept || step.h <= 0.0 || t < step.t || t > self.t {
            return Err(SolverError::NoDenseOutput { t });
        }
        for (i, o) in out.iter_mut().enumerate() {
            *o = step.eval(t, i);
        }
        Ok(())
    }
    /// The past as seen from inside the last accepted step (where no delayed read
    /// meets a jump).
    pub fn past_inside(&self) -> Past<'_, S> {
        Past::new(&self.sys, &self.history, None, Side::Right)
    }
    /// Memory held by the history, in stored `f64` values.
    pub fn history_len(&self) -> usize {
        self.history.stored_values()
    }
    /// The state at `t` in the past (or the initial function before `t0`).
    pub fn state_at(&self, t: f64, i: usize) -> f64 {
        self.past().state(t, i)
    }

    /// Takes one accepted step, landing exactly on `t_stop` if it is within reach,
    /// and says where it ended. Long because it is one straight step, as Hairer's
    /// DOPRI5 is: the target, the six stages, the error estimate, the step-size
    /// control and the stops at breaking points and contact events read top to
    /// bottom, and the stages' arithmetic stays in one place (allocation-free).
    pub fn step(&mut self, t_stop: f64) -> Result<StepOutcome, SolverError> {
        if self.landed.is_some() {
            self.restart()?;
        }
        loop {
            let (target, target_event) = self.next_target(t_stop);
            let (h, lands, on_grid) = self.plan(target);
            if h <= 1e-14 * self.t.abs().max(1.0) {
                return Err(SolverError::StepSizeUnderflow { t: self.t });
            }

            self.attempt(h)?;
            self.dense_is_current = false;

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
            // An event inside the step: step onto it instead.
            let ended_on_event = if lands { target_event } else { None };
            if !self.events.is_empty()
                && let Some(root) = self.locate_event(h, ended_on_event)
            {
                let singular = self.sys.event_is_singular(root.event);
                let b = BreakingPoint {
                    t: root.t,
                    weight: EVENT_WEIGHT,
                    kink_generations: KINK_GENERATIONS,
                    event: Some(root.event),
                    singular,
                };
                let snap = self.snap();
                if self.breaking_points.insert(b, snap) {
                    self.stats.dropped_breaking_points += 1;
                }
                if singular {
                    // Steps halving towards the event (see [`EVENT_GRADING`]).
                    let before = root.t - self.t;
                    for k in 1..=EVENT_GRADING {
                        self.breaking_points
                            .insert_mesh(root.t - before * 0.5f64.powi(k));
                    }
                }
                self.stats.events += 1;
                continue;
            }

            // Step accepted.
            let t_new = if lands { target } else { self.t + h };
            if self.dense_output || self.sys.reads_delayed_state() {
                let mut coefficients = std::mem::take(&mut self.last_step.coefficients);
                if self.dense_is_current {
                    // Locating events computed this step's coefficients already.
                    std::mem::swap(&mut coefficients, &mut self.dense);
                } else {
                    self.dense_coefficients(h, &mut coefficients);
                }
                self.last_step = history::Segment {
                    t: self.t,
                    h,
                    coefficients,
                };
            }
            if self.sys.reads_delayed_state() {
                self.history
                    .push_segment(self.t, h, &self.last_step.coefficients);
            }
            if std::mem::take(&mut self.sample_inside_next_step) {
                self.sample_aux_inside(h);
            }
            self.t = t_new;
            std::mem::swap(&mut self.y, &mut self.y_new);
            self.k.swap(0, 6);
            self.events_before.copy_from_slice(&self.events);
            self.h_before = h;
            self.restarted_since_step = false;
            std::mem::swap(&mut self.events, &mut self.events_new);
            for (i, (e, positive)) in self
                .events
                .iter()
                .zip(self.event_positive.iter_mut())
                .enumerate()
            {
                *positive = if Some(i) == ended_on_event {
                    !*positive
                } else {
                    *e > 0.0
                };
            }
            self.history.record_left(self.t, &self.aux);
            self.history.trim(self.t);
            self.sys.accepted(self.t, &self.y, &self.aux);
            self.stats.accepted_steps += 1;
            if on_grid {
                self.grid_index += 1;
            }
            if lands {
                self.landed = self.breaking_points.take_up_to(self.t, self.snap());
                if self.landed.is_some() {
                    self.stats.breaking_points += 1;
                }
                if ended_on_event.is_some_and(|i| self.sys.event_is_singular(i)) {
                    // Steps doubling away from the event (see [`EVENT_GRADING`]).
                    let h_nominal = self.control.nominal_step_s();
                    for k in 1..=EVENT_GRADING {
                        self.breaking_points
                            .insert_mesh(self.t + h_nominal * 0.5f64.powi(k));
                    }
                }
            }
            if let StepControl::Adaptive { .. } = self.control {
                // PI controller, β = 0.04 (Hairer et al., §IV.2, eq. 2.43c).
                let fac =
                    (err.max(1e-10).powf(0.17) / self.err_old.powf(0.04) / 0.9).clamp(0.2, 10.0);
                self.err_old = err.max(1e-4);
                if !lands || h >= self.h.min(self.control.nominal_step_s()) * 0.999 {
                    self.h = h / fac;
                }
            }
            let breaking_point = self.landed.is_some();
            return Ok(if lands && self.t == t_stop {
                StepOutcome::Stop { breaking_point }
            } else if breaking_point {
                StepOutcome::BreakingPoint
            } else {
                StepOutcome::Internal
            });
        }
    }

    /// The next place to land: the caller's stop or the next breaking point before it
    /// (a breaking point within the snap of the stop is the stop), and the event that
    /// changes sign there, if any.
    fn next_target(&self, t_stop: f64) -> (f64, Option<usize>) {
        let snap = self.snap();
        match self.breaking_points.next_after(self.t + snap) {
            Some((t, event)) if t < t_stop - snap => (t, event),
            Some((t, event)) if t <= t_stop + snap => (t_stop, event),
            _ => (t_stop, None),
        }
    }

    /// The step to try towards `target`: its size, whether it lands on `target`, and
    /// whether it reaches the next point of the fixed grid.
    fn plan(&self, target: f64) -> (f64, bool, bool) {
        match self.control {
            StepControl::Fixed { h_s } => {
                let natural = self.t0 + (self.grid_index + 1) as f64 * h_s;
                let snap = self.snap();
                if target <= natural + snap {
                    (target - self.t, true, target >= natural - snap)
                } else {
                    (natural - self.t, false, true)
                }
            }
            StepControl::Adaptive { h_max_s, .. } => {
                // Aux values are sampled only at step ends, so a step must not reach
                // past the newest sample when read back one delay later.
                let mut h = self.h.min(h_max_s);
                if self.sys.aux_dim() > 0 {
                    h = h.min(self.min_delay);
                }
                if self.t + h * (1.0 + 1e-9) >= target {
                    (target - self.t, true, false)
                } else {
                    (h, false, false)
                }
            }
        }
    }

    /// Looks for sign changes of the event functions over the step just computed
    /// (skipping `skip`, the event the step was aimed at), at its end and at its
    /// midpoint on the dense output, so that an excursion shorter than the step but
    /// longer than half of it is not missed. Returns the earliest change strictly
    /// inside the step, located by the Illinois method (Hairer, Nørsett & Wanner,
    /// §II.6). A change at the very start of the step is a value that sat on zero: the
    /// step stands and the sign is taken as it ends.
    fn locate_event(&mut self, h: f64, skip: Option<usize>) -> Option<EventRoot> {
        // The last stage left the event values at the step's end in `events_new`.
        let t_end = self.t + h;
        let look_inside = self.events_may_cross_inside(h);
        let changed_at_end =
            (0..self.events.len()).any(|i| (self.events_new[i] > 0.0) != self.event_positive[i]);
        if !look_inside && !changed_at_end {
            return None;
        }
        let mut dense = std::mem::take(&mut self.dense);
        self.dense_coefficients(h, &mut dense);
        self.dense_is_current = true;
        let segment = history::Segment {
            t: self.t,
            h,
            coefficients: dense,
        };
        if look_inside {
            self.events_on_dense(&segment, 0.5);
            std::mem::swap(&mut self.events_middle, &mut self.events_scratch);
        }
        let snap = self.snap();
        let mut earliest: Option<EventRoot> = None;
        for i in 0..self.events.len() {
            if Some(i) == skip {
                continue;
            }
            let positive = self.event_positive[i];
            let start =
                if positive { 1.0 } else { -1.0 } * self.events[i].abs().max(f64::MIN_POSITIVE);
            let middle = if look_inside {
                self.events_middle[i]
            } else {
                start
            };
            let bracket = if (middle > 0.0) != positive {
                Some((0.0, start, 0.5, middle))
            } else if (self.events_new[i] > 0.0) != positive {
                Some((0.5, middle, 1.0, self.events_new[i]))
            } else {
                None
            };
            let Some((a, fa, b, fb)) = bracket else {
                continue;
            };
            let theta = self.illinois(&segment, i, (a, fa), (b, fb));
            let t = self.t + theta * h;
            if t > self.t + snap && t < t_end - snap && earliest.is_none_or(|e| t < e.t) {
                earliest = Some(EventRoot { t, event: i });
            }
        }
        self.dense = segment.coefficients;
        earliest
    }

    /// Whether an event function may change sign twice inside the step of size `h`,
    /// so that its ends alone would not show it. To do so it must travel its distance
    /// from zero and back within the step, a second difference of about 8·|g|; while
    /// both ends lie farther from zero than twice the first and second differences of
    /// the last two steps (on one smooth piece), it cannot.
    fn events_may_cross_inside(&self, h: f64) -> bool {
        if self.restarted_since_step {
            return true;
        }
        let ratio = h / self.h_before;
        (0..self.events.len()).any(|i| {
            let (before, start, end) = (self.events_before[i], self.events[i], self.events_new[i]);
            let slope = end - start;
            let curvature = slope - (start - before) * ratio;
            start.abs().min(end.abs()) <= 2.0 * (slope.abs() + curvature.abs())
        })
    }

    /// The event functions at `θ` along the step's dense output, into the scratch.
    fn events_on_dense(&mut self, segment: &history::Segment, theta: f64) {
        let t = segment.t + theta * segment.h;
        for (k, y) in self.y_stage.iter_mut().enumerate() {
            *y = segment.eval(t, k);
        }
        let past = Past::new(&self.sys, &self.history, None, Side::Right);
        self.sys
            .events(t, &self.y_stage, &past, &mut self.events_scratch);
    }

    /// The root of event `i` in the bracket `(θa, g(θa))`, `(θb, g(θb))` (values of
    /// opposite signs) along the step's dense output. Returns the end of the final
    /// bracket on the new side, so that the step that lands there holds the old sign
    /// throughout.
    fn illinois(
        &mut self,
        segment: &history::Segment,
        i: usize,
        (mut a, mut fa): (f64, f64),
        (mut b, mut fb): (f64, f64),
    ) -> f64 {
        let mut last_side = 0i8;
        for _ in 0..MAX_EVENT_ITERATIONS {
            if b - a <= 1e-13 {
                break;
            }
            let c = (a * fb - b * fa) / (fb - fa);
            let c = if c > a && c < b { c } else { 0.5 * (a + b) };
            self.events_on_dense(segment, c);
            let fc = self.events_scratch[i];
            if fc == 0.0 || (fc > 0.0) == (fb > 0.0) {
                (b, fb) = (c, fc);
                if last_side == -1 {
                    fa *= 0.5;
                }
                last_side = -1;
                if fc == 0.0 {
                    break;
                }
            } else {
                (a, fa) = (c, fc);
                if last_side == 1 {
                    fb *= 0.5;
                }
                last_side = 1;
            }
        }
        b
    }

    /// Computes the stages of a step of size `h` into `k[1..7]` and `y_new`. When the
    /// step is longer than a delay, the delayed values inside the step come from the
    /// step's own dense output, iterated to a fixed point.
    fn attempt(&mut self, h: f64) -> Result<(), SolverError> {
        let iterate = self.sys.reads_delayed_state() && h > self.min_delay;
        self.sys.step_begins(self.t, h, &STAGE_NODES);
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
        // Interior stages read the interval's inside; the last two, at t + h, read
        // left-hand limits there (see [`Side`]).
        let past = Past::new(&self.sys, &self.history, provisional, Side::Right);
        let past_end = Past::new(&self.sys, &self.history, provisional, Side::Left);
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
        let (aux, events) = (&mut self.aux, &mut self.events_new);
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
        sys.rhs(t + h, ys, &past_end, k6);
        for i in 0..n {
            yn[i] =
                y[i] + h * (A71 * k1[i] + A73 * k3[i] + A74 * k4[i] + A75 * k5[i] + A76 * k6[i]);
        }
        // The last stage is the next step's first (FSAL); its aux values are the ones
        // recorded if the step is accepted, its event values those at the step's end.
        sys.rhs_and_aux(t + h, yn, &past_end, k7, aux, events);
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
    /// Records the aux values at [`AUX_JUMP_NODES`] inside the step of size `h` just
    /// computed from `self.t`, from its continuous extension, before its end value.
    fn sample_aux_inside(&mut self, h: f64) {
        let coefficients = if self.dense_output || self.sys.reads_delayed_state() {
            std::mem::take(&mut self.last_step.coefficients)
        } else {
            let mut c = std::mem::take(&mut self.dense);
            if !self.dense_is_current {
                self.dense_coefficients(h, &mut c);
            }
            c
        };
        let segment = history::Segment {
            t: self.t,
            h,
            coefficients,
        };
        for theta in AUX_JUMP_NODES {
            let t = self.t + theta * h;
            for (i, y) in self.y_stage.iter_mut().enumerate() {
                *y = segment.eval(t, i);
            }
            let past = Past::new(&self.sys, &self.history, None, Side::Right);
            self.sys.aux(t, &self.y_stage, &past, &mut self.aux_inside);
            self.history.record_left(t, &self.aux_inside);
            self.stats.rhs_evaluations += 1;
        }
        if self.dense_output || self.sys.reads_delayed_state() {
            self.last_step.coefficients = segment.coefficients;
        } else {
            self.dense = segment.coefficients;
            self.dense_is_current = true;
        }
    }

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

/// A located sign change of an event function.
#[derive(Debug, Clone, Copy)]
struct EventRoot {
    t: f64,
    event: usize,
}
