//! The simulation thread's side of a live or recorded run: one or both modes are
//! advanced side by side (always the one that lags), and every sample goes out as a
//! plain [`Frame`] over a bounded channel, paced to a chosen speed.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use std::collections::VecDeque;

use crossbeam_channel::{Receiver, Sender};

use super::spectrum::Spectra;
use super::{
    Metrics, PassMetrics, Progress, RunMetrics, Sample, SimError, Simulation, dynamic_relief,
};
use crate::scene::{Control, ControlState, Event, Mode, Scene};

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
    /// A pass is over: its figures and spectra, and the parameters in force at its
    /// end (the viewer analyses its stability at the pass's own depth).
    Pass {
        mode: Mode,
        metrics: Box<PassMetrics>,
        spectra: Box<Spectra>,
        scene: Box<Scene>,
        /// The machine in force at the pass's end: a run's vibration switched on
        /// releases the table, and its passes are analysed as vibratory from then.
        machine: Mode,
    },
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
    Pass(Box<PassMetrics>),
    End(Box<RunMetrics>),
}

/// What the stream derives from a run as it goes, computed here once and carried in
/// every sample frame (the viewer plots it, the panel shows it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LiveStats {
    /// Mean F_n since the run (re)started (N).
    pub mean_fn_n: f64,
    /// RMS of the relative z motion over the last few wheel revolutions (µm).
    pub rms_z_rel_um: f64,
    /// The running dynamic relief, on the vibratory run's samples in compare mode.
    pub beta: Option<f64>,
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
            "deflections ×{}, exciter motion {}, relief ×{}",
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
}

