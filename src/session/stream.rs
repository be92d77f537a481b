//! The simulation thread's side of a live or recorded run: one or both modes are
//! advanced side by side (always the one that lags), and every sample goes out as a
//! plain [`Frame`] over a bounded channel, paced to a chosen speed. Everything the
//! recording shows is computed here, once: each pass's report where it ends, the
//! live figures in every sample, the grits' chips and the captions' texts.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use std::collections::VecDeque;

use crossbeam_channel::{Receiver, Sender};

use super::captions::{Captions, Figures};
use super::chips::{ChipFrame, ChipTracker, GritDrawing};
use super::report::{Motions, PassReport};
use crate::scene::{Control, ControlState, Event, Mode, Scene};
use crate::sim::{
    self, Metrics, Progress, RunMetrics, Sample, SimError, Simulation, dynamic_relief,
};

/// What the simulation thread sends; no viewer types.
// PERF: samples are nearly all the traffic; boxing them would allocate on every step.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum Frame {
    /// A run of `mode` starts (sent once per mode, before its samples).
    Begin { mode: Mode, scene: Box<Scene> },
    Sample {
        mode: Mode,
        sample: Sample,
        stats: LiveStats,
    },
    /// Something worth noting at `t_s`: a pass start, the end of infeed, a warning.
    Event {
        mode: Mode,
        t_s: f64,
        message: String,
        warning: bool,
    },
    /// The workpiece's surface profile after `pass` (`process.surface = "position"`):
    /// the depth cut below the stock at points `spacing_m` apart from its start.
    Profile {
        mode: Mode,
        pass: u32,
        spacing_m: f64,
        cut_m: Vec<f32>,
    },
    /// A pass is over: its report (metrics, spectra, the parameters in force, the
    /// analysis at its own depth, its verdict and chips).
    Pass { mode: Mode, report: Box<PassReport> },
    /// One grit's chip, for the plots of the "one grit" view.
    Chip { mode: Mode, chip: ChipFrame },
    /// What the "one grit" view draws now.
    Grit {
        mode: Mode,
        t_s: f64,
        drawing: Box<GritDrawing>,
    },
    /// A lesson's caption, from its time on, filled with the figures every run
    /// had at that time.
    Caption { t_s: f64, text: String },
    /// The controllable parameters of `mode`'s run, at the start and after a change.
    Controls {
        mode: Mode,
        t_s: f64,
        state: ControlState,
    },
    /// The run starts again from t = 0; the recording's time line goes on from `at_s`.
    Restart { at_s: f64 },
    /// The 3D view's exaggerations change.
    Exaggerate(Exaggeration),
    /// The run of `mode` is over (`interrupted` if it was stopped early).
    End {
        mode: Mode,
        metrics: Box<RunMetrics>,
        interrupted: bool,
    },
    /// The control run of a scene with changes: the same scene without its events
    /// (in the last mode of a comparison), so that a lesson shows what its change
    /// changed.
    Control(ControlFrame),
}

/// What the control run sends: its samples, its passes and its end.
// PERF: as in `Frame`, samples are nearly all the traffic and stay unboxed.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum ControlFrame {
    /// The control run starts, in this mode.
    Begin(Mode),
    Sample {
        sample: Sample,
        stats: LiveStats,
    },
    Pass(Box<PassReport>),
    End(Box<RunMetrics>),
}

/// What the stream derives from a run as it goes, computed here once and carried in
/// every sample frame (the viewer plots and draws it, the panel shows it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LiveStats {
    /// Mean F_n since the run (re)started (N).
    pub mean_fn_n: f64,
    /// RMS of the relative z motion over the last few wheel revolutions (µm).
    pub rms_z_rel_um: f64,
    /// The running dynamic relief, on the vibratory run's samples in compare mode.
    pub beta: Option<f64>,
    /// The relative z motion's mean over the pass so far (m): z_rel less it is its
    /// dynamic part.
    pub z_rel_pass_mean_m: f64,
    /// The frequencies of the wheel, the exciter and the chatter predicted.
    pub motions: Motions,
}

/// What the 3D views exaggerate, each by its own factor: the machine's deflections,
/// the motion the exciter imposes on the oscillating table (true to scale against
/// the feed by default), and the heights of the ground surface's relief and of the
/// wheel's waviness.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Exaggeration {
    pub deflections: f64,
    pub imposed_motion: f64,
    pub relief: f64,
}

