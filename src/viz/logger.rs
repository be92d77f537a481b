//! The viewer's consumer of a session: each frame goes to the sinks that draw it (the
//! machine with its relief, the plots, the spectra, the "one grit" view, the lesson's
//! captions, the text). Every figure arrives computed in the frames; nothing here
//! computes one.

use std::collections::BTreeMap;

use crossbeam_channel::Receiver;
use rerun::RecordingStream;

use super::{
    Recording, Shown, VizError, grit, layout, lesson, log_error, machine, plots, relief, spectrum,
};
use crate::scene::{ControlState, Mode, Scene};
use crate::session::{ControlFrame, Frame, LiveStats, PassReport, report};
use crate::sim::{RunMetrics, Sample};

/// Simulated seconds between the waits of a file-only recording for its writer.
///
/// A headless run logs faster than rerun compresses and writes, so without the wait
/// the messages queued for the writer grow with the length of the run. Each wait
/// also ends one chunk per entity, and rerun keeps about 3.5 kB per chunk in memory
/// for the file's footer until the file is closed: 2 s keeps that growth to about
/// 70 kB per simulated second while the batches waiting stay a few MB (README,
/// "Memory").
const FILE_FLUSH_EVERY_S: f64 = 2.0;

/// Logs every frame of a session to `recording`, then flushes: the viewer's consumer
/// for [`crate::session::run`]. What was logged before an error is kept. A file-only
/// recording waits for its writer every [`FILE_FLUSH_EVERY_S`] simulated seconds.
pub fn log_session(recording: &Recording, frames: &Receiver<Frame>) -> Result<(), VizError> {
    let mut logger = Logger::new(recording)?;
    for frame in frames {
        logger.frame(frame)?;
    }
    logger.finish()
}

/// One run of the recording: its machine, its plotted series and its grits.
struct Lane {
    machine: machine::Machine,
    series: plots::Series,
    /// The last sample's time (a pass's profile is logged at it).
    last_t_s: f64,
    /// The "one grit" view, where the session follows grits (not on a reciprocating
    /// table).
    grits: grit::GritLog,
}

impl Lane {
    /// Sends what the lane has buffered.
    fn flush(&mut self, rec: &RecordingStream) -> Result<(), VizError> {
        self.series.flush(rec).map_err(log_error)?;
        self.machine.flush(rec).map_err(log_error)?;
        self.grits.flush(rec).map_err(log_error)
    }
}

/// The control run of a scene with changes: plotted in grey beside its run.
struct ControlRun {
    mode: Mode,
    series: plots::Series,
    metrics: Option<RunMetrics>,
}

struct Logger<'a> {
    rec: &'a RecordingStream,
    shown: Shown,
    next_flush_s: Option<f64>,
    lanes: BTreeMap<&'static str, Lane>,
    summaries: BTreeMap<&'static str, RunMetrics>,
    scene: Option<Box<Scene>>,
    spectra: spectrum::SpectrumLog,
    difference: plots::Difference,
    control: Option<ControlRun>,
    /// The relief's colour scale, one for all machines so that their colours compare.
    color_scale: relief::ColorScale,
    /// After a restart the model's time starts again at 0; the recording's goes on.
    offset: f64,
}

impl<'a> Logger<'a> {
    fn new(recording: &'a Recording) -> Result<Self, VizError> {
        let rec = &recording.stream;
        layout::log_styles(rec).map_err(log_error)?;
        grit::log_styles(rec).map_err(log_error)?;
        Ok(Self {
            rec,
            shown: recording.shown.clone(),
            next_flush_s: recording.is_file_only().then_some(FILE_FLUSH_EVERY_S),
            lanes: BTreeMap::new(),
            summaries: BTreeMap::new(),
            scene: None,
            spectra: spectrum::SpectrumLog::default(),
            difference: plots::Difference::default(),
            control: None,
            color_scale: relief::ColorScale::default(),
            offset: 0.0,
        })
    }

    /// Whether a viewer follows the run (a file-only recording waits for its writer
    /// instead).
    fn watched(&self) -> bool {
        self.next_flush_s.is_none()
    }

