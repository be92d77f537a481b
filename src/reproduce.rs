//! The paper's cases run on our model, side by side with what the paper reports:
//! frequency response (Fig. 7), the conventional and vibratory runs (Figs. 9–11), the
//! gyroscopic term, the depth-of-cut sweep (Figs. 12–15), wheel life (Fig. 16) and a
//! map of β over vibration frequency and amplitude. Each case is a job; jobs run on
//! all cores. The verdicts are computed from the results with the thresholds below.

use std::path::Path;
use std::time::Instant;

use serde::Serialize;
use thiserror::Error;

use crate::analysis::convergence::{self, Convergence};
use crate::analysis::frf::{self, Frf, FrfError};
use crate::jobs::{self, Finished, PoolError};
use crate::model::Axis;
use crate::scene::{Mode, Scene, SceneError, Solver};
use crate::sim::{PassMetrics, Progress, RunMetrics, Sample, SimError};
use crate::sweep::plan::{Axis as SweepAxis, Plan as SweepPlan, Quantity};
use crate::sweep::study::{self, RESULT_COLUMNS};

use crate::analysis::stability::chart::{self as stability_chart, Chart, ChartAxis, Parameter};
use crate::analysis::stability::twin::{self, TwinRun};
use crate::analysis::stability::{self, Stability, StabilityError};
use crate::session::report::{PassAnalysis, PassStability};

