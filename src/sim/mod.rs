//! A run of the grinder: passes (infeed, then spark-out), stepping onto each pass
//! start exactly, and the stream of [`Sample`]s that consumers take.

pub mod audio;
mod imposed;
mod metrics;
mod samples;
pub mod spectrum;

pub use imposed::Imposed;
pub use metrics::{Metrics, PassMetrics, RunMetrics, dynamic_relief};
pub use samples::{SampleFile, SampleFileError};

use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use thiserror::Error;

use crate::model::{self, Model, NQ, NY, Vec8, dof};
use crate::scene::{Control, Event, Method, Mode, Scene, SceneError, Start};
use crate::solver::{Dopri5, Past, SolverError, Stats, StepControl, StepOutcome};

/// How far a long job has come, reported as `(done, total)` (simulated seconds of a
/// run, or finished cases of a reproduction). The library only calls it; the binary
/// draws the bar.
#[derive(Clone)]
pub struct Progress(Arc<dyn Fn(f64, f64) + Send + Sync>);

impl Progress {
    pub fn new(report: impl Fn(f64, f64) + Send + Sync + 'static) -> Self {
        Self(Arc::new(report))
    }
    pub fn report(&self, done: f64, total: f64) {
        (self.0)(done, total);
    }
}

impl std::fmt::Debug for Progress {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Progress(..)")
    }
}

#[derive(Debug, Error, PartialEq)]
pub enum SimError {
    #[error("{mode} run failed")]
    Solver {
        mode: &'static str,
        #[source]
        source: SolverError,
    },
    /// The run left what the scene makes plausible; it is stopped, not reported.
    #[error(
        "{mode} run stopped at t = {t_s:.6} s: {what}; state norm {state_norm:.3e}, largest coordinate {largest}; look first at `{suspect}`"
    )]
    Diverged {
        mode: &'static str,
        t_s: f64,
        what: String,
        state_norm: f64,
        largest: String,
        suspect: &'static str,
    },
}

/// The coordinates' names, for messages: `q` then `q̇`.
const STATE_NAMES: [&str; NY] = [
    "u1", "u2", "z2", "α2y", "x4", "z4", "α4z", "α4x", "u̇1", "u̇2", "ż2", "α̇2y", "ẋ4", "ż4", "α̇4z",
    "α̇4x",
];

/// Steps between the plausibility checks of a run (a sample costs one evaluation).
const GUARD_EVERY: u64 = 64;

/// What a run of a scene may reach: a force or a depth a hundred times what the
/// scene's own set depth gives is a run that has gone wrong, not a result.
#[derive(Debug, Clone, Copy)]
struct Guard {
    force_n: f64,
    depth_m: f64,
}

impl Guard {
    fn new(scene: &Scene, model: &Model) -> Self {
        let depth = (scene.process.depth_of_cut_mm * 1e-3).max(1e-6);
        let feed = scene.process.feed_m_per_min / 60.0;
        let force = model.law().force(feed, depth).max(1.0);
        Self {
            force_n: 1e3 * force,
            depth_m: 100.0 * depth,
        }
    }
}

/// The cost of one call of the hot parts, timed in isolation (warm caches: a lower
/// bound of their cost inside a run).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct CallCosts {
    pub rhs_ns: f64,
    pub history_read_ns: f64,
}

