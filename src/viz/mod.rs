//! The viewer side: the only module that imports rerun. It opens the recording
//! (a spawned or running viewer, a file, or standard output), and its logger turns
//! the simulation's plain [`Frame`]s into the 3D machine, the plots and the text.

#[cfg(feature = "web")]
pub mod class;
mod detached;
mod fit;
mod grit;
mod layout;
mod lesson;
mod logger;
mod machine;
mod map;
mod numbered;
mod paths;
mod plots;
pub mod pose;
mod published;
pub mod relief;
mod reproduction;
mod saved;
mod spectrum;
mod stability;
#[cfg(feature = "web")]
mod stream;
mod style;
#[cfg(feature = "web")]
pub mod web;

pub use fit::save_fit;
pub use logger::log_session;
pub use machine::parts_bytes;
pub use map::save_map;
pub use numbered::{latest, next_recording};
pub use plots::PLOT_INTERVAL_S;
pub use published::recording_info;
#[cfg(feature = "web")]
pub use published::viewer_files;
pub use reproduction::save_reproduction;
pub use saved::{Saved, ShowError};
pub use stability::save_stability;

use std::path::{Path, PathBuf};
use std::str::FromStr;

use rerun::{RecordingStream, RecordingStreamBuilder};
use thiserror::Error;

use crate::scene::Mode;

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
    pub first: crate::scene::View,
    pub exaggeration: crate::session::Exaggeration,
    /// The scene has captions: a "lesson" view shows them.
    pub lesson: bool,
    /// The "one grit" drawing's scale, from the scene.
    pub grit: grit::GritScale,
}

impl Shown {
    /// The runs of `scene` in `modes`, on the scene's tab, with the default factors.
    pub fn new(scene: &crate::scene::Scene, modes: &[Mode]) -> Self {
        Self {
            modes: modes.to_vec(),
            first: scene.view,
            exaggeration: crate::session::Exaggeration::default(),
            lesson: !scene.captions.is_empty(),
            grit: grit::GritScale::new(&crate::session::ChipScale::new(scene, modes)),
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