    fn frame(&mut self, frame: Frame) -> Result<(), VizError> {
        let rec = self.rec;
        match frame {
            Frame::Restart { at_s } => {
                self.offset = at_s;
                self.difference.clear();
                layout::log_event(
                    rec,
                    at_s,
                    "restarted from t = 0 (the time line goes on)",
                    false,
                )
                .map_err(log_error)
            }
            Frame::Exaggerate(factors) => {
                for lane in self.lanes.values_mut() {
                    lane.machine.set_exaggeration(factors);
                }
                // The views' titles give the factors.
                self.shown.exaggeration = factors;
                layout::send_blueprint(rec, &self.shown).map_err(log_error)
            }
            Frame::Controls { mode, t_s, state } => self.controls(mode, t_s + self.offset, &state),
            Frame::Begin { mode, scene } => self.begin(mode, scene),
            Frame::Sample {
                mode,
                sample,
                stats,
            } => self.sample(mode, sample, &stats),
            Frame::Pass { mode, report } => self.pass(mode, &report),
            Frame::Chip { mode, mut chip } => {
                chip.t_s += self.offset;
                if let Some(lane) = self.lanes.get_mut(mode.name()) {
                    lane.grits.chip(&chip);
                }
                Ok(())
            }
            Frame::Grit { mode, t_s, drawing } => match self.lanes.get_mut(mode.name()) {
                Some(lane) => lane
                    .grits
                    .draw(rec, t_s + self.offset, &drawing)
                    .map_err(log_error),
                None => Ok(()),
            },
            Frame::Caption { t_s, text } => {
                lesson::log(rec, t_s + self.offset, &text).map_err(log_error)
            }
            Frame::Profile {
                mode,
                pass,
                spacing_m,
                cut_m,
            } => match self.lanes.get_mut(mode.name()) {
                Some(lane) => lane
                    .machine
                    .profile(rec, lane.last_t_s, pass, spacing_m, &cut_m)
                    .map_err(log_error),
                None => Ok(()),
            },
            Frame::Event {
                t_s,
                message,
                warning,
                ..
            } => layout::log_event(rec, t_s + self.offset, &message, warning).map_err(log_error),
            Frame::Control(c) => self.control_frame(c),
            Frame::End {
                mode,
                metrics,
                interrupted,
            } => self.end(mode, *metrics, interrupted),
        }
    }

    fn controls(&mut self, mode: Mode, t_s: f64, state: &ControlState) -> Result<(), VizError> {
        layout::log_controls(self.rec, mode, t_s, state).map_err(log_error)?;
        if let Some(lane) = self.lanes.get_mut(mode.name()) {
            let before = lane.machine.run_name();
            lane.machine
                .set_vibration(self.rec, state.vibration, t_s)
                .map_err(log_error)?;
            let now = lane.machine.run_name();
            if now != before {
                layout::log_run_names(self.rec, mode, &now).map_err(log_error)?;
            }
        }
        Ok(())
    }

    fn begin(&mut self, mode: Mode, s: Box<Scene>) -> Result<(), VizError> {
        let rec = self.rec;
        if let Some(old) = self.lanes.get_mut(mode.name()) {
            old.flush(rec)?;
        }
        let machine = machine::Machine::new(
            &s,
            mode,
            self.shown.exaggeration,
            self.watched(),
            self.color_scale.clone(),
        );
        machine.log_static(rec).map_err(log_error)?;
        if self.scene.is_none() {
            layout::log_scene_text(rec, &s, &self.shown).map_err(log_error)?;
        }
        self.spectra.begin(mode, self.offset);
        let lane = Lane {
            machine,
            series: plots::Series::new(mode.name(), self.watched()),
            last_t_s: self.offset,
            grits: grit::GritLog::new(mode, self.shown.grit),
        };
        self.lanes.insert(mode.name(), lane);
        self.scene = Some(s);
        Ok(())
    }