impl Default for Exaggeration {
    fn default() -> Self {
        Self {
            deflections: 2000.0,
            imposed_motion: 1.0,
            // 0.05 µm of waviness stands 0.25 mm high on a 25 mm workpiece, and the
            // paper's 0.1–0.2 µm waves 1.2 mm long stay waves, not spikes.
            relief: 5000.0,
        }
    }
}

impl Exaggeration {
    /// The exciter's imposed motion's factor in words: "true to scale" or "×20".
    pub fn imposed_motion_words(&self) -> String {
        if self.imposed_motion == 1.0 {
            "true to scale".to_string()
        } else {
            format!("×{}", shown_factor(self.imposed_motion))
        }
    }

    /// The factors in words, as the views' titles and the events give them.
    pub fn describe(&self) -> String {
        format!(
            "deflections ×{}, exciter motion {}, relief up to ×{}",
            shown_factor(self.deflections),
            self.imposed_motion_words(),
            shown_factor(self.relief)
        )
    }
}

/// A factor as a reader takes it in: `2000`, `10000`, `0.5`.
pub fn shown_factor(f: f64) -> String {
    if f.fract() == 0.0 && f.abs() < 1e15 {
        format!("{f:.0}")
    } else {
        format!("{f}")
    }
}

/// How fast simulated time runs against wall time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Pace {
    /// As fast as the machine allows.
    Max,
    /// Simulated seconds per wall second (0.05 shows 140 Hz at 7 Hz).
    Speed(f64),
}

/// What a control panel (or a test) can ask of a running stream.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Command {
    /// A change of the process, applied to every run at the next step boundary.
    Control(Control),
    TogglePause,
    Speed(Pace),
    /// Start again from t = 0 with the scene's own parameters.
    Restart,
    /// New exaggerations for the 3D view (passed on to the logger).
    Exaggerate(Exaggeration),
    /// End the run; the recording is completed.
    Quit,
}

/// What the stream reports to a control panel, a few times a second.
#[derive(Debug, Clone, PartialEq)]
pub struct Status {
    pub t_s: f64,
    pub t_end_s: f64,
    pub paused: bool,
    pub pace: Pace,
    /// Simulated seconds per wall second over the last report interval.
    pub realtime_factor: f64,
    /// Each run's controls and live figures.
    pub runs: Vec<RunStatus>,
    /// Running β in compare mode.
    pub beta: Option<f64>,
    /// The answer to the last command, if it was refused.
    pub message: Option<String>,
    /// The lesson's caption in force, with the runs' figures filled in, from its
    /// time on (none before a lesson's first, or until every run has reached it).
    pub caption: Option<(f64, String)>,
}

/// One run in a [`Status`].
#[derive(Debug, Clone, PartialEq)]
pub struct RunStatus {
    pub mode: Mode,
    pub controls: ControlState,
    /// RMS of the relative z motion over the last wheel revolutions (µm).
    pub rms_z_rel_um: f64,
    /// Running mean F_n (N).
    pub mean_fn_n: f64,
}

/// How a streamed run behaves.
#[derive(Debug, Clone)]
pub struct StreamOptions {
    pub modes: Vec<Mode>,
    pub pace: Pace,
    /// Set (for example by Ctrl-C) to end the run early; frames sent so far stand.
    pub stop: Arc<AtomicBool>,
    /// Told the simulated time reached after every step.
    pub progress: Option<Progress>,
    /// Commands from a control panel, and where to report the status.
    pub commands: Option<(Receiver<Command>, Sender<Status>)>,
    /// Follow every grit's chip: the "one grit" view, and the chip figures of the
    /// passes and the captions (about ten times the cost of the simulation itself).
    pub grits: bool,
}

impl StreamOptions {
    /// The runs of `modes` as fast as they go, with the grits followed, no panel,
    /// no progress and no stop but the end.
    pub fn new(modes: Vec<Mode>) -> Self {
        Self {
            modes,
            pace: Pace::Max,
            stop: Arc::default(),
            progress: None,
            commands: None,
            grits: true,
        }
    }
}

/// The result of a streamed run.
#[derive(Debug, Clone)]
pub struct Streamed {
    pub metrics: Vec<RunMetrics>,
    /// Simulated time reached, if the run was stopped early.
    pub interrupted_at_s: Option<f64>,
    /// The most frames that waited in the channel at once.
    pub queue_peak: usize,
    /// Every change applied to the (first) run since its last start, as scene events.
    pub applied: Vec<Event>,
    /// The run was ended by a Quit command (and not by a stop request).
    pub quit: bool,
    /// The control run's metrics, if there was one.
    pub control: Option<RunMetrics>,
}