/// Everything the model says about one instant, in SI units. Feed coordinates are
/// absolute here (`x1 = drive + u1`); everything else is a displacement from the
/// nominal position.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Sample {
    pub t_s: f64,
    /// Pass index, from 0.
    pub pass: u32,
    /// When the current pass started, the drive's position (x1 − u1) and the feed.
    pub pass_start_s: f64,
    pub drive_m: f64,
    pub feed_m_per_s: f64,
    /// The drive's speed now (the feed, or a reciprocating table's stroke profile).
    pub drive_m_per_s: f64,
    /// The wheel's nominal place along the workpiece, from its start (past its ends
    /// in a reciprocating table's overruns).
    pub along_m: f64,
    /// The direction of cut of the pass: +1, or −1 on a reciprocating table's
    /// return stroke.
    pub cut_direction: f64,
    /// `x1, x2, z2, α2y, x4, z4, α4z, α4x` (m, rad): for a machine given by its
    /// modes, the wheel head's and the oscillating table's displacements that its
    /// modes make ([`crate::model::Structure::view`]; no tilts).
    pub q: [f64; NQ],
    /// Their rates (m/s, rad/s).
    pub v: [f64; NQ],
    /// The massless contact point (eqs. 3, 6).
    pub x3_m: f64,
    pub z3_m: f64,
    /// Workpiece surface at the contact, displaced with the oscillating table.
    pub x_work_m: f64,
    pub z_work_m: f64,
    /// Wheel contact point relative to the workpiece, `x3 − x_work` and `z3 − z_work`.
    pub x_rel_m: f64,
    pub z_rel_m: f64,
    pub f_n_n: f64,
    pub f_t_n: f64,
    pub f_w1x_n: f64,
    pub f_w1z_n: f64,
    pub f_w2_n: f64,
    /// `A2·cos(2πft)`, the exciter force a quarter period ahead (with `f_w2_n`, its
    /// phasor: see [`crate::model::Model::exciter_quadrature_n`]).
    pub f_w2_quadrature_n: f64,
    pub f_gx_n: f64,
    pub f_gz_n: f64,
    pub depth_m: f64,
    pub set_depth_m: f64,
    pub v_w_m_per_s: f64,
    pub surface_m: f64,
    pub wheel_wear_m: f64,
    /// The wheel's angle of rotation (rad).
    pub wheel_angle_rad: f64,
    /// The part of `q` the exciter imposes ([`Imposed`]: the idle machine's steady
    /// response to F_w2); zero while the exciter is off.
    pub imposed_q: [f64; NQ],
    /// The wheel's periphery at the contact, displaced with the spindle:
    /// `x_w = x4 + l4·α4z`, `z_w = z4 + l4·α4x` (docs/model.md §1).
    pub wheel_x_m: f64,
    pub wheel_z_m: f64,
    /// The geometric contact length `l_c = √(a·d_s)` at the depth of cut (0 out of
    /// contact).
    pub contact_length_m: f64,
}

/// One column of a [`Sample`] as a table: its name (with its unit) and its value.
#[derive(Debug, Clone, Copy)]
pub struct SampleColumn {
    pub name: &'static str,
    pub value: fn(&Sample) -> f64,
}

macro_rules! columns {
    ($($name:literal => |$s:ident| $value:expr),* $(,)?) => {
        [$(SampleColumn { name: $name, value: |$s: &Sample| $value }),*]
    };
}

/// The columns of a sample, in the order of `summary --samples` (CSV).
pub const SAMPLE_COLUMNS: [SampleColumn; 28] = columns![
    "t_s" => |s| s.t_s,
    "pass" => |s| f64::from(s.pass),
    "along_m" => |s| s.along_m,
    "drive_m_per_s" => |s| s.drive_m_per_s,
    "x1_m" => |s| s.q[dof::U1],
    "x2_m" => |s| s.q[dof::U2],
    "z2_m" => |s| s.q[dof::Z2],
    "a2y_rad" => |s| s.q[dof::A2Y],
    "x4_m" => |s| s.q[dof::X4],
    "z4_m" => |s| s.q[dof::Z4],
    "a4z_rad" => |s| s.q[dof::A4Z],
    "a4x_rad" => |s| s.q[dof::A4X],
    "x3_m" => |s| s.x3_m,
    "z3_m" => |s| s.z3_m,
    "x_rel_m" => |s| s.x_rel_m,
    "z_rel_m" => |s| s.z_rel_m,
    "f_n_n" => |s| s.f_n_n,
    "f_t_n" => |s| s.f_t_n,
    "f_w1x_n" => |s| s.f_w1x_n,
    "f_w1z_n" => |s| s.f_w1z_n,
    "f_w2_n" => |s| s.f_w2_n,
    "f_gx_n" => |s| s.f_gx_n,
    "f_gz_n" => |s| s.f_gz_n,
    "depth_m" => |s| s.depth_m,
    "set_depth_m" => |s| s.set_depth_m,
    "v_w_m_per_s" => |s| s.v_w_m_per_s,
    "surface_m" => |s| s.surface_m,
    "wheel_wear_m" => |s| s.wheel_wear_m,
];

/// What the instant a run stands on still asks for before its next step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Due {
    Nothing,
    /// The right-hand side of a breaking point the step landed on.
    BreakingPoint,
    /// The end of a piece of the drive's motion: a pass end (the next pass starts
    /// with a new model), or a reciprocating table's reversal starting or ending.
    SegmentEnd,
}