impl Lane {
    fn new(scene: &Scene, mode: Mode) -> Result<Self, SimError> {
        Ok(Lane {
            mode,
            control: false,
            sim: Simulation::new(scene, mode)?,
            metrics: Metrics::new(scene, mode),
            in_contact: false,
            contact_warned: None,
            announced: 0,
            recent_z: VecDeque::new(),
            impulse: 0.0,
            last_fn: (0.0, 0.0),
            announce: false,
        })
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

/// Runs `scene` in each of `opts.modes`, sending frames to `tx`. A receiver that
/// hangs up ends the run like a stop request.
pub fn stream(
    scene: &Scene,
    opts: &StreamOptions,
    tx: &Sender<Frame>,
) -> Result<Streamed, SimError> {
    let start = Instant::now();
    let start_lanes = |tx: &Sender<Frame>| -> Result<(Vec<Lane>, bool), SimError> {
        let mut lanes = Vec::new();
        let mut open = true;
        for &mode in &opts.modes {
            let mut lane = Lane::new(scene, mode)?;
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
        Ok((lanes, open))
    };
    // A scene with changes runs its control beside it: the last mode's run (the
    // vibratory one of a comparison) without the changes.
    let start_control = |tx: &Sender<Frame>| -> Result<(Option<Lane>, bool), SimError> {
        let Some(&mode) = opts.modes.last().filter(|_| !scene.events.is_empty()) else {
            return Ok((None, true));
        };
        let mut plain = scene.clone();
        plain.events.clear();
        let mut lane = Lane::new(&plain, mode)?;
        lane.control = true;
        let open =
            tx.send(Frame::Control(ControlFrame::Begin(mode))).is_ok() && emit(&mut lane, None, tx);
        Ok((Some(lane), open))
    };
    let (mut lanes, mut open) = start_lanes(tx)?;
    let (mut control, control_open) = start_control(tx)?;
    open &= control_open;
    let mut pace = opts.pace;
    // Pacing runs from this wall instant and simulated time; reset on pause or speed.
    let mut origin = (Instant::now(), 0.0);
    let mut paused = false;
    let mut message = None;
    let mut last_status = (Instant::now(), 0.0);
    let mut recorded_offset = 0.0;
    let mut interrupted_at_s = None;
    let mut queue_peak = 0;
    let mut quit = false;
    loop {
        let t_min = lanes
            .iter()
            .map(|l| l.sim.t())
            .fold(f64::INFINITY, f64::min);
        if let Some((commands, status)) = &opts.commands {
            for command in commands.try_iter() {
                match command {
                    Command::Control(c) => match refuse(&c, &lanes) {
                        Some(why) => message = Some(why),
                        None => {
                            message = None;
                            for lane in &mut lanes {
                                // Settle first, as a replay of the change will.
                                while !lane.sim.is_settled() {
                                    open &= step(lane, None, tx)?;
                                }
                                lane.sim.control(c)?;
                                open &= emit(lane, None, tx);
                            }
                        }
                    },
                    Command::TogglePause => {
                        paused = !paused;
                        origin = (Instant::now(), t_min);
                    }
                    Command::Speed(p) => {
                        pace = p;
                        origin = (Instant::now(), t_min);
                    }
                    Command::Restart => {
                        recorded_offset += t_min;
                        open &= tx
                            .send(Frame::Restart {
                                at_s: recorded_offset,
                            })
                            .is_ok();
                        let (fresh, ok) = start_lanes(tx)?;
                        (lanes, open) = (fresh, open && ok);
                        let (fresh, ok) = start_control(tx)?;
                        (control, open) = (fresh, open && ok);
                        origin = (Instant::now(), 0.0);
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
                    Command::Quit => quit = true,
                }
            }
            if last_status.0.elapsed() >= Duration::from_millis(100) {
                let wall = last_status.0.elapsed().as_secs_f64();
                let rtf = (t_min - last_status.1).max(0.0) / wall;
                last_status = (Instant::now(), t_min);
                // A panel that is slow to read misses a report, never the run.
                let _ =
                    status.try_send(status_of(&lanes, scene, paused, pace, rtf, message.clone()));
            }
        }
        for lane in &mut lanes {
            open &= announce_changes(lane, tx);
        }
        // β compares with the conventional run's mean as it stands (the lanes advance
        // in step, the one that lags first).
        let conventional_mean = match lanes.as_slice() {
            [c, _] => Some(c.mean_fn()),
            _ => None,
        };
        let Some(lane) = lanes
            .iter_mut()
            .chain(control.iter_mut())
            .filter(|l| !l.sim.done())
            .min_by(|a, b| a.sim.t().total_cmp(&b.sim.t()))
        else {
            break;
        };
        if !open || quit || opts.stop.load(Ordering::Relaxed) {
            interrupted_at_s = Some(lane.sim.t());
            break;
        }
        if paused {
            std::thread::sleep(Duration::from_millis(20));
            continue;
        }
        open &= step(lane, conventional_mean, tx)?;
        queue_peak = queue_peak.max(tx.len());
        let t = lane.sim.t();
        if let Pace::Speed(speed) = pace {
            let due = Duration::from_secs_f64(((t - origin.1) / speed).max(0.0));
            let ahead = due.saturating_sub(origin.0.elapsed());
            if ahead > Duration::from_millis(2) {
                std::thread::sleep(ahead);
            }
        }
        if let Some(p) = &opts.progress {
            p.report(t, scene.t_end_s);
        }
    }
    let wall_s = start.elapsed().as_secs_f64();
    let mut metrics = Vec::new();
    let applied = lanes
        .first()
        .map(|l| l.sim.applied().to_vec())
        .unwrap_or_default();
    for mut lane in lanes {
        let _ = send_profile(&lane, lane.sim.pass(), tx);
        lane.metrics.complete_current();
        let _ = send_completed_pass(&mut lane, tx);
        let m = lane.metrics.finish(lane.sim.stats(), wall_s);
        // The receiver may be gone; the metrics are returned all the same.
        let _ = tx.send(Frame::End {
            mode: lane.mode,
            metrics: Box::new(m.clone()),
            interrupted: interrupted_at_s.is_some(),
        });
        metrics.push(m);
    }
    let control = control.map(|mut lane| {
        lane.metrics.complete_current();
        let _ = send_completed_pass(&mut lane, tx);
        let m = lane.metrics.finish(lane.sim.stats(), wall_s);
        let _ = tx.send(Frame::Control(ControlFrame::End(Box::new(m.clone()))));
        m
    });
    Ok(Streamed {
        metrics,
        interrupted_at_s,
        queue_peak,
        applied,
        quit,
        control,
    })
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
    lanes.iter().find_map(|l| {
        let (mut scene, mut mode) = (l.sim.scene().clone(), l.sim.mode());
        control.apply(&mut scene, &mut mode);
        scene.mode = mode;
        super::validate(&scene).err().map(|e| e.to_string())
    })
}

fn status_of(
    lanes: &[Lane],
    scene: &Scene,
    paused: bool,
    pace: Pace,
    rtf: f64,
    message: Option<String>,
) -> Status {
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
        t_s: lanes
            .iter()
            .map(|l| l.sim.t())
            .fold(f64::INFINITY, f64::min),
        t_end_s: scene.t_end_s,
        paused,
        pace,
        realtime_factor: rtf,
        runs,
        beta,
        message,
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
/// (β against `conventional_mean` for a vibratory lane); warns once per pass when the
/// wheel loses contact. Returns whether the receiver is still there.
fn emit(lane: &mut Lane, conventional_mean: Option<f64>, tx: &Sender<Frame>) -> bool {
    let sample = lane.sim.sample();
    lane.metrics.add(&sample);
    let mut open = send_completed_pass(lane, tx);
    if lane.announce && sample.t_s > sample.pass_start_s {
        lane.announce = false;
        open &= announce_pass(lane, &sample, tx);
    }
    let window = LIVE_RMS_REVOLUTIONS * lane.sim.model().wheel_delay_s();
    lane.recent_z.push_back((sample.t_s, sample.z_rel_m));
    while lane
        .recent_z
        .front()
        .is_some_and(|z| z.0 < sample.t_s - window)
    {
        lane.recent_z.pop_front();
    }
    let (t0, f0) = lane.last_fn;
    lane.impulse += 0.5 * (f0 + sample.f_n_n) * (sample.t_s - t0);
    lane.last_fn = (sample.t_s, sample.f_n_n);
    let touching = sample.f_n_n > 0.0;
    // A reciprocating table's wheel leaves the work at every end, as it should.
    let length_m = lane.sim.model().workpiece_length_m();
    let over_work = (0.0..=length_m).contains(&sample.along_m);
    // Once per pass: the pass's end gives how often and for how long.
    if lane.in_contact
        && !touching
        && over_work
        && !lane.control
        && lane.contact_warned != Some(sample.pass)
    {
        lane.contact_warned = Some(sample.pass);
        open &= tx
            .send(Frame::Event {
                mode: lane.mode,
                t_s: sample.t_s,
                message: format!(
                    "{}: the wheel lost contact with the workpiece in pass {} (its end says how often)",
                    lane.mode.name(),
                    sample.pass
                ),
                warning: true,
            })
            .is_ok();
    }
    lane.in_contact = touching;
    let mean_fn_n = lane.mean_fn();
    let stats = LiveStats {
        mean_fn_n,
        rms_z_rel_um: lane.live_rms_um(),
        beta: conventional_mean
            .filter(|_| lane.mode == Mode::Vibratory)
            .and_then(|c| dynamic_relief(mean_fn_n, c)),
    };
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

/// Sends the pass the metrics have just completed, if any. Returns whether the
/// receiver is still there.
fn send_completed_pass(lane: &mut Lane, tx: &Sender<Frame>) -> bool {
    let Some((metrics, spectra)) = lane.metrics.take_completed() else {
        return true;
    };
    if lane.control {
        return tx
            .send(Frame::Control(ControlFrame::Pass(Box::new(metrics))))
            .is_ok();
    }
    tx.send(Frame::Pass {
        mode: lane.mode,
        metrics: Box::new(metrics),
        spectra: Box::new(spectra),
        scene: Box::new(lane.sim.scene().clone()),
        machine: lane.sim.mode(),
    })
    .is_ok()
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