/// Wheel revolutions over which the live RMS is taken.
const LIVE_RMS_REVOLUTIONS: f64 = 3.0;

struct Lane {
    mode: Mode,
    /// The control run: its frames go out as [`Frame::Control`].
    control: bool,
    sim: Simulation,
    metrics: Metrics,
    in_contact: bool,
    /// The pass whose first loss of contact was announced.
    contact_warned: Option<u32>,
    /// Changes already announced.
    announced: usize,
    /// Recent relative z samples, for the live RMS.
    recent_z: VecDeque<(f64, f64)>,
    impulse: f64,
    last_fn: (f64, f64),
    /// A pass has started and is announced with the first sample after its start,
    /// once every change due at that instant (a scene's depth event) is applied.
    announce: bool,
    /// The parameters in force in the pass under way, as at its last sample: a
    /// finished pass is reported with them (a change at the next pass's start is
    /// the next pass's).
    in_force: InForce,
    /// The last reports, for the captions (a caption quotes the last pass finished
    /// by its time).
    reports: Vec<PassReport>,
    /// Every grit's chip (none for a control run).
    chips: Option<ChipTracker>,
    motions: Motions,
    /// The relative z motion's sum and count over the pass under way.
    pass_z_rel: (u32, f64, usize),
    /// The last sample's pass and the time it started, and the last running β.
    clock: (u32, f64),
    beta: Option<f64>,
}

/// The parameters a pass runs with: the scene with every change applied so far and
/// the machine, and which pass and how many changes they were taken at.
struct InForce {
    pass: u32,
    applied: usize,
    scene: Scene,
    mode: Mode,
}

/// Reports a lane keeps for its captions: the one a caption quotes is finished by
/// the caption's time, which the run has just passed.
const KEPT_REPORTS: usize = 2;

impl Lane {
    /// A run of `scene` in `mode`, following its grits if asked.
    fn new(scene: &Scene, mode: Mode, grits: bool) -> Result<Self, SimError> {
        let sim = Simulation::new(scene, mode)?;
        Ok(Lane {
            mode,
            control: false,
            metrics: Metrics::new(scene, mode),
            in_contact: false,
            contact_warned: None,
            announced: 0,
            recent_z: VecDeque::new(),
            impulse: 0.0,
            last_fn: (0.0, 0.0),
            announce: false,
            in_force: InForce {
                pass: 0,
                applied: 0,
                scene: sim.scene().clone(),
                mode: sim.mode(),
            },
            reports: Vec::new(),
            chips: grits.then(|| ChipTracker::new(scene, mode)),
            motions: Motions::new(scene, mode),
            pass_z_rel: (0, 0.0, 0),
            clock: (0, 0.0),
            beta: None,
            sim,
        })
    }

    /// Takes the parameters in force at a sample of pass `pass`: anew in a new pass,
    /// or after a change. The chips and the motions follow a change.
    fn follow_in_force(&mut self, pass: u32) {
        let applied = self.sim.applied().len();
        if pass == self.in_force.pass && applied == self.in_force.applied {
            return;
        }
        if applied != self.in_force.applied {
            if let Some(c) = self.chips.as_mut() {
                c.follow(self.sim.scene(), self.sim.mode());
            }
            self.motions.follow(self.sim.scene(), self.sim.mode());
        }
        self.in_force = InForce {
            pass,
            applied,
            scene: self.sim.scene().clone(),
            mode: self.sim.mode(),
        };
    }

    /// The figures the captions quote of this run at `t_s`.
    fn caption_figures(&self, t_s: f64) -> Figures {
        let (pass, start_s) = self.clock;
        let pass_at = if start_s > t_s {
            pass.saturating_sub(1)
        } else {
            pass
        };
        let chips = self
            .chips
            .as_ref()
            .map(|c| c.window(t_s - c.period_s(), t_s));
        Figures::at(t_s, pass_at, &self.reports, self.beta, chips)
    }

    fn live_rms_um(&self) -> f64 {
        let n = self.recent_z.len().max(1) as f64;
        let mean = self.recent_z.iter().map(|z| z.1).sum::<f64>() / n;
        (self
            .recent_z
            .iter()
            .map(|z| (z.1 - mean).powi(2))
            .sum::<f64>()
            / n)
            .sqrt()
            * 1e6
    }

    fn mean_fn(&self) -> f64 {
        if self.last_fn.0 > 0.0 {
            self.impulse / self.last_fn.0
        } else {
            self.last_fn.1
        }
    }
}