/// Infeed passes cut at the set depth; the spark-out passes after them add none.
fn pass_depth(pass: u32, grinding_passes: u32, depth_of_cut_m: f64) -> f64 {
    if pass < grinding_passes {
        depth_of_cut_m
    } else {
        0.0
    }
}

/// One run of one mode.
#[derive(Debug)]
pub struct Simulation {
    solver: Dopri5<Model>,
    /// The parameters in force now (the scene with every change applied so far).
    scene: Scene,
    mode: Mode,
    pass: u32,
    /// What the instant the run stands on still asks for, from the last step.
    due: Due,
    /// The scene's events not yet applied, latest first.
    scheduled: Vec<(f64, Control)>,
    /// Every change applied, with the time it took effect.
    applied: Vec<Event>,
    guard: Guard,
    /// The exciter's imposed motion on the model in force.
    imposed: Imposed,
}

/// Loads a scene file and checks it as the simulation needs it: the scene's own checks
/// and the model's ([`model::check`]), every error naming the file, line and key.
pub fn load(path: &Path) -> Result<Scene, SceneError> {
    Scene::load_checked(path, model::check)
}

/// The same checks for a scene built or edited in code.
pub fn validate(scene: &Scene) -> Result<(), SceneError> {
    scene.validate_checked(model::check)
}

/// The solver settings of a scene.
pub fn step_control(scene: &Scene) -> StepControl {
    match scene.solver.method {
        Method::Fixed => StepControl::Fixed {
            h_s: scene.solver.step_s,
        },
        Method::Adaptive => StepControl::Adaptive {
            rtol: scene.solver.rtol,
            atol: scene.solver.atol,
            h_max_s: scene.solver.step_s,
        },
    }
}

/// The model of `scene` in `mode` as a run starts it (`process.start`): at rest for a
/// plunge, or deflected in the steady cut at the set depth.
pub fn initial_model(scene: &Scene, mode: Mode) -> Model {
    let model = Model::new(scene, mode);
    match scene.process.start {
        Start::Plunge => model,
        Start::SteadyCut => {
            let (_, force_n) = model.steady_infeed(scene.process.depth_of_cut_mm * 1e-3);
            model.in_steady_cut(force_n)
        }
    }
}

impl Simulation {
    /// A run of `scene` in `mode` (the scene's own mode or the other one).
    pub fn new(scene: &Scene, mode: Mode) -> Result<Self, SimError> {
        Self::with_model(scene, initial_model(scene, mode))
    }

    /// A run of a model built from `scene` and then changed (for example with a test
    /// force).
    pub fn with_model(scene: &Scene, mut model: Model) -> Result<Self, SimError> {
        let mode = model.mode();
        model.change_set_depth(pass_depth(
            0,
            scene.process.grinding_passes,
            scene.process.depth_of_cut_mm * 1e-3,
        ));
        let solver =
            Dopri5::new(model, 0.0, step_control(scene)).map_err(|source| SimError::Solver {
                mode: mode.name(),
                source,
            })?;
        let mut scheduled: Vec<(f64, Control)> = scene
            .events
            .iter()
            .flat_map(|e| e.controls().into_iter().map(move |c| (e.t_s, c)))
            .collect();
        // Stable sort: events at the same time keep the file's order; pop from the end.
        scheduled.sort_by(|a, b| a.0.total_cmp(&b.0));
        scheduled.reverse();
        let guard = Guard::new(scene, solver.system());
        let imposed = Imposed::new(solver.system(), scene.exciter.frequency_hz);
        Ok(Self {
            guard,
            imposed,
            solver,
            scene: scene.clone(),
            mode,
            pass: 0,
            due: Due::Nothing,
            scheduled,
            applied: Vec::new(),
        })
    }

    pub fn t(&self) -> f64 {
        self.solver.t()
    }
    pub fn t_end_s(&self) -> f64 {
        self.scene.t_end_s
    }
    pub fn done(&self) -> bool {
        self.solver.t() >= self.scene.t_end_s
    }
    pub fn pass(&self) -> u32 {
        self.pass
    }
    pub fn model(&self) -> &Model {
        self.solver.system()
    }
    /// The parameters in force now.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }
    /// The mode in force now.
    pub fn mode(&self) -> Mode {
        self.mode
    }
    /// Every change applied so far, as scene events at the times they took effect.
    pub fn applied(&self) -> &[Event] {
        &self.applied
    }
    pub fn stats(&self) -> Stats {
        self.solver.stats()
    }
    /// Values held by the delay history (bounded once it spans the largest delay).
    pub fn history_len(&self) -> usize {
        self.solver.history_len()
    }

