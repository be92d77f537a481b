//! A session: a scene streamed from a simulation thread to a consumer on the calling
//! thread (the viewer's logger, `summary`'s collector, a test). The simulation thread
//! computes everything a run shows ([`stream`]: each pass's [`report`], the live
//! figures, the grits' [`chips`] and the captions), paces itself and obeys the
//! session's commands ([`StreamOptions`]); the consumer only reads frames. Whatever
//! the consumer logged before an error is kept.

mod captions;
pub mod chips;
pub mod report;
mod stream;

pub use captions::{Figures, fill};
pub use chips::{ChipFrame, ChipScale, GritDrawing};
pub use report::{Motions, PassAnalysis, PassReport, PassStability, Verdict};
pub use stream::{
    Command, ControlFrame, Exaggeration, Frame, LiveStats, Pace, RunStatus, Status, StreamOptions,
    Streamed, shown_factor, stream,
};

use crossbeam_channel::Receiver;
use thiserror::Error;

use crate::scene::{Mode, Scene};
use crate::sim::audio::ForceTrace;
use crate::sim::{Progress, RunMetrics, Sample, SimError};

/// Frames the simulation may run ahead of the consumer.
pub const QUEUE_FRAMES: usize = 8192;

#[derive(Debug, Error)]
pub enum SessionError<E: std::error::Error + 'static> {
    #[error(transparent)]
    Sim(#[from] SimError),
    /// The consumer failed; the simulation was let finish, and what it computed is
    /// here, so that nothing is lost with the recording.
    #[error(transparent)]
    Consumer(ConsumerFailed<E>),
}

/// A consumer's error, with the finished simulation's results.
#[derive(Debug)]
pub struct ConsumerFailed<E> {
    pub error: E,
    pub streamed: Box<Streamed>,
}

impl<E: std::error::Error> std::fmt::Display for ConsumerFailed<E> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        std::fmt::Display::fmt(&self.error, f)
    }
}

impl<E: std::error::Error + 'static> std::error::Error for ConsumerFailed<E> {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.error.source()
    }
}

/// Runs `scene` in a simulation thread and hands its frames to `consume` on this
/// thread, through a queue of [`QUEUE_FRAMES`]. When `consume` returns early (an error,
/// a viewer gone), the remaining frames are drained so that the simulation finishes.
pub fn run<E: std::error::Error + 'static>(
    scene: &Scene,
    opts: &StreamOptions,
    consume: impl FnOnce(&Receiver<Frame>) -> Result<(), E>,
) -> Result<Streamed, SessionError<E>> {
    let (tx, rx) = crossbeam_channel::bounded(QUEUE_FRAMES);
    let (streamed, consumed) = std::thread::scope(|s| {
        let sim = s.spawn(move || stream(scene, opts, &tx));
        let consumed = consume(&rx);
        for _ in rx.iter() {}
        (sim.join(), consumed)
    });
    let streamed = match streamed {
        Ok(result) => result?,
        Err(panic) => std::panic::resume_unwind(panic),
    };
    match consumed {
        Ok(()) => Ok(streamed),
        Err(error) => Err(SessionError::Consumer(ConsumerFailed {
            error,
            streamed: Box::new(streamed),
        })),
    }
}

/// One run of a session as it was shown: its metrics and each pass's report.
#[derive(Debug, Clone)]
pub struct RunReport {
    pub mode: Mode,
    pub metrics: RunMetrics,
    pub passes: Vec<PassReport>,
}

/// What a headless session showed: its runs in the order of their modes, the control
/// run of a scene with changes, and the captions with their times.
#[derive(Debug, Clone)]
pub struct Reports {
    pub runs: Vec<RunReport>,
    pub control: Option<RunReport>,
    pub captions: Vec<(f64, String)>,
}

impl Reports {
    /// The run of `mode`, if the session ran it.
    pub fn run(&self, mode: Mode) -> Option<&RunReport> {
        self.runs.iter().find(|r| r.mode == mode)
    }
}