/// The runs of a session: one lane per mode, the control run of a scene with
/// changes, and the captions they fill together.
struct Runs {
    lanes: Vec<Lane>,
    control: Option<Lane>,
    captions: Captions,
    /// The last caption sent, with its figures filled in, and its time.
    caption: Option<(f64, String)>,
}

impl Runs {
    /// Starts every run at t = 0 and sends its first frames; returns whether the
    /// receiver is still there.
    fn start(
        scene: &Scene,
        opts: &StreamOptions,
        tx: &Sender<Frame>,
    ) -> Result<(Self, bool), SimError> {
        let modes = opts.modes.as_slice();
        let mut lanes = Vec::new();
        let mut open = true;
        for &mode in modes {
            let mut lane = Lane::new(scene, mode, opts.grits)?;
            open &= tx
                .send(Frame::Begin {
                    mode,
                    scene: Box::new(scene.clone()),
                })
                .is_ok();
            open &= send_controls(&lane, tx);
            open &= emit(&mut lane, None, tx);
            lanes.push(lane);
        }
        // A scene with changes runs its control beside it: the last mode's run (the
        // vibratory one of a comparison) without the changes.
        let control = match modes.last().filter(|_| !scene.events.is_empty()) {
            Some(&mode) => {
                let mut plain = scene.clone();
                plain.events.clear();
                let mut lane = Lane::new(&plain, mode, false)?;
                lane.control = true;
                open &= tx.send(Frame::Control(ControlFrame::Begin(mode))).is_ok();
                open &= emit(&mut lane, None, tx);
                Some(lane)
            }
            None => None,
        };
        let captions = Captions::new(scene, modes, control.is_some());
        Ok((
            Self {
                lanes,
                control,
                captions,
                caption: None,
            },
            open,
        ))
    }

    /// The simulated time every run has reached.
    fn t_min(&self) -> f64 {
        self.lanes
            .iter()
            .map(|l| l.sim.t())
            .fold(f64::INFINITY, f64::min)
    }

    /// Applies a live change to every run (not the control), each settled first as a
    /// replay of the change will be.
    fn apply(&mut self, c: Control, tx: &Sender<Frame>) -> Result<bool, SimError> {
        let mut open = true;
        for lane in &mut self.lanes {
            while !lane.sim.is_settled() {
                open &= step(lane, None, tx)?;
            }
            lane.sim.control(c)?;
            open &= emit(lane, None, tx);
        }
        Ok(open)
    }

    /// Advances the run that lags by one call; `None` once every run is done, else
    /// whether the receiver is still there and the time that run reached.
    fn step_laggard(&mut self, tx: &Sender<Frame>) -> Result<Option<(bool, f64)>, SimError> {
        let mut open = true;
        // β compares with the conventional run's mean as it stands (the lanes advance
        // in step, the one that lags first).
        let conventional_mean = match self.lanes.as_slice() {
            [c, _] => Some(c.mean_fn()),
            _ => None,
        };
        let Some(lane) = self
            .lanes
            .iter_mut()
            .chain(self.control.iter_mut())
            .filter(|l| !l.sim.done())
            .min_by(|a, b| a.sim.t().total_cmp(&b.sim.t()))
        else {
            return Ok(None);
        };
        open &= step(lane, conventional_mean, tx)?;
        let t = lane.sim.t();
        open &= self.send_captions(tx);
        Ok(Some((open, t)))
    }

    /// Announces the changes applied since the last call.
    fn announce(&mut self, tx: &Sender<Frame>) -> bool {
        let mut open = true;
        for lane in &mut self.lanes {
            open &= announce_changes(lane, tx);
        }
        open
    }

    /// The time the next run to step stands at (infinite once every run is done).
    fn laggard_t(&self) -> f64 {
        self.lanes
            .iter()
            .chain(self.control.iter())
            .filter(|l| !l.sim.done())
            .map(|l| l.sim.t())
            .fold(f64::INFINITY, f64::min)
    }

    /// Keeps each run's figures for the captions it has passed, and sends those
    /// every run has passed.
    fn send_captions(&mut self, tx: &Sender<Frame>) -> bool {
        for (i, lane) in self.lanes.iter().chain(self.control.iter()).enumerate() {
            for k in self.captions.passed(i, lane.sim.t(), lane.sim.done()) {
                let figures = lane.caption_figures(self.captions.time_s(k));
                self.captions.keep(k, i, figures);
            }
        }
        self.captions.due().into_iter().all(|(t_s, text)| {
            self.caption = Some((t_s, text.clone()));
            tx.send(Frame::Caption { t_s, text }).is_ok()
        })
    }