    fn sample(
        &mut self,
        mode: Mode,
        mut sample: Sample,
        stats: &LiveStats,
    ) -> Result<(), VizError> {
        let rec = self.rec;
        let compare = self.shown.modes.len() > 1;
        let Some(lane) = self.lanes.get_mut(mode.name()) else {
            return Ok(());
        };
        sample.t_s += self.offset;
        sample.pass_start_s += self.offset;
        lane.last_t_s = sample.t_s;
        if lane.series.push(&sample, stats) && compare {
            self.difference.push(mode, &sample);
        }
        self.spectra
            .sample(rec, mode, &sample, &stats.motions)
            .map_err(log_error)?;
        lane.machine.set_fastest_motion(stats.motions.fastest_hz());
        lane.machine
            .sample(rec, &sample, stats)
            .map_err(log_error)?;
        if lane.series.due() {
            lane.series.flush(rec).map_err(log_error)?;
            lane.grits.flush(rec).map_err(log_error)?;
            self.difference.flush(rec).map_err(log_error)?;
        }
        if let Some(at_s) = self.next_flush_s.filter(|&at_s| sample.t_s >= at_s) {
            for lane in self.lanes.values_mut() {
                lane.flush(rec)?;
            }
            self.difference.flush(rec).map_err(log_error)?;
            rec.flush_blocking().map_err(VizError::Flush)?;
            self.next_flush_s = Some(at_s + FILE_FLUSH_EVERY_S);
        }
        Ok(())
    }

    fn pass(&mut self, mode: Mode, report: &PassReport) -> Result<(), VizError> {
        self.spectra
            .pass(self.rec, mode, report, self.offset)
            .map_err(log_error)
    }

    fn control_frame(&mut self, c: ControlFrame) -> Result<(), VizError> {
        let rec = self.rec;
        match c {
            ControlFrame::Begin(mode) => {
                self.control = Some(ControlRun {
                    mode,
                    series: plots::Series::new(plots::CONTROL, self.watched()),
                    metrics: None,
                });
            }
            ControlFrame::Sample { mut sample, stats } => {
                sample.t_s += self.offset;
                sample.pass_start_s += self.offset;
                if let Some(run) = self.control.as_mut() {
                    run.series.push(&sample, &stats);
                    if run.series.due() {
                        run.series.flush(rec).map_err(log_error)?;
                    }
                }
            }
            ControlFrame::Pass(p) => {
                let mode = self.control.as_ref().map_or("", |c| c.mode.name());
                let text = format!(
                    "control ({mode}, without the scene's changes): pass {} ({})",
                    p.metrics.pass,
                    report::pass_figures(&p.metrics)
                );
                layout::log_event(rec, p.metrics.end_s + self.offset, &text, false)
                    .map_err(log_error)?;
            }
            ControlFrame::End(m) => {
                if let Some(run) = self.control.as_mut() {
                    run.series.flush(rec).map_err(log_error)?;
                    run.metrics = Some(*m);
                }
                self.log_summary_when_complete()?;
            }
        }
        Ok(())
    }

    fn end(&mut self, mode: Mode, metrics: RunMetrics, interrupted: bool) -> Result<(), VizError> {
        let rec = self.rec;
        if let Some(lane) = self.lanes.get_mut(mode.name()) {
            lane.flush(rec)?;
        }
        self.difference.flush(rec).map_err(log_error)?;
        if interrupted {
            let text = format!(
                "{}: run interrupted at t = {:.4} s",
                mode.name(),
                metrics.sim_time_s
            );
            layout::log_event(rec, metrics.sim_time_s, &text, true).map_err(log_error)?;
        }
        self.summaries.insert(mode.name(), metrics);
        self.log_summary_when_complete()
    }

    /// The results, once every run has ended: each run under its machine's name
    /// (which follows a live change), and the control run's beside them.
    fn log_summary_when_complete(&self) -> Result<(), VizError> {
        let Some(scene) = &self.scene else {
            return Ok(());
        };
        if self.summaries.len() != self.lanes.len() {
            return Ok(());
        }
        let mut runs: Vec<(String, &RunMetrics)> = self
            .summaries
            .iter()
            .map(|(name, m)| {
                let title = self
                    .lanes
                    .get(name)
                    .map_or_else(|| (*name).to_string(), |l| l.machine.name());
                (title, m)
            })
            .collect();
        if let Some(m) = self.control.as_ref().and_then(|c| c.metrics.as_ref()) {
            runs.push((
                format!("control: {}, without the scene's changes", m.mode.name()),
                m,
            ));
        }
        layout::log_summary(self.rec, scene, &self.shown, &runs).map_err(log_error)
    }

    fn finish(mut self) -> Result<(), VizError> {
        let rec = self.rec;
        for lane in self.lanes.values_mut() {
            lane.flush(rec)?;
        }
        if let Some(run) = self.control.as_mut() {
            run.series.flush(rec).map_err(log_error)?;
        }
        self.difference.flush(rec).map_err(log_error)?;
        rec.flush_blocking().map_err(VizError::Flush)
    }
}
