//! A saved recording opened again (`vibrogrind view`): read whole and checked first,
//! so that a file that is not a recording, is cut short or comes from another Rerun
//! gets one clear line, then sent with its own blueprint to a native viewer or served
//! to browsers.

use std::path::{Path, PathBuf};
use std::time::Duration;

use rerun::external::re_build_info::CrateVersion;
use rerun::external::re_log_encoding::{
    CodecError, Decodable as _, DecoderApp, StreamFooter, StreamHeader,
};
use rerun::log::LogMsg;
use rerun::sink::LogSink as _;

use super::VizError;

/// How long the native viewer may take to take the whole file.
const DELIVERY_TIMEOUT: Duration = Duration::from_secs(60);

/// A checked recording.
#[derive(Debug)]
pub struct Saved {
    pub path: PathBuf,
    msgs: Vec<LogMsg>,
}

impl Saved {
    /// Reads and checks the recording at `path`: its header (a Rerun recording, of a
    /// version this Rerun reads), its footer (a finished recording; a killed run or an
    /// incomplete copy has none), every message, and that it holds data.
    pub fn read(path: &Path) -> Result<Self, VizError> {
        let bad = |problem: String| VizError::NotARecording {
            path: path.to_path_buf(),
            problem,
        };
        let meta = std::fs::metadata(path).map_err(|e| bad(format!("cannot be read ({e})")))?;
        if !meta.is_file() {
            return Err(bad("is not a file".into()));
        }
        let bytes = std::fs::read(path).map_err(|e| bad(format!("cannot be read ({e})")))?;
        let Some(head) = bytes.get(..StreamHeader::ENCODED_SIZE_BYTES) else {
            return Err(bad("holds no data (an empty or cut-short recording)".into()));
        };
        let ours = CrateVersion::LOCAL;
        let theirs = match StreamHeader::from_rrd_bytes(head) {
            Ok(header) => CrateVersion::from_bytes(header.version),
            Err(CodecError::OldRrdVersion) => {
                return Err(bad(format!(
                    "was written by a Rerun older than 0.23; this vibrogrind reads Rerun {ours} recordings (open it with the viewer of its own version)"
                )));
            }
            Err(_) => return Err(bad("is not a Rerun recording".into())),
        };
        if !theirs.is_compatible_with(ours) {
            return Err(bad(format!(
                "was written by Rerun {theirs}; this vibrogrind reads Rerun {ours} recordings (open it with the viewer of its own version)"
            )));
        }
        let finished = bytes
            .len()
            .checked_sub(StreamFooter::ENCODED_SIZE_BYTES)
            .is_some_and(|at| StreamFooter::from_rrd_bytes(&bytes[at..]).is_ok());
        if !finished {
            return Err(bad(
                "is cut short: it lacks the footer a finished recording ends with (the run that wrote it was killed, or the copy is incomplete)".into(),
            ));
        }
        let msgs = DecoderApp::decode_lazy(bytes.as_slice())
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| bad(format!("is damaged ({e})")))?;
        if !msgs.iter().any(|m| matches!(m, LogMsg::ArrowMsg(..))) {
            return Err(bad("holds no data".into()));
        }
        Ok(Self {
            path: path.to_path_buf(),
            msgs,
        })
    }

    /// The recording's messages, in the file's order.
    pub fn messages(&self) -> &[LogMsg] {
        &self.msgs
    }

    /// Spawns a native viewer (or uses one already listening) and sends it the file.
    pub fn show_native(&self) -> Result<(), ShowError> {
        let info = rerun::spawn(&rerun::SpawnOptions::default())
            .map_err(|e| ShowError::NoViewer(super::spawn_problem(&e)))?;
        let url = format!("rerun+http://127.0.0.1:{}/proxy", info.port);
        let uri = url
            .parse::<rerun::external::re_uri::ProxyUri>()
            .map_err(|_| ShowError::Viz(VizError::Url(url.clone())))?;
        let sink = rerun::sink::GrpcSink::new(uri);
        sink.send_all(self.msgs.clone());
        sink.flush_blocking(DELIVERY_TIMEOUT)
            .map_err(|e| ShowError::Viz(VizError::Flush(e)))
    }

    /// Serves the file to browsers; it is served while the returned server lives.
    #[cfg(feature = "web")]
    pub fn serve(&self, opts: &super::web::WebOptions) -> Result<super::web::WebServer, VizError> {
        let server = super::web::WebServer::start(opts)?;
        server.sink().send_all(self.msgs.clone());
        Ok(server)
    }
}

/// Why a saved recording could not be shown in a native viewer.
#[derive(Debug, thiserror::Error)]
pub enum ShowError {
    #[error("no native Rerun viewer could be started ({0})")]
    NoViewer(String),
    #[error(transparent)]
    Viz(#[from] VizError),
}