/// Runs `scene` in `modes` headless, as fast as it goes, and keeps what a recording
/// of it would show (with the chips of every grit if `grits`); `on_sample` sees
/// every sample of the runs (not of a control).
pub fn reports(
    scene: &Scene,
    modes: &[Mode],
    grits: bool,
    progress: Option<Progress>,
    mut on_sample: impl FnMut(Mode, &Sample),
) -> Result<Reports, SimError> {
    let opts = StreamOptions {
        progress,
        grits,
        ..StreamOptions::new(modes.to_vec())
    };
    let mut passes: Vec<(Mode, PassReport)> = Vec::new();
    let mut control_passes = Vec::new();
    let mut captions = Vec::new();
    let streamed = run(scene, &opts, |frames| {
        for frame in frames {
            match frame {
                Frame::Sample { mode, sample, .. } => on_sample(mode, &sample),
                Frame::Pass { mode, report } => passes.push((mode, *report)),
                Frame::Control(ControlFrame::Pass(report)) => control_passes.push(*report),
                Frame::Caption { t_s, text } => captions.push((t_s, text)),
                _ => {}
            }
        }
        Ok::<(), std::convert::Infallible>(())
    })
    .map_err(|e| match e {
        SessionError::Sim(e) => e,
        SessionError::Consumer(failed) => match failed.error {},
    })?;
    let runs = streamed
        .metrics
        .into_iter()
        .map(|metrics| RunReport {
            mode: metrics.mode,
            passes: passes
                .iter()
                .filter(|(m, _)| *m == metrics.mode)
                .map(|(_, r)| r.clone())
                .collect(),
            metrics,
        })
        .collect();
    Ok(Reports {
        runs,
        control: streamed.control.map(|metrics| RunReport {
            mode: metrics.mode,
            metrics,
            passes: control_passes,
        }),
        captions,
    })
}

/// Hands `frames` on to `consume` through a thread that also keeps each mode's F_n
/// in the order the modes first appear (after a restart the times go on, as in the
/// recording): the sound of a run
/// (`sim::audio`) without a second run or a change to the consumer.
pub fn with_force_traces<E>(
    frames: &Receiver<Frame>,
    consume: impl FnOnce(&Receiver<Frame>) -> Result<(), E>,
) -> (Result<(), E>, Vec<(Mode, ForceTrace)>) {
    let (tx, rx) = crossbeam_channel::bounded(QUEUE_FRAMES);
    std::thread::scope(|s| {
        let tee = s.spawn(move || {
            let mut traces: Vec<(Mode, ForceTrace)> = Vec::new();
            let mut offset_s = 0.0;
            for frame in frames {
                match &frame {
                    Frame::Restart { at_s } => offset_s = *at_s,
                    Frame::Sample { mode, sample, .. } => {
                        let k = match traces.iter().position(|(m, _)| m == mode) {
                            Some(k) => k,
                            None => {
                                traces.push((*mode, ForceTrace::default()));
                                traces.len() - 1
                            }
                        };
                        traces[k]
                            .1
                            .push(sample.t_s + offset_s, sample.f_n_n, sample.pass);
                    }
                    _ => {}
                }
                // A consumer gone early: the traces still take every frame.
                let _ = tx.send(frame);
            }
            traces
        });
        let consumed = consume(&rx);
        for _ in rx.iter() {}
        let traces = match tee.join() {
            Ok(traces) => traces,
            Err(panic) => std::panic::resume_unwind(panic),
        };
        (consumed, traces)
    })
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;
    use crate::scene::Mode;

    #[derive(Debug, Error)]
    #[error("the consumer gave up")]
    struct GaveUp;

    fn options() -> StreamOptions {
        StreamOptions::new(vec![Mode::Conventional])
    }

    fn short_scene() -> Scene {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper-conventional.toml");
        let mut s = Scene::load(&path).unwrap();
        s.t_end_s = 0.02;
        s
    }

    #[test]
    fn every_frame_reaches_the_consumer_and_the_run_ends() {
        let mut samples = 0;
        let streamed = run(&short_scene(), &options(), |rx| {
            samples = rx
                .iter()
                .filter(|f| matches!(f, Frame::Sample { .. }))
                .count();
            Ok::<(), GaveUp>(())
        })
        .unwrap();
        assert!(samples > 200, "{samples} samples");
        assert_eq!(streamed.metrics.len(), 1);
        assert!(streamed.interrupted_at_s.is_none());
    }

    #[test]
    fn the_force_traces_keep_every_sample_the_consumer_sees() {
        let mut seen = 0;
        let mut traces = Vec::new();
        run(&short_scene(), &options(), |rx| {
            let (consumed, kept) = with_force_traces(rx, |rx| {
                seen = rx
                    .iter()
                    .filter(|f| matches!(f, Frame::Sample { .. }))
                    .count();
                Ok::<(), GaveUp>(())
            });
            traces = kept;
            consumed
        })
        .unwrap();
        assert_eq!(traces.len(), 1);
        assert_eq!(traces[0].0, Mode::Conventional);
        assert!(seen > 200);
        assert_eq!(traces[0].1.len(), seen);
    }

    #[test]
    fn a_consumer_that_gives_up_ends_the_session_with_its_error() {
        let result = run(&short_scene(), &options(), |rx| {
            let _ = rx.recv();
            Err(GaveUp)
        });
        match result {
            Err(SessionError::Consumer(failed)) => {
                assert!(matches!(failed.error, GaveUp));
                // The simulation ran to its end all the same.
                assert_eq!(failed.streamed.metrics.len(), 1);
                assert!(failed.streamed.interrupted_at_s.is_none());
            }
            other => panic!("{other:?}"),
        }
    }
}