    /// Ends every run: its last pass is reported and its metrics sent and returned,
    /// with the control run's.
    fn finish(
        self,
        tx: &Sender<Frame>,
        wall_s: f64,
        interrupted: bool,
    ) -> (Vec<RunMetrics>, Option<RunMetrics>) {
        let mut metrics = Vec::new();
        for mut lane in self.lanes {
            let _ = send_profile(&lane, lane.sim.pass(), tx);
            lane.metrics.complete_current();
            let _ = send_completed_pass(&mut lane, tx);
            let m = lane.metrics.finish(lane.sim.stats(), wall_s);
            // The receiver may be gone; the metrics are returned all the same.
            let _ = tx.send(Frame::End {
                mode: lane.mode,
                metrics: Box::new(m.clone()),
                interrupted,
            });
            metrics.push(m);
        }
        let control = self.control.map(|mut lane| {
            lane.metrics.complete_current();
            let _ = send_completed_pass(&mut lane, tx);
            let m = lane.metrics.finish(lane.sim.stats(), wall_s);
            let _ = tx.send(Frame::Control(ControlFrame::End(Box::new(m.clone()))));
            m
        });
        (metrics, control)
    }
}

/// How the stream keeps to its pace and answers its panel.
struct Pacer {
    pace: Pace,
    /// Pacing runs from this wall instant and simulated time; reset on pause or speed.
    origin: (Instant, f64),
    paused: bool,
    /// The answer to the last command, if it was refused.
    message: Option<String>,
    last_status: (Instant, f64),
    /// After a restart the recording's time line goes on from here.
    recorded_offset: f64,
    quit: bool,
}

impl Pacer {
    fn new(pace: Pace) -> Self {
        Self {
            pace,
            origin: (Instant::now(), 0.0),
            paused: false,
            message: None,
            last_status: (Instant::now(), 0.0),
            recorded_offset: 0.0,
            quit: false,
        }
    }

    /// Sleeps until simulated time `t` is due at the pace.
    fn keep_pace(&self, t: f64) {
        if let Pace::Speed(speed) = self.pace {
            let due = Duration::from_secs_f64(((t - self.origin.1) / speed).max(0.0));
            let ahead = due.saturating_sub(self.origin.0.elapsed());
            if ahead > Duration::from_millis(2) {
                std::thread::sleep(ahead);
            }
        }
    }
}

/// Runs `scene` in each of `opts.modes`, sending frames to `tx`. A receiver that
/// hangs up ends the run like a stop request.
pub fn stream(
    scene: &Scene,
    opts: &StreamOptions,
    tx: &Sender<Frame>,
) -> Result<Streamed, SimError> {
    let start = Instant::now();
    let (mut runs, mut open) = Runs::start(scene, opts, tx)?;
    let mut pacer = Pacer::new(opts.pace);
    let mut interrupted_at_s = None;
    let mut queue_peak = 0;
    loop {
        if let Some((commands, status)) = &opts.commands {
            for command in commands.try_iter() {
                open &= obey(command, &mut runs, &mut pacer, scene, opts, tx)?;
            }
            if pacer.last_status.0.elapsed() >= Duration::from_millis(100) {
                // A panel that is slow to read misses a report, never the run.
                let _ = status.try_send(report(&runs, scene, &mut pacer));
            }
        }
        open &= runs.announce(tx);
        let t_next = runs.laggard_t();
        if t_next.is_infinite() {
            break;
        }
        if !open || pacer.quit || opts.stop.load(Ordering::Relaxed) {
            interrupted_at_s = Some(t_next);
            break;
        }
        if pacer.paused {
            std::thread::sleep(Duration::from_millis(20));
            continue;
        }
        let Some((still_open, t)) = runs.step_laggard(tx)? else {
            break;
        };
        open &= still_open;
        queue_peak = queue_peak.max(tx.len());
        pacer.keep_pace(t);
        if let Some(p) = &opts.progress {
            p.report(t, scene.t_end_s);
        }
    }
    // The panel's last report is the run's end, so that the time reached and a
    // refusal in the last moments are not lost between two reports; a panel that
    // has stopped reading does not hold the run's end for long.
    if let Some((_, status)) = &opts.commands {
        let _ = status.send_timeout(report(&runs, scene, &mut pacer), Duration::from_secs(1));
    }
    let wall_s = start.elapsed().as_secs_f64();
    let applied = runs
        .lanes
        .first()
        .map(|l| l.sim.applied().to_vec())
        .unwrap_or_default();
    let (metrics, control) = runs.finish(tx, wall_s, interrupted_at_s.is_some());
    Ok(Streamed {
        metrics,
        interrupted_at_s,
        queue_peak,
        applied,
        quit: pacer.quit,
        control,
    })
}