    /// Times `calls` right-hand-side evaluations at the current point and as many
    /// delayed reads of the wheel's wear one revolution back, for splitting a run's
    /// wall time by part (`bench`). The evaluations include their own delayed reads.
    pub fn call_costs(&self, calls: u32) -> CallCosts {
        use crate::solver::DelaySystem as _;
        let calls = calls.max(1);
        let (t, y) = (self.solver.t(), self.solver.y());
        let past = self.solver.past_inside();
        let model = self.model();
        let mut dydt = [0.0; NY];
        let start = Instant::now();
        model.preserving_warm_start(|| {
            for _ in 0..calls {
                model.rhs(std::hint::black_box(t), y, &past, &mut dydt);
            }
        });
        let rhs_ns = 1e9 * start.elapsed().as_secs_f64() / f64::from(calls);
        let back = t - model.wheel_delay_s();
        let start = Instant::now();
        let mut sum = 0.0;
        for k in 0..calls {
            sum += past.aux(
                std::hint::black_box(back - 1e-9 * f64::from(k % 64)),
                model::aux::WHEEL_WEAR,
            );
        }
        std::hint::black_box(sum);
        let history_read_ns = 1e9 * start.elapsed().as_secs_f64() / f64::from(calls);
        CallCosts {
            rhs_ns,
            history_read_ns,
        }
    }

    fn error(&self, source: crate::solver::SolverError) -> SimError {
        match source {
            SolverError::NonFinite { t } => {
                self.diverged(t, "the state is no longer finite".into())
            }
            source => SimError::Solver {
                mode: self.mode.name(),
                source,
            },
        }
    }

    /// The run stopped at `t`, with the last state it had and where to look.
    fn diverged(&self, t: f64, what: String) -> SimError {
        let y = self.solver.y();
        let norm = y.iter().map(|v| v * v).sum::<f64>().sqrt();
        let (i, v) = y
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
            .map_or((0, 0.0), |(i, &v)| (i, v));
        let p = &self.scene.process;
        let f_max = self
            .model()
            .structure()
            .natural_frequencies_hz()
            .into_iter()
            .fold(0.0, f64::max);
        // The likeliest culprit: a tangential force larger than the normal one, a
        // step near the limit of the fastest mode, else the cut itself.
        let suspect = if p.force_ratio > 1.0 {
            "process.force_ratio"
        } else if self.scene.solver.step_s * 2.0 * std::f64::consts::PI * f_max > 0.5 {
            "solver.step_s"
        } else {
            "process.depth_of_cut_mm"
        };
        SimError::Diverged {
            mode: self.mode.name(),
            t_s: t,
            what,
            state_norm: norm,
            largest: format!("{} = {v:.3e}", STATE_NAMES[i]),
            suspect,
        }
    }

    /// Stops a run whose force or depth has left the plausible, or whose state is
    /// not finite.
    fn check_plausible(&self) -> Result<(), SimError> {
        let s = self.model().preserving_warm_start(|| self.sample());
        let t = s.t_s;
        if !s.f_n_n.is_finite() || s.f_n_n > self.guard.force_n {
            return Err(self.diverged(
                t,
                format!(
                    "F_n = {:.3e} N, beyond the {:.3e} N a thousand times the set depth's force would give",
                    s.f_n_n, self.guard.force_n
                ),
            ));
        }
        if !s.depth_m.is_finite() || s.depth_m > self.guard.depth_m {
            return Err(self.diverged(
                t,
                format!(
                    "the depth of cut {:.3e} m is beyond a hundred times the set depth",
                    s.depth_m
                ),
            ));
        }
        // The wheel against the work, in contact or not: a machine whose deflection
        // runs beyond ten times that depth limit has gone wrong too.
        let relative = s.z_rel_m.abs().max(s.x_rel_m.abs());
        if !relative.is_finite() || relative > 10.0 * self.guard.depth_m {
            return Err(self.diverged(
                t,
                format!(
                    "the wheel has moved {relative:.3e} m against the work, beyond a thousand times the set depth"
                ),
            ));
        }
        Ok(())
    }

    /// Whether the run has no action of its own pending at this instant (a pass start
    /// to apply, the right-hand side of a breaking point to take). A change is applied
    /// only then, so that where it lands does not depend on when it arrived.
    pub fn is_settled(&self) -> bool {
        self.due == Due::Nothing
    }