#[derive(Debug, Error)]
pub enum ReproduceError {
    #[error(transparent)]
    Scene(#[from] SceneError),
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error(transparent)]
    Frf(#[from] FrfError),
    #[error(transparent)]
    Pool(#[from] PoolError),
    #[error(transparent)]
    Stability(#[from] StabilityError),
    #[error(transparent)]
    Job(#[from] jobs::JobError),
    #[error("a case of the reproduction did not report back")]
    Incomplete,
    #[error("the β map: {0}")]
    Map(String),
    #[error("a job of the case `{case}` returned a result of another kind")]
    Mismatch { case: &'static str },
    #[error(transparent)]
    Kinematics(#[from] crate::analysis::kinematics::KinematicsError),
}

/// What the paper reports, as numbers to compare with.
pub mod paper {
    pub const RESONANCE_X_HZ: f64 = 140.0;
    pub const RESONANCE_Z_HZ: f64 = 160.0;
    pub const BETA: f64 = 0.5;
}

/// How the cases are run.
#[derive(Debug, Clone)]
pub struct Options {
    /// A reduced set of cases, for the tests.
    pub quick: bool,
    pub threads: usize,
    /// Told the number of finished cases after each.
    pub progress: Option<Progress>,
}

/// A run with its samples (every `SAMPLE_EVERY`-th, for plots and CSV).
#[derive(Debug, Clone, Serialize)]
pub struct Run {
    pub metrics: RunMetrics,
    #[serde(skip)]
    pub samples: Vec<Sample>,
}

const SAMPLE_EVERY: usize = 5;

/// The depth-of-cut sweep at the experimental settings.
#[derive(Debug, Clone, Serialize)]
pub struct DepthSweep {
    pub depths_um: Vec<f64>,
    pub frequencies_hz: Vec<f64>,
    pub amplitude_um: f64,
    pub wheel_speed_m_per_s: f64,
    pub conventional: Vec<RunMetrics>,
    /// `[frequency][depth]`.
    pub vibratory: Vec<Vec<RunMetrics>>,
    /// The same runs at half the step, for the refinement error of the change.
    pub conventional_refined: Vec<RunMetrics>,
    pub vibratory_refined: Vec<Vec<RunMetrics>>,
}

impl DepthSweep {
    /// The relative change of the actual depth with vibration at frequency `freq`
    /// and depth `depth`.
    pub fn depth_change(&self, freq: usize, depth: usize) -> f64 {
        change(
            self.conventional[depth].actual_depth_um,
            self.vibratory[freq][depth].actual_depth_um,
        )
    }

    /// The share of the pass the vibratory run at `freq` and `depth` spent out of
    /// contact: above [`INTERMITTENT`] it cuts intermittently.
    pub fn out_of_contact(&self, freq: usize, depth: usize) -> f64 {
        self.vibratory[freq][depth]
            .passes
            .iter()
            .map(|p| p.out_of_contact_share)
            .fold(0.0, f64::max)
    }

    /// How much the change of the actual depth at `freq` and `depth` moves when the
    /// step is halved: its refinement error.
    pub fn point_error(&self, freq: usize, depth: usize) -> f64 {
        let refined = change(
            self.conventional_refined[depth].actual_depth_um,
            self.vibratory_refined[freq][depth].actual_depth_um,
        );
        (self.depth_change(freq, depth) - refined).abs()
    }

    /// Every point of the sweep, frequency by frequency.
    pub fn points(&self) -> Vec<RemovalPoint> {
        let mut out = Vec::new();
        for (f, &frequency_hz) in self.frequencies_hz.iter().enumerate() {
            for (d, &depth_um) in self.depths_um.iter().enumerate() {
                out.push(RemovalPoint {
                    frequency_hz,
                    depth_um,
                    change: self.depth_change(f, d),
                    error: self.point_error(f, d),
                    out_of_contact: self.out_of_contact(f, d),
                });
            }
        }
        out
    }
}

/// One point of the depth sweep: what vibration changes in the actual depth there,
/// how sure that is, and how much of the pass the wheel spent out of contact.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RemovalPoint {
    pub frequency_hz: f64,
    pub depth_um: f64,
    /// Vibratory over conventional, less one.
    pub change: f64,
    /// Its refinement error (the run again at half the step).
    pub error: f64,
    pub out_of_contact: f64,
}

impl RemovalPoint {
    /// Vibration removes more here: by more than [`SIGNIFICANT`] and its error.
    pub fn removes_more(&self) -> bool {
        self.change > SIGNIFICANT.max(self.error)
    }
}

/// A vibratory run that spends more than this share of a pass out of contact cuts
/// intermittently.
pub const INTERMITTENT: f64 = 0.01;

/// β and the final relative vibration over vibration frequency × amplitude.
#[derive(Debug, Clone, Serialize)]
pub struct BetaMap {
    pub frequencies_hz: Vec<f64>,
    pub amplitudes_um: Vec<f64>,
    /// `[amplitude][frequency]`.
    pub beta: Vec<Vec<f64>>,
    pub final_rms_z_um: Vec<Vec<f64>>,
    pub conventional_final_rms_z_um: f64,
}

/// How the model stands to a claim of the paper, by the rule of its row (the
/// report states every rule).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Verdict {
    Agrees,
    AgreesInPart,
    Disagrees,
}

impl Verdict {
    pub fn text(self) -> &'static str {
        match self {
            Verdict::Agrees => "agrees",
            Verdict::AgreesInPart => "agrees in part",
            Verdict::Disagrees => "disagrees",
        }
    }

    /// A claim judged point by point: it agrees where every point shows it, in part
    /// where some do, and disagrees where none does.
    pub fn by_points(showing: usize, of: usize) -> Self {
        match showing {
            0 => Verdict::Disagrees,
            n if n == of => Verdict::Agrees,
            _ => Verdict::AgreesInPart,
        }
    }
}

/// One claim of the paper beside what the model gives.
#[derive(Debug, Clone, Serialize)]
pub struct Claim {
    pub claim: &'static str,
    pub paper: String,
    pub model: String,
    pub verdict: Verdict,
    /// Why, where the model does not agree.
    pub reason: String,
}

/// Everything the report shows.
#[derive(Debug, Clone, Serialize)]
pub struct Reproduction {
    pub quick: bool,
    pub frf_x: Frf,
    pub frf_z: Frf,
    pub conventional: Run,
    pub vibratory: Run,
    pub gyro_off_conventional: RunMetrics,
    pub gyro_off_vibratory: RunMetrics,
    pub depth_sweep: DepthSweep,
    pub wheel_life_passes: u32,
    pub wheel_life_conventional: RunMetrics,
    pub wheel_life_vibratory: RunMetrics,
    pub beta_map: BetaMap,
    /// The paper runs with less bearing damping (`scenes/what-if-low-bearing-damping.toml`).
    pub what_if_conventional: RunMetrics,
    pub what_if_vibratory: RunMetrics,
    /// The paper's vibratory run at 143.3 Hz (`scenes/what-if-exciter-half-period.toml`).
    pub half_period_vibratory: RunMetrics,
    /// The grinding width b_D of the paper scenes (mm), for specific forces.
    pub width_mm: f64,
    /// The paper's scene and the what-if scene, whose parameters the reasons quote.
    pub base_scene: Scene,
    pub what_if_scene: Scene,
    /// The frequency response's solver setting (the idle spindle's runs).
    pub frf_solver: Solver,
    /// The linear stability of the paper's and the what-if processes, with twin runs
    /// and two charts.
    pub stability: StabilityStudy,
    /// Refinement studies of the two paper runs: how far the figures can be trusted.
    pub accuracy: Vec<(&'static str, Convergence)>,
    /// The paper's conventional process run for 3 s (20 passes): long enough for its
    /// slow chatter to show in the spectrum of each pass.
    pub long_conventional: RunMetrics,
    /// Its chatter pass by pass: the line at the rightmost root beside the gain.
    pub long_passes: Vec<LongPass>,
    /// One grit's chip in the middle of the first pass of the paper's two runs
    /// (Fig. 5), with the vibratory run's chips over one exciter period (the report
    /// gives them; the nodes are too many for the JSON).
    #[serde(skip)]
    pub grit: [(
        crate::analysis::kinematics::Kinematics,
        Vec<crate::analysis::kinematics::Chip>,
    ); 2],
    /// The stability analysis at each pass's own depth: the paper runs and the long
    /// run, conventional and vibratory.
    pub pass_stability_conventional: Vec<PassStability>,
    pub pass_stability_vibratory: Vec<PassStability>,
    pub pass_stability_long: Vec<PassStability>,
    /// Wall time per case, summed over its jobs (s).
    pub timings: Vec<(String, f64)>,
    pub wall_s: f64,
    pub claims: Vec<Claim>,
}

/// One process analysed for its stability.
#[derive(Debug, Clone, Serialize)]
pub struct StabilityCase {
    pub name: &'static str,
    pub analysis: Stability,
    /// Twin runs seeded at the rightmost root.
    pub twin: TwinRun,
}

/// The stability section of the report.
#[derive(Debug, Clone, Serialize)]
pub struct StabilityStudy {
    /// Paper conventional, paper vibratory, what-if conventional, what-if vibratory,
    /// and the paper's vibratory run at 143.3 Hz.
    pub cases: Vec<StabilityCase>,
    /// Gain per pass over exciter frequency × amplitude at the paper's settings (in
    /// the report's CSVs, not its JSON).
    #[serde(skip)]
    pub exciter_chart: Chart,
    /// Gain per pass over work speed × exciter amplitude at 140 Hz.
    #[serde(skip)]
    pub work_speed_chart: Chart,
    /// What each model option of docs/model.md §9 changes at the paper's settings.
    pub options: Vec<OptionEffect>,
}

/// One model option, off (the paper) and on, at the paper's settings.
#[derive(Debug, Clone, Serialize)]
pub struct OptionEffect {
    /// The scene key and its value when on.
    pub option: &'static str,
    pub process: &'static str,
    /// Gain per pass of the stability analysis, off and on; `None` where it does not
    /// apply (a reciprocating table has no constant delay between passes).
    pub gain_per_pass: [Option<f64>; 2],
    /// RMS of z_rel in the last complete pass of the 1 s run, off and on (µm).
    pub final_rms_z_um: [f64; 2],
}

/// The what-if scene at f·τ_p = 21.5.
pub const HALF_PERIOD_SCENE: &str = "what-if-exciter-half-period.toml";

enum Job {
    Frf(Axis),
    Paper(Mode),
    GyroOff(Mode),
    /// A run of the depth sweep; `refined`, at half the step.
    Depth {
        mode: Mode,
        freq: usize,
        depth: usize,
        refined: bool,
    },
    WheelLife(Mode),
    MapReference,
    WhatIf(Mode),
    HalfPeriod,
    LongRun,
}

enum Done {
    Frf(Frf),
    Run(Run),
    Metrics(RunMetrics),
    Session(Box<crate::session::RunReport>),
}

impl Job {
    fn case(&self) -> &'static str {
        match self {
            Job::Frf(_) => "frequency response (Fig. 7)",
            Job::Paper(_) => "paper runs (Figs. 9-11)",
            Job::GyroOff(_) => "gyroscopic term off",
            Job::Depth { .. } => "depth-of-cut sweep (Figs. 12-15)",
            Job::WheelLife(_) => "wheel life (Fig. 16)",
            Job::MapReference => "beta map",
            Job::WhatIf(_) => "what-if: low bearing damping",
            Job::HalfPeriod => "what-if: exciter at 143.3 Hz",
            Job::LongRun => "paper, conventional, 3 s",
        }
    }
}

/// The documented alternative scene that shows conventional chatter growing.
pub const WHAT_IF_SCENE: &str = "what-if-low-bearing-damping.toml";

struct Plan {
    quick: bool,
    base: Scene,
    idle: Scene,
    what_if: Scene,
    half_period: Scene,
    freqs_frf: Vec<f64>,
    depths_um: Vec<f64>,
    sweep_freqs_hz: Vec<f64>,
    life_passes: u32,
    /// The β map: `sweeps/beta-map.toml` (amplitude × frequency), run by the sweep
    /// engine, so that the report's figure and the shipped plan agree.
    map: SweepPlan,
    map_amps_um: Vec<f64>,
    map_freqs_hz: Vec<f64>,
}

/// The β map's axes, as the plan names them.
const MAP_AMPLITUDE: &str = "exciter.displacement_amplitude_um";
const MAP_FREQUENCY: &str = "exciter.frequency_hz";

/// The shipped β map plan: `sweeps/beta-map.toml` beside the scenes folder.
pub fn beta_map_plan(scenes: &Path) -> std::path::PathBuf {
    scenes
        .parent()
        .unwrap_or(Path::new("."))
        .join("sweeps")
        .join("beta-map.toml")
}

/// The long run of the paper's conventional process: 20 passes.
const LONG_RUN_S: f64 = 3.0;

/// Experimental settings of section 6: 35 m/s wheel, 15 µm vibration.
const EXPERIMENT_WHEEL_SPEED: f64 = 35.0;
const EXPERIMENT_AMPLITUDE_UM: f64 = 15.0;
/// Wheel life: 10 µm passes to 1 mm; vibration at 200 Hz, 15 µm (the paper does not
/// name the frequency of Fig. 16; 200 Hz is the middle of its 100–300 Hz range).
const LIFE_DEPTH_MM: f64 = 0.010;
const LIFE_FREQUENCY_HZ: f64 = 200.0;

impl Plan {
    fn new(scenes: &Path, quick: bool) -> Result<Self, ReproduceError> {
        let base = Scene::load(&scenes.join("paper-conventional.toml"))?;
        // The frequency response is of the machine alone, out of contact: smooth and
        // linear, it meets the `accurate` preset's error (the runs in contact keep the
        // paper's step: several cut intermittently, where the order drops).
        let mut idle = Scene::load(&scenes.join("idle-spindle.toml"))?;
        idle.solver = Solver::ACCURATE;
        let what_if = Scene::load(&scenes.join(WHAT_IF_SCENE))?;
        let half_period = Scene::load(&scenes.join(HALF_PERIOD_SCENE))?;
        let map = if quick {
            SweepPlan::grid(
                base.with_mode(Mode::Vibratory),
                vec![
                    (MAP_AMPLITUDE.into(), vec![0.0, 15.0]),
                    (MAP_FREQUENCY.into(), vec![100.0, 300.0]),
                ],
                vec![Quantity::Metrics, Quantity::Beta],
            )?
        } else {
            SweepPlan::load(&beta_map_plan(scenes))?
        };
        let (map_amps_um, map_freqs_hz) = match map.axes.as_slice() {
            [(a, SweepAxis::Values(amps)), (f, SweepAxis::Values(freqs))]
                if a == MAP_AMPLITUDE
                    && f == MAP_FREQUENCY
                    && map.compute.contains(&Quantity::Beta) =>
            {
                (amps.clone(), freqs.clone())
            }
            _ => {
                return Err(ReproduceError::Map(format!(
                    "the plan must have the axes {MAP_AMPLITUDE} and {MAP_FREQUENCY} as lists or ranges, in that order, and compute beta"
                )));
            }
        };
        Ok(if quick {
            Self {
                quick,
                base,
                idle,
                what_if,
                half_period,
                freqs_frf: frf::frequency_grid(120.0, 200.0, 1.0)?,
                depths_um: vec![5.0, 20.0, 40.0],
                sweep_freqs_hz: vec![140.0, 300.0],
                life_passes: 6,
                map,
                map_amps_um,
                map_freqs_hz,
            }
        } else {
            Self {
                quick,
                base,
                idle,
                what_if,
                half_period,
                freqs_frf: frf::frequency_grid(1.0, 500.0, 1.0)?,
                depths_um: vec![5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0],
                sweep_freqs_hz: vec![100.0, 140.0, 200.0, 250.0, 300.0],
                life_passes: 100,
                map,
                map_amps_um,
                map_freqs_hz,
            }
        })
    }

    fn jobs(&self) -> Vec<Job> {
        let mut jobs = vec![Job::Frf(Axis::X), Job::Frf(Axis::Z), Job::HalfPeriod];
        for mode in [Mode::Conventional, Mode::Vibratory] {
            jobs.extend([
                Job::Paper(mode),
                Job::GyroOff(mode),
                Job::WheelLife(mode),
                Job::WhatIf(mode),
            ]);
        }
        for refined in [false, true] {
            for depth in 0..self.depths_um.len() {
                jobs.push(Job::Depth {
                    mode: Mode::Conventional,
                    freq: 0,
                    depth,
                    refined,
                });
                for freq in 0..self.sweep_freqs_hz.len() {
                    jobs.push(Job::Depth {
                        mode: Mode::Vibratory,
                        freq,
                        depth,
                        refined,
                    });
                }
            }
        }
        jobs.extend([Job::MapReference, Job::LongRun]);
        jobs
    }

    /// One pass at `depth_um` at the experimental settings.
    fn sweep_scene(&self, depth_um: f64, freq_hz: f64) -> Scene {
        let mut s = self.base.clone();
        s.wheel.speed_m_per_s = EXPERIMENT_WHEEL_SPEED;
        s.process.depth_of_cut_mm = depth_um * 1e-3;
        s.process.grinding_passes = 1;
        s.t_end_s = crate::model::workpiece_delay_s(&s);
        s.exciter.frequency_hz = freq_hz;
        s.exciter.displacement_amplitude_um = Some(EXPERIMENT_AMPLITUDE_UM);
        s.exciter.force_amplitude_n = None;
        s
    }

    fn life_scene(&self) -> Scene {
        let mut s = self.base.clone();
        s.wheel.speed_m_per_s = EXPERIMENT_WHEEL_SPEED;
        s.process.depth_of_cut_mm = LIFE_DEPTH_MM;
        s.process.grinding_passes = self.life_passes;
        s.t_end_s = f64::from(self.life_passes) * crate::model::workpiece_delay_s(&s);
        s.exciter.frequency_hz = LIFE_FREQUENCY_HZ;
        s.exciter.displacement_amplitude_um = Some(EXPERIMENT_AMPLITUDE_UM);
        s.exciter.force_amplitude_n = None;
        s
    }

    fn run(&self, job: &Job) -> Result<Done, ReproduceError> {
        let metrics = |scene: &Scene, mode| -> Result<RunMetrics, ReproduceError> {
            Ok(jobs::Job::metrics(scene.clone(), mode).run()?.metrics)
        };
        Ok(match *job {
            Job::Frf(axis) => Done::Frf(frf::frequency_response(
                &self.idle,
                axis,
                &self.freqs_frf,
                1,
                None,
            )?),
            Job::Paper(mode) => {
                let record = jobs::Job {
                    keep: jobs::Keep::Samples {
                        every: SAMPLE_EVERY,
                    },
                    ..jobs::Job::metrics(self.base.clone(), mode)
                }
                .run()?;
                Done::Run(Run {
                    metrics: record.metrics,
                    samples: record.samples,
                })
            }
            Job::GyroOff(mode) => {
                let mut s = self.base.clone();
                s.spindle.gyroscopic = false;
                Done::Metrics(metrics(&s, mode)?)
            }
            Job::Depth {
                mode,
                freq,
                depth,
                refined,
            } => {
                let mut s = self.sweep_scene(self.depths_um[depth], self.sweep_freqs_hz[freq]);
                if refined {
                    s.solver.step_s *= 0.5;
                }
                Done::Metrics(metrics(&s, mode)?)
            }
            Job::LongRun => {
                // Run as a session, for the line at the root in each pass.
                let mut s = self.base.clone();
                s.t_end_s = LONG_RUN_S;
                let reports =
                    crate::session::reports(&s, &[Mode::Conventional], false, None, |_, _| {})?;
                let run = reports
                    .runs
                    .into_iter()
                    .next()
                    .ok_or(ReproduceError::Incomplete)?;
                Done::Session(Box::new(run))
            }
            Job::WheelLife(mode) => Done::Metrics(metrics(&self.life_scene(), mode)?),
            Job::MapReference => Done::Metrics(metrics(&self.base, Mode::Conventional)?),
            Job::WhatIf(mode) => Done::Metrics(metrics(&self.what_if, mode)?),
            Job::HalfPeriod => Done::Metrics(metrics(&self.half_period, Mode::Vibratory)?),
        })
    }
}

/// The processes of the report analysed, each checked by twin runs at its rightmost
/// root, and the two charts.
fn stability_study(plan: &Plan) -> Result<StabilityStudy, ReproduceError> {
    let vib = |s: &Scene| s.with_mode(Mode::Vibratory);
    let conv = |s: &Scene| s.with_mode(Mode::Conventional);
    let processes = [
        ("paper, conventional", conv(&plan.base)),
        ("paper, vibratory 140 Hz", vib(&plan.base)),
        ("what-if, conventional", conv(&plan.what_if)),
        ("what-if, vibratory 140 Hz", vib(&plan.what_if)),
        ("paper, vibratory 143.3 Hz", vib(&plan.half_period)),
    ];
    let mut cases = Vec::new();
    for (name, scene) in processes {
        let analysis = stability::analyse(&scene, &stability::Options::default())?;
        let opts = twin::TwinOptions {
            passes: if plan.quick { 14 } else { twin::PASSES },
            skip: if plan.quick { 4 } else { twin::SKIP },
            ..twin::TwinOptions::default()
        };
        let mut runs = twin::measure(
            &scene,
            scene.mode,
            &[analysis.chatter_frequency_hz],
            &opts,
            None,
        )?;
        let twin = runs.pop().ok_or(ReproduceError::Incomplete)?;
        cases.push(StabilityCase {
            name,
            analysis,
            twin,
        });
    }
    let axis = |parameter, from: f64, to: f64, n: usize| ChartAxis {
        parameter,
        values: (0..n)
            .map(|i| from + (to - from) * i as f64 / (n - 1).max(1) as f64)
            .collect(),
    };
    let (nf, na, nw) = if plan.quick { (3, 2, 3) } else { (15, 7, 10) };
    let base = vib(&plan.base);
    let exciter_chart = stability_chart::chart(
        &base,
        &axis(Parameter::ExciterFrequencyHz, 50.0, 400.0, nf),
        &axis(Parameter::ExciterAmplitudeUm, 0.0, 30.0, na),
        None,
    )?;
    let work_speed_chart = stability_chart::chart(
        &base,
        &axis(Parameter::WorkSpeedMPerMin, 1.0, 19.0, nw),
        &axis(Parameter::ExciterAmplitudeUm, 0.0, 30.0, na),
        None,
    )?;
    let mut options = Vec::new();
    type Switch = fn(&mut Scene);
    let switches: [(&'static str, Switch); 5] = [
        ("process.surface = \"position\"", |s| {
            s.process.surface = crate::scene::SurfaceIndex::Position;
        }),
        (
            "process.passes = \"reciprocating\", overrun_mm = 10 (surface by position)",
            |s| {
                s.process.passes = crate::scene::PassPattern::Reciprocating;
                s.process.overrun_mm = Some(10.0);
                s.process.surface = crate::scene::SurfaceIndex::Position;
            },
        ),
        ("contact.filter = \"uniform\"", |s| {
            s.contact.filter = crate::scene::ContactFilter::Uniform;
        }),
        ("exciter.reaction_on_table = true", |s| {
            s.exciter.reaction_on_table = true;
        }),
        ("spindle.gyroscopic_form = \"rigid_rotor\"", |s| {
            s.spindle.gyroscopic_form = crate::scene::GyroscopicForm::RigidRotor;
        }),
    ];
    for (option, switch) in switches {
        for (process, scene) in [
            ("paper, conventional", conv(&plan.base)),
            ("paper, vibratory 140 Hz", vib(&plan.base)),
        ] {
            if option.starts_with("exciter") && scene.mode == Mode::Conventional {
                continue;
            }
            let mut on = scene.clone();
            switch(&mut on);
            let mut gain = [None; 2];
            let mut rms = [0.0; 2];
            for (k, sc) in [&scene, &on].into_iter().enumerate() {
                gain[k] = match stability::analyse(sc, &stability::Options::default()) {
                    Ok(a) => Some(a.gain_per_pass),
                    Err(stability::StabilityError::Reciprocating) => None,
                    Err(e) => return Err(e.into()),
                };
                rms[k] = jobs::Job::metrics(sc.clone(), sc.mode)
                    .run()?
                    .metrics
                    .final_rms_z_um();
            }
            options.push(OptionEffect {
                option,
                process,
                gain_per_pass: gain,
                final_rms_z_um: rms,
            });
        }
    }
    Ok(StabilityStudy {
        cases,
        options,
        exciter_chart,
        work_speed_chart,
    })
}

/// Runs every case with the scenes in `scenes` (the shipped `scenes/` folder).
pub fn reproduce(scenes: &Path, opts: &Options) -> Result<Reproduction, ReproduceError> {
    let start = Instant::now();
    let plan = Plan::new(scenes, opts.quick)?;
    let jobs = plan.jobs();
    let results = jobs::on_threads(opts.threads, || {
        jobs::run_jobs(&jobs, opts.progress.as_ref(), |job| plan.run(job))
    })?;
    let map_points = plan.map.points();
    let map_rows = jobs::on_threads(opts.threads, || {
        study::evaluate_points(&plan.map, &map_points, None)
    })?;
    let vibratory = plan.base.with_mode(Mode::Vibratory);
    // The largest amplitude at the highest frequency: the grid's last point.
    let map_corner = match map_points.last() {
        Some(p) => plan.map.scene(p)?,
        None => return Err(ReproduceError::Map("the plan has no points".into())),
    };
    let accuracy = vec![
        ("conventional", convergence::study(&plan.base, None)?),
        ("vibratory", convergence::study(&vibratory, None)?),
        ("β map corner", convergence::study(&map_corner, None)?),
    ];
    let stability = jobs::on_threads(opts.threads, || stability_study(&plan))??;
    let mut rep = assemble(
        &plan,
        &jobs,
        results,
        &map_rows,
        stability,
        start.elapsed().as_secs_f64(),
    )?;
    rep.accuracy = accuracy;
    rep.wall_s = start.elapsed().as_secs_f64();
    Ok(rep)
}

fn assemble(
    plan: &Plan,
    jobs: &[Job],
    results: Vec<Finished<Result<Done, ReproduceError>>>,
    map_rows: &[study::Row],
    stability: StabilityStudy,
    wall_s: f64,
) -> Result<Reproduction, ReproduceError> {
    let mut timings: Vec<(String, f64)> = Vec::new();
    let mut c = Collected::new(plan.depths_um.len(), plan.sweep_freqs_hz.len());
    for (job, finished) in jobs.iter().zip(results) {
        match timings.iter_mut().find(|(c, _)| c == job.case()) {
            Some((_, t)) => *t += finished.wall_s,
            None => timings.push((job.case().to_string(), finished.wall_s)),
        }
        c.take(job, finished.result?)?;
    }
    let Collected {
        frfs,
        runs,
        gyro,
        life,
        what_if,
        reference,
        half_period,
        long,
        sweep_conv,
        sweep_vib,
        refined_conv,
        refined_vib,
    } = c;
    let missing = || ReproduceError::Incomplete;
    let all = |v: Vec<Option<RunMetrics>>| {
        v.into_iter()
            .collect::<Option<Vec<_>>>()
            .ok_or_else(missing)
    };
    let reference = reference.ok_or_else(missing)?;
    if let Some(failed) = map_rows.iter().find_map(|r| r.error.as_ref()) {
        return Err(ReproduceError::Map(failed.clone()));
    }
    if let Some((_, t)) = timings.iter_mut().find(|(c, _)| c == "beta map") {
        *t += map_rows.iter().map(|r| r.wall_s).sum::<f64>();
    }
    let conventional: Run = runs.0.ok_or_else(missing)?;
    let vibratory: Run = runs.1.ok_or_else(missing)?;
    let long = long.ok_or_else(missing)?;
    let pass_stability_conventional = per_pass(plan, Mode::Conventional, &conventional.metrics);
    let pass_stability_vibratory = per_pass(plan, Mode::Vibratory, &vibratory.metrics);
    let pass_stability_long = long
        .passes
        .iter()
        .map(|p| PassStability::new(&p.metrics, &p.analysis))
        .collect();
    let long_passes = long_passes(&long.passes);
    let long_conventional = long.metrics;
    let beta_map = beta_map(plan, map_rows, &reference);
    // The grit kinematics take a tenth of a second: run here, not as jobs.
    let t_grit_s = 0.5 * crate::model::workpiece_delay_s(&plan.base);
    let grit = [Mode::Conventional, Mode::Vibratory].map(|mode| {
        crate::analysis::kinematics::at_with_chips(&plan.base.with_mode(mode), mode, t_grit_s)
    });
    let [c, v] = grit;
    let grit = [c?, v?];
    let mut rep = Reproduction {
        quick: plan.quick,
        grit,
        frf_x: frfs.0.ok_or_else(missing)?,
        frf_z: frfs.1.ok_or_else(missing)?,
        conventional,
        vibratory,
        long_conventional,
        long_passes,
        pass_stability_conventional,
        pass_stability_vibratory,
        pass_stability_long,
        gyro_off_conventional: gyro.0.ok_or_else(missing)?,
        gyro_off_vibratory: gyro.1.ok_or_else(missing)?,
        depth_sweep: DepthSweep {
            depths_um: plan.depths_um.clone(),
            frequencies_hz: plan.sweep_freqs_hz.clone(),
            amplitude_um: EXPERIMENT_AMPLITUDE_UM,
            wheel_speed_m_per_s: EXPERIMENT_WHEEL_SPEED,
            conventional: all(sweep_conv)?,
            vibratory: sweep_vib.into_iter().map(all).collect::<Result<_, _>>()?,
            conventional_refined: all(refined_conv)?,
            vibratory_refined: refined_vib.into_iter().map(all).collect::<Result<_, _>>()?,
        },
        wheel_life_passes: plan.life_passes,
        wheel_life_conventional: life.0.ok_or_else(missing)?,
        wheel_life_vibratory: life.1.ok_or_else(missing)?,
        beta_map,
        what_if_conventional: what_if.0.ok_or_else(missing)?,
        what_if_vibratory: what_if.1.ok_or_else(missing)?,
        half_period_vibratory: half_period.ok_or_else(missing)?,
        width_mm: plan.base.wheel.width_mm,
        base_scene: plan.base.clone(),
        frf_solver: plan.idle.solver.clone(),
        what_if_scene: plan.what_if.clone(),
        stability,
        accuracy: Vec::new(),
        timings,
        wall_s,
        claims: Vec::new(),
    };
    rep.claims = claims(&rep);
    Ok(rep)
}

/// The jobs' results as they come, each in its place.
struct Collected {
    frfs: (Option<Frf>, Option<Frf>),
    runs: (Option<Run>, Option<Run>),
    gyro: (Option<RunMetrics>, Option<RunMetrics>),
    life: (Option<RunMetrics>, Option<RunMetrics>),
    what_if: (Option<RunMetrics>, Option<RunMetrics>),
    reference: Option<RunMetrics>,
    half_period: Option<RunMetrics>,
    long: Option<crate::session::RunReport>,
    /// `[depth]` and `[frequency][depth]`, at the sweep's step and at half of it.
    sweep_conv: Vec<Option<RunMetrics>>,
    sweep_vib: Vec<Vec<Option<RunMetrics>>>,
    refined_conv: Vec<Option<RunMetrics>>,
    refined_vib: Vec<Vec<Option<RunMetrics>>>,
}

impl Collected {
    fn new(nd: usize, nf: usize) -> Self {
        Self {
            frfs: (None, None),
            runs: (None, None),
            gyro: (None, None),
            life: (None, None),
            what_if: (None, None),
            reference: None,
            half_period: None,
            long: None,
            sweep_conv: vec![None; nd],
            sweep_vib: vec![vec![None; nd]; nf],
            refined_conv: vec![None; nd],
            refined_vib: vec![vec![None; nd]; nf],
        }
    }

    /// Puts the result of `job` in its place.
    fn take(&mut self, job: &Job, done: Done) -> Result<(), ReproduceError> {
        match (job, done) {
            (Job::Frf(Axis::X), Done::Frf(f)) => self.frfs.0 = Some(f),
            (Job::Frf(Axis::Z), Done::Frf(f)) => self.frfs.1 = Some(f),
            (Job::Paper(Mode::Conventional), Done::Run(r)) => self.runs.0 = Some(r),
            (Job::Paper(Mode::Vibratory), Done::Run(r)) => self.runs.1 = Some(r),
            (Job::GyroOff(Mode::Conventional), Done::Metrics(m)) => self.gyro.0 = Some(m),
            (Job::GyroOff(Mode::Vibratory), Done::Metrics(m)) => self.gyro.1 = Some(m),
            (Job::WheelLife(Mode::Conventional), Done::Metrics(m)) => self.life.0 = Some(m),
            (Job::WheelLife(Mode::Vibratory), Done::Metrics(m)) => self.life.1 = Some(m),
            (
                Job::Depth {
                    mode,
                    freq,
                    depth,
                    refined,
                },
                Done::Metrics(m),
            ) => {
                let (conv, vib) = if *refined {
                    (&mut self.refined_conv, &mut self.refined_vib)
                } else {
                    (&mut self.sweep_conv, &mut self.sweep_vib)
                };
                match mode {
                    Mode::Conventional => conv[*depth] = Some(m),
                    Mode::Vibratory => vib[*freq][*depth] = Some(m),
                }
            }
            (Job::LongRun, Done::Session(run)) => self.long = Some(*run),
            (Job::MapReference, Done::Metrics(m)) => self.reference = Some(m),
            (Job::WhatIf(Mode::Conventional), Done::Metrics(m)) => self.what_if.0 = Some(m),
            (Job::WhatIf(Mode::Vibratory), Done::Metrics(m)) => self.what_if.1 = Some(m),
            (Job::HalfPeriod, Done::Metrics(m)) => self.half_period = Some(m),
            (job, _) => return Err(ReproduceError::Mismatch { case: job.case() }),
        }
        Ok(())
    }
}

/// Each pass of a run of the base scene at its own depth, as a session reports it
/// (the base scene has no changes, so its parameters are in force in every pass).
fn per_pass(plan: &Plan, mode: Mode, m: &RunMetrics) -> Vec<PassStability> {
    use rayon::prelude::*;
    let scene = plan.base.with_mode(mode);
    m.passes
        .par_iter()
        .map(|p| PassStability::new(p, &PassAnalysis::of(&scene, mode, p.mean_depth_um)))
        .collect()
}

/// The β map from the sweep engine's rows, beside the conventional reference run.
fn beta_map(plan: &Plan, map_rows: &[study::Row], reference: &RunMetrics) -> BetaMap {
    let column = |name: &str| -> Vec<Vec<f64>> {
        let k = RESULT_COLUMNS.iter().position(|c| *c == name).unwrap_or(0);
        map_rows
            .chunks(plan.map_freqs_hz.len().max(1))
            .map(|row| {
                row.iter()
                    .map(|r| r.results[k].unwrap_or(f64::NAN))
                    .collect()
            })
            .collect()
    };
    BetaMap {
        frequencies_hz: plan.map_freqs_hz.clone(),
        amplitudes_um: plan.map_amps_um.clone(),
        beta: column("beta"),
        final_rms_z_um: column("final_pass_rms_z_um"),
        conventional_final_rms_z_um: reference.final_rms_z_um(),
    }
}

/// The lowest and highest gain per pass of the rightmost root over a run's passes
/// at their own depths, and the frequency of the fastest.
fn gain_range(passes: &[PassStability]) -> (f64, f64, f64) {
    passes.iter().filter_map(|p| p.analysis).fold(
        (f64::INFINITY, f64::NEG_INFINITY, f64::NAN),
        |(lo, hi, f), a| {
            if a.gain_per_pass > hi {
                (
                    lo.min(a.gain_per_pass),
                    a.gain_per_pass,
                    a.chatter_frequency_hz,
                )
            } else {
                (lo.min(a.gain_per_pass), hi, f)
            }
        },
    )
}

/// What a short run's per-pass spectra show of its chatter: how many trailing
/// passes have their dominant line above 100 Hz (not the wheel's 47.7 Hz rotation)
/// and its amplitude in the last; and the range of the wheel line where it dominates.
#[derive(Debug, Clone, Copy, Default)]
struct DominantLines {
    passes: usize,
    last_amplitude_um: f64,
    wheel_lo_um: f64,
    wheel_hi_um: f64,
}

fn dominant_lines(m: &RunMetrics) -> DominantLines {
    let line = |p: &&PassMetrics| {
        p.dominant_frequency_hz
            .zip(p.dominant_amplitude_um)
            .map(|(f, a)| (p.pass, f, a))
    };
    // Complete passes only: the last, cut short by the run's end, has a coarser
    // spectrum.
    let full = m.passes.iter().map(|p| p.duration_s).fold(0.0, f64::max);
    let complete: Vec<&PassMetrics> = m
        .passes
        .iter()
        .filter(|p| p.duration_s >= 0.99 * full)
        .collect();
    // The trailing passes that ring above 100 Hz: where the chatter line has taken
    // over from the wheel's and stays.
    let lines: Vec<(u32, f64, f64)> = complete.iter().filter_map(line).collect();
    let from = lines
        .iter()
        .rposition(|(_, f, _)| *f <= 100.0)
        .map_or(0, |i| i + 1);
    let chatter: Vec<(u32, f64, f64)> = lines[from..].to_vec();
    let wheel: Vec<f64> = complete
        .iter()
        .filter_map(line)
        .filter(|(_, f, _)| *f <= 100.0)
        .map(|(_, _, a)| a)
        .collect();
    let Some(last) = chatter.last() else {
        return DominantLines::default();
    };
    DominantLines {
        passes: chatter.len(),
        last_amplitude_um: last.2,
        wheel_lo_um: wheel.iter().copied().fold(f64::INFINITY, f64::min),
        wheel_hi_um: wheel.iter().copied().fold(0.0, f64::max),
    }
}

/// One pass of the 3 s run: its line at the rightmost root (fitted over the pass,
/// as a session reports it) beside the gain the pass before predicts for it.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct LongPass {
    pub pass: u32,
    pub mean_depth_um: f64,
    pub out_of_contact_share: f64,
    pub root_hz: f64,
    pub line_amplitude_um: f64,
    /// The line's amplitude over the last pass's, and the gain per pass the last
    /// pass's analysis gives.
    pub line_growth: Option<f64>,
    pub predicted_gain: Option<f64>,
    /// The Hann-windowed peak of the pass, for comparison.
    pub dominant_hz: Option<f64>,
    pub dominant_amplitude_um: Option<f64>,
}

/// The complete passes of the 3 s run (the last, cut short by the run's end, has a
/// coarser spectrum).
fn long_passes(passes: &[crate::session::PassReport]) -> Vec<LongPass> {
    let full = passes
        .iter()
        .map(|p| p.metrics.duration_s)
        .fold(0.0, f64::max);
    let mut out = Vec::new();
    for (k, p) in passes.iter().enumerate() {
        let (Some(root), Some(line)) = (p.root(), p.chatter) else {
            continue;
        };
        if p.metrics.duration_s < 0.99 * full {
            continue;
        }
        out.push(LongPass {
            pass: p.metrics.pass,
            mean_depth_um: p.metrics.mean_depth_um,
            out_of_contact_share: p.metrics.out_of_contact_share,
            root_hz: root.chatter_frequency_hz,
            line_amplitude_um: line.amplitude_um,
            line_growth: line.growth,
            predicted_gain: k
                .checked_sub(1)
                .and_then(|j| passes[j].root())
                .map(|r| r.gain_per_pass),
            dominant_hz: p.metrics.dominant_frequency_hz,
            dominant_amplitude_um: p.metrics.dominant_amplitude_um,
        });
    }
    out
}

/// How the 3 s run's line at the root grows over the passes of the run's second half
/// where the wheel keeps contact (in the first, the roots the entry into the cut
/// seeded beside it still mix into the fit): the range of its growth, its largest
/// departure from the gain the pass before predicts, and the largest growth of the
/// Hann-windowed peak.
struct LongGrowth {
    first_pass: u32,
    last_pass: u32,
    first_um: f64,
    last_um: f64,
    growth_lo: f64,
    growth_hi: f64,
    off_gain: f64,
    hann_hi: f64,
}

impl LongGrowth {
    fn of(passes: &[LongPass]) -> Self {
        let mut g = Self {
            first_pass: 0,
            last_pass: 0,
            first_um: f64::NAN,
            last_um: f64::NAN,
            growth_lo: f64::INFINITY,
            growth_hi: f64::NEG_INFINITY,
            off_gain: 0.0,
            hann_hi: f64::NEG_INFINITY,
        };
        let second_half = passes.len() / 2;
        for (k, p) in passes.iter().enumerate().skip(second_half) {
            let (Some(growth), Some(gain)) = (p.line_growth, p.predicted_gain) else {
                continue;
            };
            if p.out_of_contact_share > 0.0 {
                continue;
            }
            if g.first_pass == 0 {
                g.first_pass = p.pass;
                g.first_um = p.line_amplitude_um;
            }
            g.last_pass = p.pass;
            g.last_um = p.line_amplitude_um;
            g.growth_lo = g.growth_lo.min(growth);
            g.growth_hi = g.growth_hi.max(growth);
            g.off_gain = g.off_gain.max((growth / gain - 1.0).abs());
            let before = k
                .checked_sub(1)
                .and_then(|j| passes[j].dominant_amplitude_um);
            if let Some((a, b)) = p.dominant_amplitude_um.zip(before) {
                g.hann_hi = g.hann_hi.max(a / b);
            }
        }
        g
    }
}

/// RMS of the last complete pass over that of the first spark-out pass.
fn growth(m: &RunMetrics) -> f64 {
    m.final_rms_z_um() / m.passes.get(1).map_or(f64::NAN, |p| p.rms_z_rel_um)
}

/// Relative change `(b − a) / a`.
fn change(a: f64, b: f64) -> f64 {
    (b - a) / a
}

/// A frequency agrees within this much, and in part within `FREQ_ROUGH` of the paper's.
pub const FREQ_CLOSE_HZ: f64 = 5.0;
pub const FREQ_ROUGH: f64 = 0.2;
/// A difference between the modes counts when it exceeds this fraction.
pub const SIGNIFICANT: f64 = 0.01;

/// Figures of a scene's spindle that the reasons quote, computed from its parameters.
struct SpindleFigures {
    /// The tilt modes √((k4 + k5)·l3²/Bz)/2π (Hz) and their bearing stiffness k4 (N/m).
    tilt_hz: [f64; 2],
    stiffness_n_per_m: [f64; 2],
    /// c4 + c5 (N·s/m) and the tilt modes' damping ratios.
    damping_ns_per_m: [f64; 2],
    damping_ratio: [f64; 2],
    /// The gyroscopic coefficient J·ω0/l4² (N·s/m).
    gyroscopic_ns_per_m: f64,
}

fn spindle_figures(scene: &Scene) -> SpindleFigures {
    let s = &scene.spindle;
    let l3 = s.l3_m;
    let pairs = [
        (s.k4x_n_per_m, s.k5x_n_per_m, s.c4x_ns_per_m, s.c5x_ns_per_m),
        (s.k4z_n_per_m, s.k5z_n_per_m, s.c4z_ns_per_m, s.c5z_ns_per_m),
    ];
    let stiffness = |(k4, k5, _, _): (f64, f64, f64, f64)| (k4 + k5) * l3 * l3;
    let damping = |(_, _, c4, c5): (f64, f64, f64, f64)| (c4 + c5) * l3 * l3;
    SpindleFigures {
        tilt_hz: pairs.map(|p| (stiffness(p) / s.bz_kg_m2).sqrt() / (2.0 * std::f64::consts::PI)),
        stiffness_n_per_m: pairs.map(|p| p.0),
        damping_ns_per_m: pairs.map(|p| p.2 + p.3),
        damping_ratio: pairs.map(|p| damping(p) / (2.0 * (stiffness(p) * s.bz_kg_m2).sqrt())),
        gyroscopic_ns_per_m: scene.wheel.polar_inertia_kg_m2
            * crate::model::wheel_speed_rad_per_s(scene)
            / (s.l4_m * s.l4_m),
    }
}

/// Every claim of the paper beside what the model gives, one function per figure.
fn claims(r: &Reproduction) -> Vec<Claim> {
    let mut out = frf_claims(r);
    out.push(conventional_claim(r));
    out.push(vibratory_claim(r));
    out.push(gyroscopic_claim(r));
    out.push(beta_claim(r));
    out.extend(removal_claims(r));
    out.push(g_ratio_claim(r));
    out
}

/// The idle spindle's resonances (Fig. 7).
fn frf_claims(r: &Reproduction) -> Vec<Claim> {
    let base = spindle_figures(&r.base_scene);
    let mut out = Vec::new();
    for (axis, frf, paper_hz) in [
        ("x", &r.frf_x, paper::RESONANCE_X_HZ),
        ("z", &r.frf_z, paper::RESONANCE_Z_HZ),
    ] {
        let d = (frf.peak_modal_hz - paper_hz).abs();
        let verdict = if d <= FREQ_CLOSE_HZ {
            Verdict::Agrees
        } else if d <= FREQ_ROUGH * paper_hz {
            Verdict::AgreesInPart
        } else {
            Verdict::Disagrees
        };
        out.push(Claim {
            claim: if axis == "x" { "resonance of the idle spindle in x (Fig. 7a)" } else { "resonance of the idle spindle in z (Fig. 7b)" },
            paper: format!("{paper_hz:.0} Hz"),
            model: format!("{:.1} Hz (sweep {:.1} Hz)", frf.peak_modal_hz, frf.peak_sweep_hz),
            verdict,
            reason: format!(
                "The peak is the spindle tilt mode, √((k4 + k5)·l3²/Bz)/2π with Table 1's bearing \
                 stiffness: {:.1} Hz in x (k = {:.3e} N/m) and {:.1} Hz in z (k = {:.3e} N/m). \
                 With these values the x mode must lie above the z mode; the paper's order is \
                 the reverse, so its labels may be swapped or its model used values not in Table 1.",
                base.tilt_hz[0], base.stiffness_n_per_m[0], base.tilt_hz[1], base.stiffness_n_per_m[1]
            ),
        });
    }
    out
}

/// The conventional process's waviness (Figs. 9a, 11a). One rule for it and the
/// vibratory row: a waviness grows pass by pass where the rightmost root at the
/// pass's own depth has a gain above 1.
fn conventional_claim(r: &Reproduction) -> Claim {
    let weak = spindle_figures(&r.what_if_scene);
    let (gc, gv) = (
        growth(&r.conventional.metrics),
        growth(&r.vibratory.metrics),
    );
    let wc = growth(&r.what_if_conventional);
    let st = &r.stability;
    let per_pass = |c: &StabilityCase| c.analysis.gain_per_pass;
    let (pc, wc_case) = (&st.cases[0], &st.cases[2]);
    let (conv_lo, conv_hi, conv_hz) = gain_range(&r.pass_stability_conventional);
    let depth_range = |ps: &[PassStability]| {
        ps.iter()
            .filter_map(|p| p.analysis.map(|a| a.depth_um))
            .fold((f64::INFINITY, 0.0f64), |(a, b), d| (a.min(d), b.max(d)))
    };
    let (d_lo, d_hi) = depth_range(&r.pass_stability_conventional);
    let short = dominant_lines(&r.conventional.metrics);
    let long = LongGrowth::of(&r.long_passes);
    let half_spacing = 0.5 / pc.analysis.workpiece_delay_s;
    let why_rms = format!(
        "The run's own RMS ratio (last complete pass over the first spark-out pass, {gc:.2} \
         conventional, {gv:.2} vibratory) cannot show it: the chatter line, seeded at \
         nanometres by the entry into the cut, grows ×{conv_lo:.2}–×{conv_hi:.2} per pass, \
         so over the six spark-out passes of a 1 s run it reaches {:.3} µm (the run's \
         dominant line in {} of them), below the unbalance line at the wheel's rotation \
         ({:.1} Hz, {:.3}–{:.3} µm) of which the RMS of the total motion is made. Run for 3 s \
         ({} passes), the run's own line at the rightmost root, fitted over each whole pass, \
         grows from {:.3} µm in pass {} to {:.3} µm in pass {}, ×{:.4}–×{:.4} per pass \
         over the run's second half in contact, within {:.2} % of the gain the pass before \
         predicts (the table of the 3 s run below; in the first half the roots the entry \
         into the cut seeded beside it still mix into the fit). The Hann-windowed peak of a pass reads up to ×{:.3}: it mixes in the \
         neighbouring roots, {half_spacing:.1} Hz either side within a pass's resolution, \
         which the entry into the cut seeded as strongly and which grow more slowly \
         (docs/model.md §8.8).",
        short.last_amplitude_um,
        short.passes,
        crate::model::wheel_frequency_hz(&r.base_scene),
        short.wheel_lo_um,
        short.wheel_hi_um,
        r.long_conventional.passes.len(),
        long.first_um,
        long.first_pass,
        long.last_um,
        long.last_pass,
        long.growth_lo,
        long.growth_hi,
        100.0 * long.off_gain,
        long.hann_hi,
    );
    Claim {
        claim: "conventional: the relative z vibration grows pass by pass (Figs. 9a, 11a)",
        paper: "grows, with beating".into(),
        model: format!(
            "the line at the rightmost root grows ×{:.4}–×{:.4} per pass in the 3 s run (passes {}–{}, within {:.2} % of the gain); that root at the passes' own depths ({d_lo:.2}–{d_hi:.2} µm): ×{conv_lo:.4}–×{conv_hi:.4} per pass at {conv_hz:.1} Hz; at steady infeed at the set depth (5 µm, not reached in these runs) ×{:.4} at {:.1} Hz, twin runs ×{:.4}",
            long.growth_lo,
            long.growth_hi,
            long.first_pass,
            long.last_pass,
            100.0 * long.off_gain,
            per_pass(pc),
            pc.analysis.chatter_frequency_hz,
            pc.twin.gain_per_pass
        ),
        verdict: if conv_hi > 1.0 {
            Verdict::Agrees
        } else {
            Verdict::Disagrees
        },
        reason: format!(
            "Linearised at each pass's own mean depth (docs/model.md §8), a waviness near \
             {conv_hz:.1} Hz grows ×{conv_lo:.4}–×{conv_hi:.4} per pass; at the set depth the \
             rightmost root lies at {:.1} Hz (×{:.4}), and twin runs of the simulator seeded \
             there measure ×{:.4}. {why_rms} With the what-if bearings (`scenes/{WHAT_IF_SCENE}`, \
             {:.0} N·s/m, tilt-mode damping ratios {:.3} in x and {:.3} in z) the gain at the \
             set depth is ×{:.3} per pass at {:.1} Hz (twin ×{:.3}) and the RMS grows {wc:.2}× \
             over the spark-out.",
            pc.analysis.chatter_frequency_hz,
            per_pass(pc),
            pc.twin.gain_per_pass,
            r.what_if_scene.spindle.c4x_ns_per_m,
            weak.damping_ratio[0],
            weak.damping_ratio[1],
            per_pass(wc_case),
            wc_case.analysis.chatter_frequency_hz,
            wc_case.twin.gain_per_pass,
        ),
    }
}

/// The vibratory process's waviness (Figs. 9b, 11b), by the conventional row's rule.
fn vibratory_claim(r: &Reproduction) -> Claim {
    let gv = growth(&r.vibratory.metrics);
    let st = &r.stability;
    let per_pass = |c: &StabilityCase| c.analysis.gain_per_pass;
    let (pc, pv, wc_case, wv_case, half) = (
        &st.cases[0],
        &st.cases[1],
        &st.cases[2],
        &st.cases[3],
        &st.cases[4],
    );
    let (conv_lo, conv_hi, _) = gain_range(&r.pass_stability_conventional);
    let (vib_lo, vib_hi, vib_hz) = gain_range(&r.pass_stability_vibratory);
    // How much the vibration can change the gain: the largest relative change from
    // zero amplitude in the work-speed chart.
    let ws = &st.work_speed_chart;
    let nx = ws.x.values.len();
    let (best_change, best_speed, best_amp) = ws
        .points
        .iter()
        .enumerate()
        .map(|(i, p)| {
            (
                p.gain_per_pass / ws.points[i % nx].gain_per_pass - 1.0,
                p.x,
                p.y,
            )
        })
        .fold((0.0f64, 0.0, 0.0), |a, b| {
            if b.0.abs() > a.0.abs() { b } else { a }
        });
    // The exciter's own effect: the harmonic map against the LTI loop of the same
    // machine (table on its guideways) at the same operating point.
    let lti_vib = pv
        .analysis
        .harmonic
        .as_ref()
        .map_or(pv.analysis.gain_per_pass, |h| h.exciter_off_gain_per_pass);
    let vib_change = pv.analysis.gain_per_pass - lti_vib;
    let against_conventional = pv.analysis.gain_per_pass - pc.analysis.gain_per_pass;
    let spectral = pv.analysis.harmonic.as_ref().map_or(f64::NAN, |h| {
        h.max_spectral_radius.value - h.exciter_off_max_pass_transfer
    });
    let spectral_conv = pv.analysis.harmonic.as_ref().map_or(f64::NAN, |h| {
        h.max_spectral_radius.value - pc.analysis.max_pass_transfer.value
    });
    Claim {
        claim: "vibratory: relative z vibration stays at the same level (Figs. 9b, 11b)",
        paper: "bounded, lower than conventional".into(),
        model: format!(
            "rightmost Floquet root at the passes' own depths ×{vib_lo:.4}–×{vib_hi:.4} per pass at {vib_hz:.1} Hz (conventional ×{conv_lo:.4}–×{conv_hi:.4}); the RMS grows {gv:.2}× at 140 Hz, where a pass holds f·τ_p = {:.2} periods (build-up {:.1}), and {:.2}× at 143.3 Hz ({:.2} periods, build-up {:.2})",
            pv.analysis.exciter_cycles_per_pass,
            pv.analysis.build_up,
            growth(&r.half_period_vibratory),
            half.analysis.exciter_cycles_per_pass,
            half.analysis.build_up,
        ),
        // The same rule as the conventional row: the root at the passes' depths.
        verdict: if vib_hi <= 1.0 {
            Verdict::Agrees
        } else if vib_hi < conv_hi * (1.0 - SIGNIFICANT) {
            Verdict::AgreesInPart
        } else {
            Verdict::Disagrees
        },
        reason: format!(
            "By the rule of the conventional row, a waviness grows here as there. At steady \
             infeed at the set depth the exciter changes the rightmost root's gain by {:+.1e} \
             and the largest spectral radius by {:+.1e} against the same machine with the \
             exciter off (table released; harmonic pass map, docs/model.md §8.5; twin runs \
             ×{:.4}), and by {:+.1e} and {:+.1e} against the conventional process (table \
             blocked): at 10 m/min the oscillation speed is {:.1} % of the feed and the process \
             coefficients vary by a few per cent over the exciter period. The growth of the \
             vibratory RMS is forced, not chatter: each pass's exciter waviness ({:.3} µm) \
             meets the next in phase when f·τ_p is a whole number and builds up \
             (1/|1 − P·e^(−iωτ_p)| = {:.1}); at 143.3 Hz it alternates in sign and stays \
             bounded ({:.2}). The vibration can change the gain by O(1) only when the \
             oscillation speed approaches the feed: the largest change on the chart over work \
             speed × amplitude is {:+.1} % at {:.1} m/min and {:.0} µm. The what-if process \
             gives ×{:.3} per pass with vibration against ×{:.3} without.",
            vib_change,
            spectral,
            pv.twin.gain_per_pass,
            against_conventional,
            spectral_conv,
            100.0 * pv.analysis.harmonic.as_ref().map_or(0.0, |h| h.speed_ratio),
            pv.analysis
                .harmonic
                .as_ref()
                .map_or(0.0, |h| h.forced_waviness_um),
            pv.analysis.build_up,
            half.analysis.build_up,
            100.0 * best_change,
            best_speed,
            best_amp,
            per_pass(wv_case),
            per_pass(wc_case),
        ),
    }
}

/// The gyroscopic term's effect.
fn gyroscopic_claim(r: &Reproduction) -> Claim {
    let base = spindle_figures(&r.base_scene);
    // The measures it is judged by, each of the whole run: mean F_n, the material
    // removed, the RMS of z_rel over every pass, and the gain per pass at the set
    // depth; a difference counts above SIGNIFICANT, as every difference of the report.
    let measures = |on: &RunMetrics, off: &RunMetrics| {
        [
            change(on.mean_fn_n, off.mean_fn_n),
            change(on.material_removed_mm3, off.material_removed_mm3),
            change(run_rms_um(on), run_rms_um(off)),
        ]
    };
    let conv = measures(&r.conventional.metrics, &r.gyro_off_conventional);
    let vib = measures(&r.vibratory.metrics, &r.gyro_off_vibratory);
    let mut off_scene = r.base_scene.with_mode(Mode::Conventional);
    off_scene.spindle.gyroscopic = false;
    let gain_off = stability::analyse(&off_scene, &stability::Options::default())
        .map_or(f64::NAN, |s| s.gain_per_pass);
    let gain_change = change(r.stability.cases[0].analysis.gain_per_pass, gain_off);
    let worst = conv
        .iter()
        .chain(&vib)
        .chain([&gain_change])
        .map(|c| c.abs())
        .fold(0.0, f64::max);
    let names = ["mean F_n", "removal", "RMS of z_rel over the run"];
    let mut above: Vec<String> = [("conventional", conv), ("vibratory", vib)]
        .iter()
        .flat_map(|(mode, m)| {
            m.iter()
                .zip(names)
                .filter(|(c, _)| c.abs() > SIGNIFICANT)
                .map(move |(c, n)| format!("{n} ({mode}, {:+.2} %)", 100.0 * c))
        })
        .collect();
    if gain_change.abs() > SIGNIFICANT {
        let on = r.stability.cases[0].analysis.gain_per_pass;
        above.push(format!(
            "the gain per pass ({:+.2} %: ×{on:.4} against ×{gain_off:.4}, so {:+.0} % over ten passes)",
            100.0 * gain_change,
            100.0 * ((gain_off / on).powi(10) - 1.0)
        ));
    }
    let exceeds = if above.is_empty() {
        "No measure does.".to_string()
    } else {
        format!("Above it: {}.", above.join("; "))
    };
    let words = |m: [f64; 3]| {
        format!(
            "mean F_n {:+.2} %, removal {:+.2} %, RMS of z_rel over the run {:+.2} %",
            100.0 * m[0],
            100.0 * m[1],
            100.0 * m[2]
        )
    };
    Claim {
        claim: "the gyroscopic effect is not significant",
        paper: "no significant effect".into(),
        model: format!(
            "switching it off changes, conventional: {}; vibratory: {}; the gain per pass at the set depth {:+.3} %",
            words(conv),
            words(vib),
            100.0 * gain_change
        ),
        verdict: if worst.is_finite() && worst < SIGNIFICANT {
            Verdict::Agrees
        } else {
            Verdict::Disagrees
        },
        reason: format!(
            "J·ω0/l4² = {:.0} N·s/m, small against {:.0}–{:.0} N·s/m of bearing damping. \
             Judged, as every difference between two runs here, by whether any measure of \
             the whole run changes by more than {:.0} %. {exceeds} (The RMS of the last pass \
             alone, {:.3} µm, is too small a motion to judge by: switching the term off \
             moves it {:+.2} %.)",
            base.gyroscopic_ns_per_m,
            base.damping_ns_per_m[0].min(base.damping_ns_per_m[1]),
            base.damping_ns_per_m[0].max(base.damping_ns_per_m[1]),
            100.0 * SIGNIFICANT,
            r.conventional.metrics.final_rms_z_um(),
            100.0
                * change(
                    r.conventional.metrics.final_rms_z_um(),
                    r.gyro_off_conventional.final_rms_z_um()
                ),
        ),
    }
}

/// The RMS of z_rel about each pass's mean, over all the passes of a run (each
/// weighted by its length).
fn run_rms_um(m: &RunMetrics) -> f64 {
    let (sum, time) = m.passes.iter().fold((0.0, 0.0), |(s, t), p| {
        (s + p.rms_z_rel_um.powi(2) * p.duration_s, t + p.duration_s)
    });
    (sum / time).sqrt()
}

/// The dynamic relief over the depth sweep (Fig. 13).
fn beta_claim(r: &Reproduction) -> Claim {
    let sweep = &r.depth_sweep;
    let betas: Vec<f64> = sweep
        .vibratory
        .iter()
        .flat_map(|row| {
            row.iter()
                .zip(&sweep.conventional)
                .map(|(v, c)| v.beta_against(c))
        })
        .collect();
    let beta_mean = betas.iter().sum::<f64>() / betas.len().max(1) as f64;
    let beta_min = betas.iter().copied().fold(f64::INFINITY, f64::min);
    // The largest speed ratio of the sweep's oscillation, 2πfA/v0, and the exponent of
    // the speed in eq. (13).
    let amplitude = sweep.amplitude_um;
    let f_max = sweep.frequencies_hz.iter().copied().fold(0.0, f64::max);
    let v0 = r.base_scene.process.feed_m_per_min;
    let delta = std::f64::consts::TAU * f_max * amplitude * 1e-6 / (v0 / 60.0);
    let p = 2.0 * r.base_scene.process.epsilon - 1.0;
    Claim {
        claim: "dynamic relief β ≈ 0.5 over the depths of cut (Fig. 13)",
        paper: format!("β ≈ {}", paper::BETA),
        model: format!(
            "β = {beta_mean:.4} on average (lowest {beta_min:.4}), 5–40 µm × 100–300 Hz, 15 µm"
        ),
        verdict: if (beta_mean - paper::BETA).abs() < 0.1 {
            Verdict::Agrees
        } else if beta_mean < 1.0 - 0.05 {
            Verdict::AgreesInPart
        } else {
            Verdict::Disagrees
        },
        reason: format!(
            "Eq. (13) depends on the speed only through (v_w/v_s)^(2ε−1) = (v_w/v_s)^{p:.1}; a \
             {amplitude} µm oscillation changes v_w by at most ±{:.0} % ({f_max} Hz, v0 = {v0} \
             m/min), and the mean of (1 + δ sin)^{p:.1} falls only by ~{:.2}·δ². At high \
             frequency the exciter's moment about the tilt axis (eq. 8, F_w2·l2) drives the \
             oscillating table's tilt mode ({:.0} Hz) and moves the contact vertically by \
             micrometres, which raises the mean force (β > 1 in the map). The measured relief \
             comes from what the lumped model does not contain: chip formation, wheel loading \
             and self-sharpening. No parameter of the published model gives β ≈ 0.5 short of \
             an oscillation faster than the feed (intermittent cutting).",
            100.0 * delta,
            // The mean of (1 + δ sin φ)^p is 1 + p(p − 1)δ²/4 + O(δ⁴).
            -p * (p - 1.0) / 4.0,
            tilt_mode_hz(&r.base_scene),
        ),
    }
}

/// The oscillating table's tilt mode on its guideways: the vibratory machine's mode
/// with the most of its energy in α2y (Hz).
fn tilt_mode_hz(scene: &Scene) -> f64 {
    crate::model::Structure::new(scene, Mode::Vibratory)
        .modes()
        .into_iter()
        .max_by(|a, b| share(a).total_cmp(&share(b)))
        .map_or(f64::NAN, |m| m.frequency_hz)
}

/// A mode's share of energy in the oscillating table's tilt.
fn share(mode: &crate::model::NaturalMode) -> f64 {
    mode.shares
        .iter()
        .find(|(i, _)| *i == crate::model::dof::A2Y)
        .map_or(0.0, |s| s.1)
}

/// The actual depth and the material removed (Figs. 14, 15), per regime: where the
/// vibratory runs keep contact, and where they cut intermittently; each with the
/// refinement error of its change.
fn removal_claims(r: &Reproduction) -> Vec<Claim> {
    let sweep = &r.depth_sweep;
    let mut out = Vec::new();
    let paper_change = change(
        r.conventional.metrics.actual_depth_um,
        r.vibratory.metrics.actual_depth_um,
    );
    let points = sweep.points();
    for intermittent in [false, true] {
        let row: Vec<&RemovalPoint> = points
            .iter()
            .filter(|p| (p.out_of_contact > INTERMITTENT) == intermittent)
            .collect();
        if row.is_empty() {
            continue;
        }
        let more = row.iter().filter(|p| p.removes_more()).count();
        let (lo, hi) = row
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                (a.min(p.change), b.max(p.change))
            });
        let mut frequencies: Vec<f64> = row.iter().map(|p| p.frequency_hz).collect();
        frequencies.dedup();
        let names: Vec<String> = frequencies.iter().map(|f| format!("{f:.0}")).collect();
        out.push(Claim {
            claim: if intermittent {
                "vibration gives a higher actual depth of cut and more material removed (Figs. 14, 15): where the wheel cuts intermittently"
            } else {
                "vibration gives a higher actual depth of cut and more material removed (Figs. 14, 15): where the wheel keeps contact"
            },
            paper: "higher, up to the full set depth above 200 Hz".into(),
            model: format!(
                "more at {more} of {} points ({:+.1} to {:+.1} %; {} Hz, out of contact {} 1 % of the pass)",
                row.len(),
                100.0 * lo,
                100.0 * hi,
                names.join(", "),
                if intermittent { "above" } else { "at most" }
            ),
            verdict: Verdict::by_points(more, row.len()),
            reason: format!(
                "Point by point (the depth sweep's table below): a point removes more where \
                 its change exceeds {:.0} % and its own refinement error (the run again at half \
                 the step); a point cuts intermittently where the wheel is out of contact for \
                 more than {:.0} % of the pass. {}In the paper's own scene (one pass at the set \
                 depth, then spark-out; the exciter as the paper sets it) vibration removes \
                 {:.4} µm against {:.4} µm ({:+.3} %).",
                100.0 * SIGNIFICANT,
                100.0 * INTERMITTENT,
                if intermittent {
                    format!(
                        "Where the wheel leaves the work for part of each period, the exciter's \
                         moment about the tilt axis (eq. 8, F_w2·l2) drives the oscillating \
                         table's tilt mode ({:.0} Hz) and moves the contact vertically by \
                         micrometres; the wavier cut removes more of the stock the deflected \
                         machine left, the more the shallower the cut. The contact law is \
                         weakly singular at each loss of contact, so these figures converge \
                         slowly (the errors shown). ",
                        tilt_mode_hz(&r.base_scene)
                    )
                } else {
                    "Where the wheel keeps contact the force, and with it the deflection and \
                     the depth, hardly changes (β ≈ 1), so vibration removes no more. The \
                     paper attributes its higher removal to cleaner, sharper grits, which the \
                     lumped model does not contain. "
                        .to_string()
                },
                r.vibratory.metrics.actual_depth_um,
                r.conventional.metrics.actual_depth_um,
                100.0 * paper_change
            ),
        });
    }
    out
}

/// The G-ratio over a wheel's life (Fig. 16).
fn g_ratio_claim(r: &Reproduction) -> Claim {
    let (lc, lv) = (&r.wheel_life_conventional, &r.wheel_life_vibratory);
    let g = |m: &RunMetrics| m.g_ratio.unwrap_or(f64::NAN);
    let g_gain = change(g(lc), g(lv));
    Claim {
        claim: "vibration gives a better G-ratio (Fig. 16)",
        paper: "higher G-ratio with vibration".into(),
        model: format!(
            "G = {:.2} conventional, {:.2} vibratory ({:+.3} %)",
            g(lc),
            g(lv),
            100.0 * g_gain
        ),
        // The same significance rule as every difference between the modes.
        verdict: if g_gain > SIGNIFICANT {
            Verdict::Agrees
        } else {
            Verdict::Disagrees
        },
        reason: format!(
            "G is the material removed over the wheel's wear, and the wear law (Archard: wear \
             ∝ v_s·∫F_n dt) follows the force: over the life, vibration changes the removal \
             by {:+.3} % and the wear by {:+.3} % (the mean F_n by {:+.3} %), so G by {:+.3} \
             %, {} the {:.0} % a difference between the modes must exceed to count.",
            100.0 * change(lc.material_removed_mm3, lv.material_removed_mm3),
            100.0 * change(lc.wheel_wear_mm3, lv.wheel_wear_mm3),
            100.0 * change(lc.mean_fn_n, lv.mean_fn_n),
            100.0 * g_gain,
            if g_gain.abs() > SIGNIFICANT {
                "above"
            } else {
                "below"
            },
            100.0 * SIGNIFICANT
        ),
    }
}
