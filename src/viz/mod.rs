//! The viewer side: the only module that imports rerun. It opens the recording
//! (a spawned or running viewer, a file, or standard output), and its logger turns
//! the simulation's plain [`Frame`]s into the 3D machine, the plots and the text.

mod detached;
mod grit;
mod layout;
mod lesson;
mod machine;
mod map;
mod numbered;
mod plots;
pub mod pose;
pub mod relief;
mod reproduction;
mod saved;
mod spectrum;
mod stability;
mod style;
#[cfg(feature = "web")]
pub mod web;

pub use layout::FirstView;
pub use machine::parts_bytes;
pub use map::save_map;
pub use numbered::{latest, next_recording};
pub use reproduction::save_reproduction;
pub use saved::{Saved, ShowError};
pub use stability::save_stability;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use crossbeam_channel::Receiver;
use rerun::{RecordingStream, RecordingStreamBuilder};
use thiserror::Error;

use crate::scene::Mode;
use crate::sim::Frame;

/// Application id of every vibrogrind recording.
pub const APP_ID: &str = "vibrogrind";

/// The hint printed when no viewer can be spawned or reached.
pub const VIEWER_HINT: &str =
    "install the matching viewer with `pip install rerun-sdk==0.36.3` (it provides `rerun`)";

#[derive(Debug, Error)]
pub enum VizError {
    #[error("cannot open the recording: {0}")]
    Open(#[from] rerun::RecordingStreamError),
    #[error("cannot write {path}: {cause}", path = .path.display())]
    File {
        path: PathBuf,
        cause: rerun::sink::FileSinkError,
    },
    #[error("cannot create the folder for {path}: {cause}", path = .path.display())]
    Folder {
        path: PathBuf,
        cause: std::io::Error,
    },
    #[error("cannot log to the recording")]
    Log(#[source] rerun::RecordingStreamError),
    #[error("cannot finish the recording")]
    Flush(#[source] rerun::sink::SinkFlushError),
    #[error("the viewer URL `{0}` is not valid")]
    Url(String),
    #[cfg(feature = "web")]
    #[error(transparent)]
    Web(#[from] web::WebError),
    #[error("{path} {problem}", path = .path.display())]
    NotARecording { path: PathBuf, problem: String },
}

/// Why `file` cannot be written, if it cannot: rerun's file writer reports only that
/// it stopped, so a probe of the same size class in the same folder finds the cause
/// (a full disk, a folder gone, no permission).
pub fn file_problem(file: &Path) -> Option<std::io::Error> {
    use std::io::Write as _;
    let folder = file
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let probe = folder.join(format!(".vibrogrind-probe-{}", std::process::id()));
    let result = std::fs::File::create(&probe)
        .and_then(|mut f| f.write_all(&[0u8; 1 << 16]).and_then(|()| f.sync_all()));
    let _ = std::fs::remove_file(&probe);
    result.err()
}

fn log_error(e: rerun::RecordingStreamError) -> VizError {
    VizError::Log(e)
}

/// Where the recording goes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Target {
    /// Spawn a viewer (or use one already listening) and keep a copy in the file. If
    /// none can be spawned, serve the web viewer on `web` instead.
    Spawn {
        copy: PathBuf,
        #[cfg(feature = "web")]
        web: web::WebOptions,
    },
    /// Stream to a running viewer at this URL and keep a copy in the file.
    Connect { url: String, copy: PathBuf },
    /// Serve the web viewer and the stream from this process, and keep a copy in the file.
    #[cfg(feature = "web")]
    Web { web: web::WebOptions, copy: PathBuf },
    /// Only write the file.
    Save(PathBuf),
    /// Write the recording to standard output.
    Stdout,
}

/// What a recording shows: its runs, the tab its main area opens on, and the 3D
/// views' factors (which the views' titles give).
#[derive(Debug, Clone, PartialEq)]
pub struct Shown {
    pub modes: Vec<Mode>,
    pub first: FirstView,
    pub exaggeration: crate::sim::Exaggeration,
    /// The scene has captions: a "lesson" view shows them.
    pub lesson: bool,
    /// The "one grit" drawing's scale, from the scene.
    pub grit: grit::GritScale,
}

impl Shown {
    /// The runs of `scene` in `modes`, with the default tab and factors.
    pub fn new(scene: &crate::scene::Scene, modes: &[Mode]) -> Self {
        Self {
            modes: modes.to_vec(),
            first: FirstView::default(),
            exaggeration: crate::sim::Exaggeration::default(),
            lesson: !scene.captions.is_empty(),
            grit: grit::GritScale::for_scene(scene, modes),
        }
    }
}

/// An open recording and where it is saved.
#[derive(Debug)]
pub struct Recording {
    pub stream: RecordingStream,
    /// What it shows (a live change of the factors changes it).
    pub shown: Shown,
    /// The .rrd file being written, if any.
    pub file: Option<PathBuf>,
    /// Set when the viewer could not be reached: why, and what was done instead.
    pub fallback: Option<String>,
    /// The web viewer's servers, when the recording is served to browsers. They
    /// outlive the stream, so that a finished run can still be watched.
    #[cfg(feature = "web")]
    pub web: Option<web::WebServer>,
    /// Messages the viewer did not get because it fell behind or went away (live
    /// runs only; the file copy has them all).
    pub viewer_dropped: Option<std::sync::Arc<std::sync::atomic::AtomicU64>>,
}

impl Recording {
    /// Whether the recording goes to a file (or standard output) only, with no viewer
    /// to keep up with.
    pub fn is_file_only(&self) -> bool {
        #[cfg(feature = "web")]
        let served = self.web.is_some();
        #[cfg(not(feature = "web"))]
        let served = false;
        self.viewer_dropped.is_none() && !served
    }

    /// How many messages the viewer missed.
    pub fn viewer_dropped(&self) -> u64 {
        self.viewer_dropped
            .as_ref()
            .map_or(0, |d| d.load(std::sync::atomic::Ordering::Relaxed))
    }
}

impl Recording {
    fn new(stream: RecordingStream, file: Option<PathBuf>, shown: &Shown) -> Self {
        Self {
            stream,
            shown: shown.clone(),
            file,
            fallback: None,
            viewer_dropped: None,
            #[cfg(feature = "web")]
            web: None,
        }
    }
}

/// Opens the recording for `modes`, with the default layout. A native viewer that
/// cannot be spawned is not an error: the recording is then served to browsers (with
/// the `web` feature) or goes to its file only, and `fallback` says why. A viewer URL
/// that does not answer falls back to the file.
pub fn open(target: &Target, shown: &Shown) -> Result<Recording, VizError> {
    let save = |path: &Path, fallback: Option<String>| -> Result<Recording, VizError> {
        create_parent(path)?;
        let stream = RecordingStreamBuilder::new(APP_ID).save(path)?;
        layout::send_blueprint(&stream, shown)?;
        Ok(Recording {
            fallback,
            ..Recording::new(stream, Some(path.to_path_buf()), shown)
        })
    };
    let live = |url: &str, copy: &Path| -> Result<Recording, VizError> {
        let uri = rerun::external::re_uri::ProxyUri::from_str(url)
            .map_err(|_| VizError::Url(url.to_string()))?;
        // The viewer gets its own thread and queue: a stalled or dead viewer must
        // never hold up the run or its file copy.
        let viewer = detached::Detached::new(rerun::sink::GrpcSink::new(uri));
        let viewer_dropped = Some(viewer.dropped());
        Ok(Recording {
            viewer_dropped,
            ..Recording::new(
                with_copy(Box::new(viewer), copy, shown)?,
                Some(copy.into()),
                shown,
            )
        })
    };
    match target {
        Target::Save(path) => save(path, None),
        Target::Stdout => {
            let stream = RecordingStreamBuilder::new(APP_ID).stdout()?;
            layout::send_blueprint(&stream, shown)?;
            Ok(Recording::new(stream, None, shown))
        }
        #[cfg(feature = "web")]
        Target::Web { web, copy } => served(web::WebServer::start(web)?, copy, shown, None),
        Target::Spawn {
            copy,
            #[cfg(feature = "web")]
            web,
        } => {
            let opts = rerun::SpawnOptions::default();
            match rerun::spawn(&opts) {
                Ok(info) => live(&format!("rerun+http://127.0.0.1:{}/proxy", info.port), copy),
                Err(e) => {
                    let why = format!(
                        "no native Rerun viewer could be started ({})",
                        spawn_problem(&e)
                    );
                    #[cfg(feature = "web")]
                    let opened = match web::WebServer::start(web) {
                        Ok(server) => served(server, copy, shown, Some(why)),
                        Err(web_error) => save(
                            copy,
                            Some(format!("{why}, nor the web viewer ({web_error})")),
                        ),
                    };
                    #[cfg(not(feature = "web"))]
                    let opened = save(copy, Some(why));
                    opened
                }
            }
        }
        Target::Connect { url, copy } => {
            if reachable(url) {
                live(url, copy)
            } else {
                save(copy, Some(format!("no Rerun viewer answers at {url}")))
            }
        }
    }
}

/// A recording stream into `viewer` and a file copy at `copy`, as independent sinks.
fn with_copy(
    viewer: Box<dyn rerun::sink::LogSink>,
    copy: &Path,
    shown: &Shown,
) -> Result<RecordingStream, VizError> {
    create_parent(copy)?;
    let file = rerun::sink::FileSink::new(copy).map_err(|cause| VizError::File {
        path: copy.to_path_buf(),
        cause,
    })?;
    // rerun's tuple of sinks admits only its own kinds; a MultiSink takes any.
    let stream = RecordingStreamBuilder::new(APP_ID).buffered()?;
    layout::send_blueprint(&stream, shown)?;
    stream.set_sink(Box::new(rerun::sink::MultiSink::new(vec![
        viewer,
        Box::new(file),
    ])));
    Ok(stream)
}

#[cfg(feature = "web")]
fn served(
    server: web::WebServer,
    copy: &Path,
    shown: &Shown,
    fallback: Option<String>,
) -> Result<Recording, VizError> {
    let stream = with_copy(server.sink(), copy, shown)?;
    Ok(Recording {
        fallback,
        web: Some(server),
        ..Recording::new(stream, Some(copy.into()), shown)
    })
}

/// rerun's spawn error, in one line (its own message lists the whole PATH and three
/// ways to install).
fn spawn_problem(e: &rerun::SpawnError) -> String {
    match e {
        rerun::SpawnError::ExecutableNotFoundInPath {
            executable_name, ..
        } => format!("`{executable_name}` is not on PATH"),
        other => other
            .to_string()
            .lines()
            .next()
            .unwrap_or_default()
            .to_string(),
    }
}

fn create_parent(path: &Path) -> Result<(), VizError> {
    match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => {
            std::fs::create_dir_all(dir).map_err(|cause| VizError::Folder {
                path: path.to_path_buf(),
                cause,
            })
        }
        _ => Ok(()),
    }
}

/// Whether something listens at the host and port of a `rerun+http://host:port/…` URL.
fn reachable(url: &str) -> bool {
    use std::net::ToSocketAddrs;
    let authority = url
        .split("://")
        .nth(1)
        .and_then(|rest| rest.split('/').next())
        .unwrap_or_default();
    authority.to_socket_addrs().is_ok_and(|mut addrs| {
        addrs.any(|a| {
            std::net::TcpStream::connect_timeout(&a, std::time::Duration::from_millis(500)).is_ok()
        })
    })
}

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
    let rec = &recording.stream;
    let mut shown = recording.shown.clone();
    let mut next_flush_s = recording.is_file_only().then_some(FILE_FLUSH_EVERY_S);
    let mut lanes: BTreeMap<&'static str, Lane> = BTreeMap::new();
    let mut summaries: BTreeMap<&'static str, crate::sim::RunMetrics> = BTreeMap::new();
    let mut scene: Option<Box<crate::scene::Scene>> = None;
    let mut spectra: Option<spectrum::SpectrumLog> = None;
    let mut difference = plots::Difference::default();
    let mut lesson: Option<lesson::Lesson> = None;
    let mut control: Option<ControlRun> = None;
    // After a restart the model's time starts again at 0; the recording's goes on.
    let mut offset = 0.0;
    layout::log_styles(rec).map_err(log_error)?;
    grit::log_styles(rec).map_err(log_error)?;
    for frame in frames {
        match frame {
            Frame::Restart { at_s } => {
                offset = at_s;
                difference.clear();
                layout::log_event(
                    rec,
                    at_s,
                    "restarted from t = 0 (the time line goes on)",
                    false,
                )
                .map_err(log_error)?;
            }
            Frame::Exaggerate(factors) => {
                for lane in lanes.values_mut() {
                    lane.machine.set_exaggeration(factors);
                }
                // The views' titles give the factors.
                shown.exaggeration = factors;
                layout::send_blueprint(rec, &shown).map_err(log_error)?;
            }
            Frame::Controls { mode, t_s, state } => {
                layout::log_controls(rec, mode, t_s + offset, &state).map_err(log_error)?;
                if let (Some(sp), Some(s)) = (spectra.as_mut(), scene.as_ref()) {
                    sp.controls(mode, &state, s.wheel.diameter_mm);
                }
                if let Some(lane) = lanes.get_mut(mode.name()) {
                    lane.machine
                        .set_exciter_frequency(state.exciter_frequency_hz);
                    lane.machine
                        .set_vibration(rec, state.vibration, t_s + offset)
                        .map_err(log_error)?;
                    lane.motions.exciter_hz = state.vibration.then_some(state.exciter_frequency_hz);
                    lane.motions.wheel_hz =
                        state.wheel_speed_m_per_s / (std::f64::consts::PI * lane.wheel_diameter_m);
                    lane.machine.set_fastest_motion(lane.motions.fastest_hz());
                }
            }
            Frame::Begin { mode, scene: s } => {
                if let Some(old) = lanes.get_mut(mode.name()) {
                    old.flush(rec)?;
                }
                let mut machine =
                    machine::Machine::new(&s, mode, shown.exaggeration, next_flush_s.is_none());
                machine.log_static(rec).map_err(log_error)?;
                if scene.is_none() {
                    layout::log_scene_text(rec, &s, &shown).map_err(log_error)?;
                    if !s.captions.is_empty() {
                        lesson = Some(lesson::Lesson::new(&s, &shown.modes));
                    }
                }
                spectra
                    .get_or_insert_with(|| spectrum::SpectrumLog::new(&s))
                    .begin(mode, offset);
                let motions = Motions::new(&s, mode);
                machine.set_fastest_motion(motions.fastest_hz());
                let grits = grit::GritLog::new(&s, mode, shown.grit);
                lanes.insert(
                    mode.name(),
                    Lane {
                        machine,
                        series: plots::Series::new(mode.name(), next_flush_s.is_none()),
                        motions,
                        wheel_diameter_m: s.wheel.diameter_mm * 1e-3,
                        last_t_s: offset,
                        grits,
                    },
                );
                scene = Some(s);
            }
            Frame::Sample {
                mode,
                mut sample,
                stats,
            } => {
                let Some(lane) = lanes.get_mut(mode.name()) else {
                    continue;
                };
                sample.t_s += offset;
                sample.pass_start_s += offset;
                lane.last_t_s = sample.t_s;
                lane.series.push(&sample, &stats);
                if shown.modes.len() > 1 {
                    difference.push(mode, &sample);
                }
                if let Some(sp) = spectra.as_mut() {
                    sp.sample(rec, mode, sample.t_s, sample.z_rel_m * 1e6, sample.f_n_n)
                        .map_err(log_error)?;
                }
                lane.machine.sample(rec, &sample).map_err(log_error)?;
                if let Some(g) = lane.grits.as_mut() {
                    g.sample(rec, &sample).map_err(log_error)?;
                }
                if let Some(l) = lesson.as_mut() {
                    l.sample(mode, sample.t_s, sample.pass, stats.beta);
                    if let Some((h, share)) =
                        lane.grits.as_ref().and_then(grit::GritLog::cycle_figures)
                    {
                        l.chips(mode, h, share);
                    }
                    let reached_s = l.reached_s();
                    l.log_due(rec, reached_s).map_err(log_error)?;
                }
                if lane.series.due() {
                    lane.series.flush(rec).map_err(log_error)?;
                    if let Some(g) = lane.grits.as_mut() {
                        g.flush(rec).map_err(log_error)?;
                    }
                    difference.flush(rec).map_err(log_error)?;
                }
                if let Some(at_s) = next_flush_s.filter(|&at_s| sample.t_s >= at_s) {
                    for lane in lanes.values_mut() {
                        lane.flush(rec)?;
                    }
                    difference.flush(rec).map_err(log_error)?;
                    rec.flush_blocking().map_err(VizError::Flush)?;
                    next_flush_s = Some(at_s + FILE_FLUSH_EVERY_S);
                }
            }
            Frame::Pass {
                mode,
                metrics,
                spectra: pass_spectra,
                scene: in_force,
                machine,
            } => {
                if let Some(sp) = spectra.as_mut() {
                    let analysis = sp
                        .pass(
                            rec,
                            (mode, machine),
                            &metrics,
                            &pass_spectra,
                            &in_force,
                            offset,
                        )
                        .map_err(log_error)?;
                    if let Some(l) = lesson.as_mut() {
                        l.pass(mode, &metrics, analysis.as_ref());
                    }
                    // The chatter predicted at the pass's own depth sets the frame rate.
                    if let (Some(lane), Some(a)) = (lanes.get_mut(mode.name()), analysis) {
                        lane.motions.chatter_hz = Some(a.chatter_frequency_hz);
                        lane.machine.set_fastest_motion(lane.motions.fastest_hz());
                    }
                }
            }
            Frame::Profile {
                mode,
                pass,
                spacing_m,
                cut_m,
            } => {
                if let Some(lane) = lanes.get_mut(mode.name()) {
                    lane.machine
                        .profile(rec, lane.last_t_s, pass, spacing_m, &cut_m)
                        .map_err(log_error)?;
                }
            }
            Frame::Event {
                t_s,
                message,
                warning,
                ..
            } => layout::log_event(rec, t_s + offset, &message, warning).map_err(log_error)?,
            Frame::Control(c) => match c {
                crate::sim::ControlFrame::Begin(mode) => {
                    control = Some(ControlRun::new(mode, next_flush_s.is_none()));
                }
                crate::sim::ControlFrame::Sample { mut sample, stats } => {
                    sample.t_s += offset;
                    sample.pass_start_s += offset;
                    if let Some(run) = control.as_mut() {
                        run.series.push(&sample, &stats);
                        if run.series.due() {
                            run.series.flush(rec).map_err(log_error)?;
                        }
                    }
                }
                crate::sim::ControlFrame::Pass(p) => {
                    if let Some(l) = lesson.as_mut() {
                        l.control_pass(&p);
                    }
                    let mode = control.as_ref().map_or("", |c| c.mode.name());
                    let text = format!(
                        "control ({mode}, without the scene's changes): pass {} ({})",
                        p.pass,
                        spectrum::pass_figures(&p)
                    );
                    layout::log_event(rec, p.end_s + offset, &text, false).map_err(log_error)?;
                }
                crate::sim::ControlFrame::End(m) => {
                    if let Some(run) = control.as_mut() {
                        run.series.flush(rec).map_err(log_error)?;
                        run.metrics = Some(*m);
                    }
                    if let Some(s) = &scene
                        && summaries.len() == lanes.len()
                    {
                        log_summary(rec, s, &shown, &lanes, &summaries, control.as_ref())?;
                    }
                }
            },
            Frame::End {
                mode,
                metrics,
                interrupted,
            } => {
                if let Some(lane) = lanes.get_mut(mode.name()) {
                    lane.flush(rec)?;
                }
                difference.flush(rec).map_err(log_error)?;
                if interrupted {
                    let text = format!(
                        "{}: run interrupted at t = {:.4} s",
                        mode.name(),
                        metrics.sim_time_s
                    );
                    layout::log_event(rec, metrics.sim_time_s, &text, true).map_err(log_error)?;
                }
                let end_s = metrics.sim_time_s;
                summaries.insert(mode.name(), *metrics);
                if let Some(l) = lesson.as_mut()
                    && summaries.len() == lanes.len()
                {
                    // A caption at the very end, which no sample reached.
                    l.log_due(rec, end_s + 1e-9).map_err(log_error)?;
                }
                if let Some(s) = &scene
                    && summaries.len() == lanes.len()
                {
                    log_summary(rec, s, &shown, &lanes, &summaries, control.as_ref())?;
                }
            }
        }
    }
    for lane in lanes.values_mut() {
        lane.flush(rec)?;
    }
    if let Some(run) = control.as_mut() {
        run.series.flush(rec).map_err(log_error)?;
    }
    difference.flush(rec).map_err(log_error)?;
    rec.flush_blocking().map_err(VizError::Flush)
}

/// The results, each run under its machine's name (which follows a live change),
/// and the control run's beside them.
fn log_summary(
    rec: &RecordingStream,
    scene: &crate::scene::Scene,
    shown: &Shown,
    lanes: &BTreeMap<&'static str, Lane>,
    summaries: &BTreeMap<&'static str, crate::sim::RunMetrics>,
    control: Option<&ControlRun>,
) -> Result<(), VizError> {
    let mut runs: Vec<(String, &crate::sim::RunMetrics)> = summaries
        .iter()
        .map(|(name, m)| {
            let title = lanes
                .get(name)
                .map_or_else(|| (*name).to_string(), |l| l.machine.name());
            (title, m)
        })
        .collect();
    if let Some(m) = control.and_then(|c| c.metrics.as_ref()) {
        runs.push((
            format!("control: {}, without the scene's changes", m.mode.name()),
            m,
        ));
    }
    layout::log_summary(rec, scene, shown, &runs).map_err(log_error)
}

/// The control run of a scene with changes: plotted in grey beside its run.
struct ControlRun {
    mode: Mode,
    series: plots::Series,
    metrics: Option<crate::sim::RunMetrics>,
}

impl ControlRun {
    fn new(mode: Mode, watched: bool) -> Self {
        Self {
            mode,
            series: plots::Series::new(plots::CONTROL, watched),
            metrics: None,
        }
    }
}

/// One run of the recording: its machine, its plotted series, and the motions whose
/// frequencies set how often the machine's poses are sent.
struct Lane {
    machine: machine::Machine,
    series: plots::Series,
    motions: Motions,
    wheel_diameter_m: f64,
    /// The last sample's time (a pass's profile is logged at it).
    last_t_s: f64,
    /// The grit kinematics, where they apply (not on a reciprocating table).
    grits: Option<grit::GritLog>,
}

impl Lane {
    /// Sends what the lane has buffered.
    fn flush(&mut self, rec: &RecordingStream) -> Result<(), VizError> {
        self.series.flush(rec).map_err(log_error)?;
        self.machine.flush(rec).map_err(log_error)?;
        if let Some(g) = self.grits.as_mut() {
            g.flush(rec).map_err(log_error)?;
        }
        Ok(())
    }
}

/// The frequencies of the motions the 3D views draw: the wheel's turning, the
/// exciter's (while it runs), and the chatter the stability analysis predicts.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Motions {
    wheel_hz: f64,
    exciter_hz: Option<f64>,
    chatter_hz: Option<f64>,
}

impl Motions {
    /// At the start of a run: the chatter predicted at the scene's set depth (the
    /// passes' own depths replace it as they end).
    fn new(scene: &crate::scene::Scene, mode: Mode) -> Self {
        let depth_m = scene.process.depth_of_cut_mm * 1e-3;
        Self {
            wheel_hz: crate::model::wheel_speed_rad_per_s(scene) / std::f64::consts::TAU,
            exciter_hz: (mode == Mode::Vibratory).then_some(scene.exciter.frequency_hz),
            chatter_hz: (depth_m > 0.0 && scene.process.in_contact)
                .then(|| crate::analysis::stability::at_depth(scene, mode, depth_m).ok())
                .flatten()
                .map(|a| a.chatter_frequency_hz),
        }
    }

    fn fastest_hz(&self) -> f64 {
        [Some(self.wheel_hz), self.exciter_hz, self.chatter_hz]
            .into_iter()
            .flatten()
            .fold(0.0, f64::max)
    }
}