    /// Applies a change now, at a step boundary, keeping the state and its past. A new
    /// feed waits for the next pass start.
    pub fn control(&mut self, control: Control) -> Result<(), SimError> {
        let t = self.t();
        control.apply(&mut self.scene, &mut self.mode);
        self.applied.push(Event::from_control(t, control));
        if control.waits_for_next_pass() {
            return Ok(());
        }
        // The rebuilt model follows the scene in force, its pass's set depth included.
        let mut model = self.model().rebuilt(&self.scene, self.mode, t);
        model.change_set_depth(self.pass_depth());
        self.imposed = Imposed::new(&model, self.scene.exciter.frequency_hz);
        *self.solver.system_mut() = model;
        self.solver.restart().map_err(|e| self.error(e))
    }

    fn pass_depth(&self) -> f64 {
        let p = &self.scene.process;
        pass_depth(self.pass, p.grinding_passes, p.depth_of_cut_mm * 1e-3)
    }

    /// Advances the run: applies the next scene event now due, or starts the next pass at
    /// the current instant (a new set depth, so the derivative jumps), or takes one
    /// solver step. A sample taken after each call sees both sides of every change; a
    /// live control applied between calls, then sampled, gives the same sequence.
    pub fn advance(&mut self) -> Result<(), SimError> {
        let t = self.t();
        // The run's own pending actions come first (see [`Simulation::is_settled`]),
        // then the scene's events, one per call so that each is sampled, as each live
        // control is: a live run and its recorded replay then take the same calls.
        if self.is_settled()
            && let Some(&(at, c)) = self.scheduled.last()
            && at <= t
        {
            self.scheduled.pop();
            return self.control(c);
        }
        let due = std::mem::replace(&mut self.due, Due::Nothing);
        if due == Due::SegmentEnd && !self.model().passes().segment_ends_pass() {
            // The table's acceleration jumps; the state and the delays carry on, so
            // the right-hand side is taken anew as at a breaking point.
            self.solver.system_mut().next_segment(t);
            return self.solver.take_breaking_point().map_err(|e| self.error(e));
        }
        if due == Due::SegmentEnd {
            self.pass += 1;
            let feed = self.scene.process.feed_m_per_min / 60.0;
            let mut model = self.model().rebuilt(&self.scene, self.mode, t);
            model.start_pass(t, feed, self.pass_depth());
            *self.solver.system_mut() = model;
            return self.solver.restart().map_err(|e| self.error(e));
        }
        // On a breaking point inside a pass, take its right-hand side as a call of its
        // own, so that a sample sees both sides of the jump there.
        if due == Due::BreakingPoint {
            return self.solver.take_breaking_point().map_err(|e| self.error(e));
        }
        let boundary = self.model().passes().segment_end_s();
        let t_end = self.scene.t_end_s;
        // A pass that ends (up to rounding) with the run is the run's end.
        let target = if (t_end - boundary).abs() <= 1e-9 * t_end {
            t_end
        } else {
            boundary.min(t_end)
        };
        self.due = match self.solver.step(target).map_err(|e| self.error(e))? {
            // The drive's piece ends here (a breaking point there is taken with it).
            StepOutcome::Stop { .. } if target < t_end => Due::SegmentEnd,
            StepOutcome::Stop {
                breaking_point: true,
            }
            | StepOutcome::BreakingPoint => Due::BreakingPoint,
            StepOutcome::Stop {
                breaking_point: false,
            }
            | StepOutcome::Internal => Due::Nothing,
        };
        if self
            .solver
            .stats()
            .accepted_steps
            .is_multiple_of(GUARD_EVERY)
            || self.done()
        {
            self.check_plausible()?;
        }
        Ok(())
    }

    /// The sample at the current instant.
    pub fn sample(&self) -> Sample {
        self.sample_of(self.solver.t(), self.solver.y(), &self.solver.past())
    }

    /// Keeps the solver's dense output, for [`Simulation::sample_at`].
    pub fn keep_dense_output(&mut self) {
        self.solver.keep_dense_output();
    }

    /// The sample at `t` inside the last step, from the solver's dense output (see
    /// [`Simulation::keep_dense_output`]): for comparing runs with different steps at
    /// common times.
    pub fn sample_at(&self, t: f64) -> Result<Sample, SimError> {
        let mut y = [0.0; NY];
        self.solver
            .interpolate(t, &mut y)
            .map_err(|e| self.error(e))?;
        let past = if t == self.solver.t() {
            self.solver.past()
        } else {
            self.solver.past_inside()
        };
        Ok(self.sample_of(t, &y, &past))
    }

