//! What `vibrogrind publish` needs from recordings and from rerun: each checked
//! recording's lesson title and first caption (as the lesson view shows them) and its
//! length in simulated time, and the pinned web viewer's files, shipped inside the
//! rerun crate, so that a published page never meets a mismatched viewer.

use std::path::Path;

use rerun::TextDocument;
use rerun::log::{Chunk, LogMsg};

use super::VizError;
use super::paths;
use super::saved::Saved;
use crate::report::page::RecordingInfo;

/// Reads and checks the recording at `path` (as `view` does) and gives what a page
/// says of it.
pub fn recording_info(path: &Path) -> Result<RecordingInfo, VizError> {
    let saved = Saved::read(path)?;
    let lesson = rerun::EntityPath::from(paths::LESSON);
    let timeline = rerun::TimelineName::from_static_str(paths::TIMELINE);
    let text = TextDocument::descriptor_text().component;
    let mut first: Option<(i64, String)> = None;
    let mut t_end_ns = 0_i64;
    for msg in saved.messages() {
        let LogMsg::ArrowMsg(store, arrow) = msg else {
            continue;
        };
        if store.kind() != rerun::StoreKind::Recording {
            continue;
        }
        let Ok(chunk) = Chunk::from_arrow_msg(arrow) else {
            continue;
        };
        let Some(times) = chunk.timelines().get(&timeline) else {
            continue;
        };
        t_end_ns = t_end_ns.max(times.time_range().max().as_i64());
        if chunk.entity_path() != &lesson {
            continue;
        }
        for (t, texts) in times
            .times_raw()
            .iter()
            .zip(chunk.iter_slices::<String>(text))
        {
            if let Some(caption) = texts.first()
                && first.as_ref().is_none_or(|(t0, _)| t < t0)
            {
                first = Some((*t, caption.to_string()));
            }
        }
    }
    let (title, caption) = match first {
        Some((_, markdown)) => {
            let (title, rest) = split_title(&markdown);
            (title, Some(plain(&rest)))
        }
        None => (None, None),
    };
    Ok(RecordingInfo {
        title,
        caption,
        t_end_s: t_end_ns as f64 * 1e-9,
    })
}

/// A caption's leading bold sentence and the rest: "**A step.** Four passes" gives
/// ("A step.", "Four passes").
fn split_title(markdown: &str) -> (Option<String>, String) {
    let text = markdown.trim_start();
    if let Some(after) = text.strip_prefix("**")
        && let Some(end) = after.find("**")
    {
        let title = after[..end].trim().to_string();
        return (Some(title), after[end + 2..].trim().to_string());
    }
    (None, text.to_string())
}

/// Markdown's emphasis marks removed.
fn plain(markdown: &str) -> String {
    markdown.replace("**", "").replace('*', "")
}

/// The web viewer's files (name, bytes) as rerun's own server serves them.
#[cfg(feature = "web")]
pub fn viewer_files() -> Result<Vec<(&'static str, Vec<u8>)>, VizError> {
    let data = re_web_viewer_server::WebViewerData::load(None)
        .map_err(|e| VizError::Web(super::web::WebError::Viewer(e.to_string())))?;
    Ok(vec![
        ("index.html", data.index_html().to_vec()),
        ("re_viewer.js", data.viewer_js().to_vec()),
        ("re_viewer_bg.wasm", data.viewer_wasm().to_vec()),
        ("favicon.ico", data.favicon().to_vec()),
        ("apple-touch-icon.png", data.apple_touch_icon().to_vec()),
        ("sw.js", data.sw_js().to_vec()),
    ])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_title_is_the_bold_lead() {
        assert_eq!(
            split_title("**A step in the depth of cut.** Four *infeed* passes"),
            (
                Some("A step in the depth of cut.".to_string()),
                "Four *infeed* passes".to_string()
            )
        );
        assert_eq!(split_title("No title here"), (None, "No title here".into()));
        assert_eq!(plain("Four *infeed* **passes**"), "Four infeed passes");
    }
}