/// Carries out a command of the panel; returns whether the receiver is still there.
fn obey(
    command: Command,
    runs: &mut Runs,
    pacer: &mut Pacer,
    scene: &Scene,
    opts: &StreamOptions,
    tx: &Sender<Frame>,
) -> Result<bool, SimError> {
    let t_min = runs.t_min();
    let mut open = true;
    match command {
        Command::Control(c) => match refuse(&c, &runs.lanes) {
            Some(why) => pacer.message = Some(why),
            None => {
                pacer.message = None;
                open &= runs.apply(c, tx)?;
            }
        },
        Command::TogglePause => {
            pacer.paused = !pacer.paused;
            pacer.origin = (Instant::now(), t_min);
        }
        Command::Speed(p) => {
            pacer.pace = p;
            pacer.origin = (Instant::now(), t_min);
        }
        Command::Restart => {
            pacer.recorded_offset += t_min;
            open &= tx
                .send(Frame::Restart {
                    at_s: pacer.recorded_offset,
                })
                .is_ok();
            let (fresh, ok) = Runs::start(scene, opts, tx)?;
            (*runs, open) = (fresh, open && ok);
            pacer.origin = (Instant::now(), 0.0);
        }
        Command::Exaggerate(f) => {
            open &= tx.send(Frame::Exaggerate(f)).is_ok();
            open &= tx
                .send(Frame::Event {
                    mode: opts.modes[0],
                    t_s: t_min,
                    message: format!("3D view: {}", f.describe()),
                    warning: false,
                })
                .is_ok();
        }
        Command::Quit => pacer.quit = true,
    }
    Ok(open)
}

/// Why a control cannot be applied to these runs, if it cannot: out of its range,
/// or giving a scene the model refuses (an exciter frequency the step cannot
/// resolve, say).
fn refuse(control: &Control, lanes: &[Lane]) -> Option<String> {
    if let Err(why) = control.check() {
        return Some(why);
    }
    if lanes.len() > 1 && matches!(control, Control::Vibration(_)) {
        return Some(
            "compare mode runs both modes already; switch the vibration in a single run".into(),
        );
    }
    // The set depth is the infeed of the grinding passes: in spark-out there is none
    // left, and a new depth would show without changing anything.
    if matches!(control, Control::DepthOfCutMm(_))
        && lanes
            .iter()
            .all(|l| l.sim.pass() >= l.sim.scene().process.grinding_passes)
    {
        return Some(
            "the depth of cut sets the infeed of the grinding passes, and the run is in spark-out (no infeed is left): a new depth would change nothing"
                .into(),
        );
    }
    lanes.iter().find_map(|l| {
        let (mut scene, mut mode) = (l.sim.scene().clone(), l.sim.mode());
        control.apply(&mut scene, &mut mode);
        scene.mode = mode;
        sim::validate(&scene).err().map(|e| e.to_string())
    })
}

/// The status now, with the real-time factor since the last report.
fn report(all: &Runs, scene: &Scene, pacer: &mut Pacer) -> Status {
    let t_min = all.t_min();
    let wall = pacer.last_status.0.elapsed().as_secs_f64();
    let rtf = (t_min - pacer.last_status.1).max(0.0) / wall;
    pacer.last_status = (Instant::now(), t_min);
    let lanes = all.lanes.as_slice();
    let runs = lanes
        .iter()
        .map(|l| RunStatus {
            mode: l.mode,
            controls: ControlState::of(l.sim.scene(), l.sim.mode()),
            rms_z_rel_um: l.live_rms_um(),
            mean_fn_n: l.mean_fn(),
        })
        .collect();
    let beta = match lanes {
        [c, v] => dynamic_relief(v.mean_fn(), c.mean_fn()),
        _ => None,
    };
    Status {
        t_s: t_min,
        t_end_s: scene.t_end_s,
        paused: pacer.paused,
        pace: pacer.pace,
        realtime_factor: rtf,
        runs,
        beta,
        message: pacer.message.clone(),
        caption: all.caption.clone(),
    }
}

