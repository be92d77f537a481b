//! The simulation thread's side of a live or recorded run: one or both modes are
//! advanced side by side (always the one that lags), and every sample goes out as a
//! plain [`Frame`] over a bounded channel, paced to a chosen speed.

use std::io::Write;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use crossbeam_channel::Sender;

use super::{Metrics, RunMetrics, Sample, SimError, Simulation};
use crate::scene::{Mode, Scene};

/// What the simulation thread sends; no viewer types.
// PERF: samples are nearly all the traffic; boxing them would allocate on every step.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum Frame {
    /// A run of `mode` starts (sent once per mode, before its samples).
    Begin {
        mode: Mode,
        scene: Box<Scene>,
    },
    Sample {
        mode: Mode,
        sample: Sample,
    },
    /// Something worth noting at `t_s`: a pass start, the end of infeed, a warning.
    Event {
        mode: Mode,
        t_s: f64,
        message: String,
        warning: bool,
    },
    /// The run of `mode` is over (`interrupted` if it was stopped early).
    End {
        mode: Mode,
        metrics: Box<RunMetrics>,
        interrupted: bool,
    },
}

/// How fast simulated time runs against wall time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Pace {
    /// As fast as the machine allows.
    Max,
    /// Simulated seconds per wall second (0.05 shows 140 Hz at 7 Hz).
    Speed(f64),
}

/// How a streamed run behaves.
#[derive(Debug, Clone)]
pub struct StreamOptions {
    pub modes: Vec<Mode>,
    pub pace: Pace,
    /// Set (for example by Ctrl-C) to end the run early; frames sent so far stand.
    pub stop: Arc<AtomicBool>,
    /// Draw a progress bar on stderr once the run has taken a second.
    pub progress: bool,
}

/// The result of a streamed run.
#[derive(Debug, Clone)]
pub struct Streamed {
    pub metrics: Vec<RunMetrics>,
    /// Simulated time reached, if the run was stopped early.
    pub interrupted_at_s: Option<f64>,
    /// The most frames that waited in the channel at once.
    pub queue_peak: usize,
}

struct Lane {
    mode: Mode,
    sim: Simulation,
    metrics: Metrics,
    in_contact: bool,
}

/// Runs `scene` in each of `opts.modes`, sending frames to `tx`. A receiver that
/// hangs up ends the run like a stop request.
pub fn stream(
    scene: &Scene,
    opts: &StreamOptions,
    tx: &Sender<Frame>,
) -> Result<Streamed, SimError> {
    let start = Instant::now();
    let mut lanes = Vec::new();
    for &mode in &opts.modes {
        lanes.push(Lane {
            mode,
            sim: Simulation::new(scene, mode)?,
            metrics: Metrics::new(scene, mode),
            in_contact: false,
        });
    }
    let mut open = true;
    for lane in &lanes {
        open &= tx
            .send(Frame::Begin {
                mode: lane.mode,
                scene: Box::new(scene.clone()),
            })
            .is_ok();
    }
    for lane in &mut lanes {
        open &= emit(lane, tx);
    }
    let mut progress = Progress::new(opts.progress, scene.t_end_s);
    let mut interrupted_at_s = None;
    let mut queue_peak = 0;
    while let Some(lane) = lanes
        .iter_mut()
        .filter(|l| !l.sim.done())
        .min_by(|a, b| a.sim.t().total_cmp(&b.sim.t()))
    {
        if !open || opts.stop.load(Ordering::Relaxed) {
            interrupted_at_s = Some(lane.sim.t());
            break;
        }
        let pass = lane.sim.pass();
        lane.sim.advance()?;
        if lane.sim.pass() != pass {
            open &= announce_pass(lane, scene, tx);
        }
        open &= emit(lane, tx);
        queue_peak = queue_peak.max(tx.len());
        let t = lane.sim.t();
        if let Pace::Speed(speed) = opts.pace {
            let ahead = Duration::from_secs_f64(t / speed).saturating_sub(start.elapsed());
            if ahead > Duration::from_millis(2) {
                std::thread::sleep(ahead);
            }
        }
        progress.show(start, t);
    }
    progress.finish();
    let wall_s = start.elapsed().as_secs_f64();
    let mut metrics = Vec::new();
    for lane in lanes {
        let m = lane.metrics.finish(lane.sim.stats(), wall_s);
        // The receiver may be gone; the metrics are returned all the same.
        let _ = tx.send(Frame::End {
            mode: lane.mode,
            metrics: Box::new(m.clone()),
            interrupted: interrupted_at_s.is_some(),
        });
        metrics.push(m);
    }
    Ok(Streamed {
        metrics,
        interrupted_at_s,
        queue_peak,
    })
}

/// Samples the lane, feeds its metrics and sends the sample; warns once per pass when
/// the wheel loses contact. Returns whether the receiver is still there.
fn emit(lane: &mut Lane, tx: &Sender<Frame>) -> bool {
    let sample = lane.sim.sample();
    lane.metrics.add(&sample);
    let touching = sample.f_n_n > 0.0;
    let mut open = true;
    if lane.in_contact && !touching {
        open &= tx
            .send(Frame::Event {
                mode: lane.mode,
                t_s: sample.t_s,
                message: format!(
                    "{}: the wheel lost contact with the workpiece (pass {})",
                    lane.mode.name(),
                    sample.pass
                ),
                warning: true,
            })
            .is_ok();
    }
    lane.in_contact = touching;
    open && tx
        .send(Frame::Sample {
            mode: lane.mode,
            sample,
        })
        .is_ok()
}

fn announce_pass(lane: &Lane, scene: &Scene, tx: &Sender<Frame>) -> bool {
    let pass = lane.sim.pass();
    let message = if pass == scene.process.grinding_passes {
        format!(
            "{}: pass {pass} starts; end of infeed, spark-out from here on",
            lane.mode.name()
        )
    } else if pass < scene.process.grinding_passes {
        format!(
            "{}: pass {pass} starts at set depth {} mm",
            lane.mode.name(),
            scene.process.depth_of_cut_mm
        )
    } else {
        format!("{}: spark-out pass {pass} starts", lane.mode.name())
    };
    tx.send(Frame::Event {
        mode: lane.mode,
        t_s: lane.sim.t(),
        message,
        warning: false,
    })
    .is_ok()
}

/// A one-line progress bar on stderr, drawn only for runs longer than a second.
struct Progress {
    enabled: bool,
    t_end_s: f64,
    last: Option<Instant>,
}

impl Progress {
    fn new(enabled: bool, t_end_s: f64) -> Self {
        Self {
            enabled,
            t_end_s,
            last: None,
        }
    }

    fn show(&mut self, start: Instant, t_s: f64) {
        if !self.enabled || start.elapsed() < Duration::from_secs(1) {
            return;
        }
        if self
            .last
            .is_some_and(|l| l.elapsed() < Duration::from_millis(200))
        {
            return;
        }
        self.last = Some(Instant::now());
        let done = (t_s / self.t_end_s).clamp(0.0, 1.0);
        let filled = (done * 30.0).round() as usize;
        eprint!(
            "\r[{}{}] {:>3.0}%  t = {t_s:.3} s of {} s",
            "#".repeat(filled),
            " ".repeat(30 - filled),
            done * 100.0,
            self.t_end_s
        );
        let _ = std::io::stderr().flush();
    }

    fn finish(&self) {
        if self.last.is_some() {
            eprintln!();
        }
    }
}
