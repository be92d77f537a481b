//! A lesson's captions: each logged as a `TextDocument` at `paths::LESSON` from its time
//! on, so that the "lesson" view shows the caption of the time under the cursor, live
//! and when scrubbing a shared recording. The session fills them with the runs'
//! figures (`session::captions`).

use super::paths;
use rerun::{RecordingStream, RecordingStreamError, TextDocument};

/// Logs a filled caption at its time `t_s` on the recording's time line.
pub fn log(rec: &RecordingStream, t_s: f64, text: &str) -> Result<(), RecordingStreamError> {
    rec.set_duration_secs(paths::TIMELINE, t_s);
    rec.log(paths::LESSON, &TextDocument::from_markdown(text))
}