fn send_controls(lane: &Lane, tx: &Sender<Frame>) -> bool {
    tx.send(Frame::Controls {
        mode: lane.mode,
        t_s: lane.sim.t(),
        state: ControlState::of(lane.sim.scene(), lane.sim.mode()),
    })
    .is_ok()
}

/// Sends an event and the new control values for each change not yet announced.
fn announce_changes(lane: &mut Lane, tx: &Sender<Frame>) -> bool {
    let mut open = true;
    let applied = lane.sim.applied();
    for e in &applied[lane.announced..] {
        for c in e.controls() {
            open &= tx
                .send(Frame::Event {
                    mode: lane.mode,
                    t_s: e.t_s,
                    message: format!("{}: {}", lane.mode.name(), c.describe()),
                    warning: false,
                })
                .is_ok();
        }
    }
    if applied.len() > lane.announced {
        lane.announced = applied.len();
        open &= send_controls(lane, tx);
    }
    open
}

/// Samples the lane, feeds its metrics and sends the sample with its live figures
/// (β against `conventional_mean` for a vibratory lane), the pass it completes and
/// its grits' frames; warns once per pass when the wheel loses contact. Returns
/// whether the receiver is still there.
fn emit(lane: &mut Lane, conventional_mean: Option<f64>, tx: &Sender<Frame>) -> bool {
    let sample = lane.sim.sample();
    lane.metrics.add(&sample);
    let mut open = send_completed_pass(lane, tx);
    lane.follow_in_force(sample.pass);
    lane.clock = (sample.pass, sample.pass_start_s);
    if lane.announce && sample.t_s > sample.pass_start_s {
        lane.announce = false;
        open &= announce_pass(lane, &sample, tx);
    }
    open &= send_grits(lane, &sample, tx);
    let window = LIVE_RMS_REVOLUTIONS * lane.sim.model().wheel_delay_s();
    lane.recent_z.push_back((sample.t_s, sample.z_rel_m));
    while lane
        .recent_z
        .front()
        .is_some_and(|z| z.0 < sample.t_s - window)
    {
        lane.recent_z.pop_front();
    }
    if lane.pass_z_rel.0 != sample.pass {
        lane.pass_z_rel = (sample.pass, 0.0, 0);
    }
    lane.pass_z_rel.1 += sample.z_rel_m;
    lane.pass_z_rel.2 += 1;
    let (t0, f0) = lane.last_fn;
    lane.impulse += 0.5 * (f0 + sample.f_n_n) * (sample.t_s - t0);
    lane.last_fn = (sample.t_s, sample.f_n_n);
    open &= warn_contact_loss(lane, &sample, tx);
    let mean_fn_n = lane.mean_fn();
    let stats = LiveStats {
        mean_fn_n,
        rms_z_rel_um: lane.live_rms_um(),
        beta: conventional_mean
            .filter(|_| lane.mode == Mode::Vibratory)
            .and_then(|c| dynamic_relief(mean_fn_n, c)),
        z_rel_pass_mean_m: lane.pass_z_rel.1 / lane.pass_z_rel.2 as f64,
        motions: lane.motions,
    };
    lane.beta = stats.beta.or(lane.beta);
    let frame = if lane.control {
        Frame::Control(ControlFrame::Sample { sample, stats })
    } else {
        Frame::Sample {
            mode: lane.mode,
            sample,
            stats,
        }
    };
    open && tx.send(frame).is_ok()
}

/// Warns once per pass when the wheel loses contact with the workpiece (a
/// reciprocating table's wheel leaves the work at every end, as it should).
fn warn_contact_loss(lane: &mut Lane, sample: &Sample, tx: &Sender<Frame>) -> bool {
    let touching = sample.f_n_n > 0.0;
    let length_m = lane.sim.model().workpiece_length_m();
    let over_work = (0.0..=length_m).contains(&sample.along_m);
    let was_in_contact = std::mem::replace(&mut lane.in_contact, touching);
    // Once per pass: the pass's end gives how often and for how long.
    if !(was_in_contact
        && !touching
        && over_work
        && !lane.control
        && lane.contact_warned != Some(sample.pass))
    {
        return true;
    }
    lane.contact_warned = Some(sample.pass);
    tx.send(Frame::Event {
        mode: lane.mode,
        t_s: sample.t_s,
        message: format!(
            "{}: the wheel lost contact with the workpiece in pass {} (its end says how often)",
            lane.mode.name(),
            sample.pass
        ),
        warning: true,
    })
    .is_ok()
}

