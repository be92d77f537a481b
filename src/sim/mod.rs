//! A run of the grinder: passes (infeed, then spark-out), stepping onto each pass
//! start exactly, and the stream of [`Sample`]s that consumers take.

mod metrics;
mod stream;

pub use metrics::{Metrics, PassMetrics, RunMetrics};
pub use stream::{Frame, Pace, StreamOptions, Streamed, stream};

use std::time::Instant;

use thiserror::Error;

use crate::model::{Model, NQ, Vec8, dof};
use crate::scene::{Method, Mode, Scene};
use crate::solver::{Dopri5, SolverError, Stats, StepControl};

#[derive(Debug, Error, PartialEq)]
pub enum SimError {
    #[error("{mode} run: {source}")]
    Solver {
        mode: &'static str,
        #[source]
        source: SolverError,
    },
}

/// Everything the model says about one instant, in SI units. Feed coordinates are
/// absolute here (`x1 = v0·t + u1`); everything else is a displacement from the
/// nominal position.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    pub t_s: f64,
    /// Pass index, from 0.
    pub pass: u32,
    /// `x1, x2, z2, α2y, x4, z4, α4z, α4x` (m, rad).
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
    pub f_gx_n: f64,
    pub f_gz_n: f64,
    pub depth_m: f64,
    pub set_depth_m: f64,
    pub v_w_m_per_s: f64,
    pub surface_m: f64,
    pub wheel_wear_m: f64,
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
pub struct Simulation {
    solver: Dopri5<Model>,
    t_end_s: f64,
    pass_period_s: f64,
    grinding_passes: u32,
    depth_of_cut_m: f64,
    pass: u32,
    /// Set when a step has landed on a pass start that is not yet applied.
    at_pass_start: bool,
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

impl Simulation {
    /// A run of `scene` in `mode` (the scene's own mode or the other one).
    pub fn new(scene: &Scene, mode: Mode) -> Result<Self, SimError> {
        Self::with_model(scene, Model::new(scene, mode))
    }

    /// A run of a model built from `scene` and then changed (for example with a test
    /// force).
    pub fn with_model(scene: &Scene, mut model: Model) -> Result<Self, SimError> {
        let mode = model.mode.name();
        let pass_period_s = model.workpiece_delay_s;
        let depth_of_cut_m = scene.process.depth_of_cut_mm * 1e-3;
        let grinding_passes = scene.process.grinding_passes;
        model.set_depth_m = pass_depth(0, grinding_passes, depth_of_cut_m);
        let solver = Dopri5::new(model, 0.0, step_control(scene))
            .map_err(|source| SimError::Solver { mode, source })?;
        Ok(Self {
            solver,
            t_end_s: scene.t_end_s,
            pass_period_s,
            grinding_passes,
            depth_of_cut_m,
            pass: 0,
            at_pass_start: false,
        })
    }

    pub fn t(&self) -> f64 {
        self.solver.t()
    }
    pub fn t_end_s(&self) -> f64 {
        self.t_end_s
    }
    pub fn done(&self) -> bool {
        self.solver.t() >= self.t_end_s
    }
    pub fn pass(&self) -> u32 {
        self.pass
    }
    pub fn model(&self) -> &Model {
        self.solver.system()
    }
    pub fn stats(&self) -> Stats {
        self.solver.stats()
    }
    /// Values held by the delay history (bounded once it spans the largest delay).
    pub fn history_len(&self) -> usize {
        self.solver.history_len()
    }

    fn next_pass_start(&self) -> f64 {
        f64::from(self.pass + 1) * self.pass_period_s
    }

    /// Advances the run: either starts the next pass at the current instant (a new
    /// set depth, so the derivative jumps) or takes one solver step. A sample taken
    /// after each call sees both sides of every pass start.
    pub fn advance(&mut self) -> Result<(), SimError> {
        let mode = self.model().mode.name();
        if self.at_pass_start {
            self.at_pass_start = false;
            self.pass += 1;
            self.solver.system_mut().set_depth_m =
                pass_depth(self.pass, self.grinding_passes, self.depth_of_cut_m);
            return self
                .solver
                .restart()
                .map_err(|source| SimError::Solver { mode, source });
        }
        let next_pass = self.next_pass_start();
        self.solver
            .step(next_pass.min(self.t_end_s))
            .map_err(|source| SimError::Solver { mode, source })?;
        self.at_pass_start = self.solver.t() == next_pass && !self.done();
        Ok(())
    }

    /// The sample at the current instant.
    pub fn sample(&self) -> Sample {
        let model = self.model();
        let s = &model.structure;
        let t = self.solver.t();
        let y = self.solver.y();
        let f = model.evaluate(t, y, &self.solver.past());
        let q = Vec8::from_column_slice(&y[..NQ]);
        let v = Vec8::from_column_slice(&y[NQ..]);
        let (x3, z3) = model.contact_point(&q, &f);
        let (x_work, z_work) = (s.work_x.dot(&q), s.work_z.dot(&q));
        let mut q_abs: [f64; NQ] = q.into();
        let mut v_abs: [f64; NQ] = v.into();
        for i in [dof::U1, dof::U2] {
            q_abs[i] += model.feed_m_per_s * t;
            v_abs[i] += model.feed_m_per_s;
        }
        Sample {
            t_s: t,
            pass: self.pass,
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
            f_gx_n: f.f_gx_n,
            f_gz_n: f.f_gz_n,
            depth_m: f.contact.depth_m,
            set_depth_m: model.set_depth_m,
            v_w_m_per_s: f.v_w_m_per_s,
            surface_m: f.surface_m,
            wheel_wear_m: f.wheel_wear_m,
        }
    }
}

/// Runs `scene` in `mode` to its end, feeding every `every`-th sample (and the last)
/// to `on_sample`; the metrics always see every sample.
pub fn run(
    scene: &Scene,
    mode: Mode,
    every: usize,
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
        count += 1;
        if sim.done() {
            break;
        }
        sim.advance()?;
    }
    Ok(metrics.finish(sim.stats(), start.elapsed().as_secs_f64()))
}