    fn sample_of(&self, t: f64, y: &[f64], past: &Past<'_, Model>) -> Sample {
        let model = self.model();
        let s = model.structure();
        let f = model.evaluate(t, y, past);
        let q = Vec8::from_column_slice(&y[..NQ]);
        let v = Vec8::from_column_slice(&y[NQ..]);
        let (x3, z3) = model.contact_point(&q, &f);
        let (x_work, z_work) = (s.work_x.dot(&q), s.work_z.dot(&q));
        let clock = model.passes();
        // In the lumped coordinates that draw the machine (the identity for the
        // lumped machine; a machine given by its modes moves the wheel head and the
        // oscillating table by its modes' displacements).
        let mut q_abs: [f64; NQ] = (s.view * q).into();
        let mut v_abs: [f64; NQ] = (s.view * v).into();
        for i in [dof::U1, dof::U2] {
            q_abs[i] += clock.drive_position(t);
            v_abs[i] += clock.drive_velocity(t);
        }
        let f_w2_quadrature_n = model.exciter_quadrature_n(t);
        let depth_m = f.contact.depth_m;
        Sample {
            t_s: t,
            pass: self.pass,
            pass_start_s: clock.start_s,
            drive_m: clock.drive_position(t),
            feed_m_per_s: clock.feed_m_per_s,
            drive_m_per_s: clock.drive_velocity(t),
            along_m: clock.along_m(t),
            cut_direction: clock.direction(),
            q: q_abs,
            v: v_abs,
            x3_m: x3,
            z3_m: z3,
            x_work_m: x_work,
            z_work_m: z_work,
            x_rel_m: x3 - x_work,
            z_rel_m: z3 - z_work,
            f_n_n: f.contact.f_n_n,
            f_t_n: f.f_t_n,
            f_w1x_n: f.f_w1x_n,
            f_w1z_n: f.f_w1z_n,
            f_w2_n: f.f_w2_n,
            f_w2_quadrature_n,
            f_gx_n: f.f_gx_n,
            f_gz_n: f.f_gz_n,
            depth_m,
            set_depth_m: model.set_depth_m(),
            v_w_m_per_s: f.v_w_m_per_s,
            surface_m: f.surface_m,
            wheel_wear_m: f.wheel_wear_m,
            wheel_angle_rad: model.wheel_angle_rad(t),
            imposed_q: (s.view * Vec8::from(self.imposed.at(f.f_w2_n, f_w2_quadrature_n))).into(),
            wheel_x_m: s.wheel_x.dot(&q),
            wheel_z_m: s.wheel_z.dot(&q),
            contact_length_m: (depth_m.max(0.0) * self.scene.wheel.diameter_mm * 1e-3).sqrt(),
        }
    }
}

/// Runs `scene` in `mode` to its end, feeding every `every`-th sample (and the last)
/// to `on_sample`; the metrics always see every sample.
pub fn run(
    scene: &Scene,
    mode: Mode,
    every: usize,
    on_sample: impl FnMut(&Sample),
) -> Result<RunMetrics, SimError> {
    run_with_progress(scene, mode, every, None, on_sample)
}

/// Samples between the reports of a run to its [`Progress`].
const PROGRESS_EVERY: usize = 1000;

/// [`run`], telling `progress` the simulated time reached, out of `t_end_s`.
pub fn run_with_progress(
    scene: &Scene,
    mode: Mode,
    every: usize,
    progress: Option<&Progress>,
    mut on_sample: impl FnMut(&Sample),
) -> Result<RunMetrics, SimError> {
    let start = Instant::now();
    let mut sim = Simulation::new(scene, mode)?;
    let mut metrics = Metrics::new(scene, mode);
    let every = every.max(1);
    let mut count = 0usize;
    loop {
        let s = sim.sample();
        metrics.add(&s);
        if count.is_multiple_of(every) || sim.done() {
            on_sample(&s);
        }
        if let Some(p) = progress
            && count.is_multiple_of(PROGRESS_EVERY)
        {
            p.report(s.t_s, scene.t_end_s);
        }
        count += 1;
        if sim.done() {
            break;
        }
        sim.advance()?;
    }
    Ok(metrics.finish(sim.stats(), start.elapsed().as_secs_f64()))
}