/// Feeds the lane's grits a sample and sends the chip and the drawing due.
fn send_grits(lane: &mut Lane, sample: &Sample, tx: &Sender<Frame>) -> bool {
    let Some(chips) = lane.chips.as_mut() else {
        return true;
    };
    let due = chips.sample(sample);
    let mut open = true;
    if let Some(chip) = due.chip {
        open &= tx
            .send(Frame::Chip {
                mode: lane.mode,
                chip,
            })
            .is_ok();
    }
    if let Some(drawing) = due.drawing {
        open &= tx
            .send(Frame::Grit {
                mode: lane.mode,
                t_s: sample.t_s,
                drawing: Box::new(drawing),
            })
            .is_ok();
    }
    open
}

/// Reports the pass the metrics have just completed, if any, with the parameters
/// it ran with. Returns whether the receiver is still there.
fn send_completed_pass(lane: &mut Lane, tx: &Sender<Frame>) -> bool {
    let Some((metrics, spectra)) = lane.metrics.take_completed() else {
        return true;
    };
    let chips = lane.chips.as_mut().map(ChipTracker::take_pass);
    let mut report = PassReport::new(
        metrics,
        spectra,
        &lane.in_force.scene,
        lane.in_force.mode,
        chips,
    );
    // The chatter line's growth over the last pass's.
    if let (Some(line), Some(before)) = (
        report.chatter.as_mut(),
        lane.reports.last().and_then(|r| r.chatter),
    ) && before.amplitude_um > 0.0
    {
        line.growth = Some(line.amplitude_um / before.amplitude_um);
    }
    // The chatter predicted at the pass's own depth is the fastest motion to draw.
    if let Some(a) = report.root() {
        lane.motions.chatter_hz = Some(a.chatter_frequency_hz);
    }
    if lane.reports.len() >= KEPT_REPORTS {
        lane.reports.remove(0);
    }
    lane.reports.push(report.clone());
    let report = Box::new(report);
    let frame = if lane.control {
        Frame::Control(ControlFrame::Pass(report))
    } else {
        Frame::Pass {
            mode: lane.mode,
            report,
        }
    };
    tx.send(frame).is_ok()
}

/// Advances the lane by one call and sends what it brought: a pass start's note and
/// the sample. Returns whether the receiver is still there.
fn step(
    lane: &mut Lane,
    conventional_mean: Option<f64>,
    tx: &Sender<Frame>,
) -> Result<bool, SimError> {
    let pass = lane.sim.pass();
    lane.sim.advance()?;
    let mut open = true;
    if lane.sim.pass() != pass && !lane.control {
        open &= send_profile(lane, pass, tx);
        lane.announce = true;
    }
    Ok(open & emit(lane, conventional_mean, tx))
}

/// Points of the profile sent after each pass, at most: the viewer's line, not the
/// model's 1 µm nodes.
const PROFILE_POINTS: usize = 2000;

/// Sends the surface profile as `pass` left it, if the model keeps one. Returns
/// whether the receiver is still there.
fn send_profile(lane: &Lane, pass: u32, tx: &Sender<Frame>) -> bool {
    let Some(profile) = lane.sim.model().profile() else {
        return true;
    };
    let (cut, spacing_m) = profile.cut_m();
    let every = cut.len().div_ceil(PROFILE_POINTS).max(1);
    tx.send(Frame::Profile {
        mode: lane.mode,
        pass,
        spacing_m: spacing_m * every as f64,
        cut_m: cut.iter().step_by(every).map(|&c| c as f32).collect(),
    })
    .is_ok()
}

/// Announces the pass of `sample` at its start, with the set depth the metrics
/// integrate (the sample's own, after every change due at the start).
fn announce_pass(lane: &Lane, sample: &Sample, tx: &Sender<Frame>) -> bool {
    let pass = sample.pass;
    let grinding = lane.sim.scene().process.grinding_passes;
    let message = if pass == grinding {
        format!(
            "{}: pass {pass} starts; end of infeed, spark-out from here on",
            lane.mode.name()
        )
    } else if pass < grinding {
        format!(
            "{}: pass {pass} starts at set depth {:.3} µm",
            lane.mode.name(),
            sample.set_depth_m * 1e6
        )
    } else {
        format!("{}: spark-out pass {pass} starts", lane.mode.name())
    };
    tx.send(Frame::Event {
        mode: lane.mode,
        t_s: sample.pass_start_s,
        message,
        warning: false,
    })
    .is_ok()
}
