//! A page of lessons (`vibrogrind publish`): a folder that any static web host serves
//! (a course page, a university web space, GitHub Pages) with an index of the
//! recordings, their titles and first captions, the pinned web viewer's files and the
//! recordings, each opening in that viewer from a link. A student needs a browser and
//! the link, nothing else.

use std::path::{Path, PathBuf};

use thiserror::Error;

/// What the index says of one recording.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordingInfo {
    /// The first caption's bold lead ("A step in the depth of cut."), or `None` for a
    /// recording without a lesson.
    pub title: Option<String>,
    /// The first caption as plain text, without its lead.
    pub caption: Option<String>,
    /// The last time on the simulation's time line (s).
    pub t_end_s: f64,
}

/// A recording to publish: where it is and what it holds.
#[derive(Debug, Clone)]
pub struct Entry {
    pub source: PathBuf,
    pub info: RecordingInfo,
}

/// The published folder.
#[derive(Debug)]
pub struct Publication {
    pub index: PathBuf,
    /// Each recording's name in `recordings/` and its size (bytes).
    pub recordings: Vec<(String, u64)>,
    /// The whole folder's size (bytes), the viewer included.
    pub bytes: u64,
}

#[derive(Debug, Error)]
pub enum PageError {
    #[error("{first} and {second} have the same file name; a page lists each recording by its name (rename one)", first = .0.display(), second = .1.display())]
    SameName(PathBuf, PathBuf),
    #[error("{} has no file name", .0.display())]
    NoName(PathBuf),
    #[error("cannot write {path}: {cause}", path = .path.display())]
    Write {
        path: PathBuf,
        cause: std::io::Error,
    },
    #[error("cannot copy {from} to {to}: {cause}", from = .from.display(), to = .to.display())]
    Copy {
        from: PathBuf,
        to: PathBuf,
        cause: std::io::Error,
    },
}

/// The folder under `out` that holds the viewer's files.
pub const VIEWER_DIR: &str = "viewer";
/// The folder under `out` that holds the recordings.
pub const RECORDINGS_DIR: &str = "recordings";

/// Writes the page into `out`: `index.html`, `viewer/` (the files given, as the
/// viewer's server names them) and `recordings/` (copies of the entries).
pub fn publish(
    out: &Path,
    viewer: &[(&str, Vec<u8>)],
    entries: &[Entry],
) -> Result<Publication, PageError> {
    let mut names: Vec<(String, &Path)> = Vec::new();
    for e in entries {
        let name = e
            .source
            .file_name()
            .and_then(|n| n.to_str())
            .ok_or_else(|| PageError::NoName(e.source.clone()))?
            .to_string();
        if let Some((_, other)) = names.iter().find(|(n, _)| *n == name) {
            return Err(PageError::SameName(other.to_path_buf(), e.source.clone()));
        }
        names.push((name, &e.source));
    }
    let write = |path: PathBuf, bytes: &[u8]| -> Result<u64, PageError> {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(|cause| PageError::Write {
                path: dir.to_path_buf(),
                cause,
            })?;
        }
        std::fs::write(&path, bytes).map_err(|cause| PageError::Write { path, cause })?;
        Ok(bytes.len() as u64)
    };
    let mut bytes = 0;
    for (name, content) in viewer {
        let content = if *name == "index.html" {
            with_policy(content)
        } else {
            content.clone()
        };
        bytes += write(out.join(VIEWER_DIR).join(name), &content)?;
    }
    let mut recordings = Vec::new();
    for (name, source) in &names {
        let to = out.join(RECORDINGS_DIR).join(name);
        write(to.clone(), &[])?;
        let size = std::fs::copy(source, &to).map_err(|cause| PageError::Copy {
            from: source.to_path_buf(),
            to,
            cause,
        })?;
        bytes += size;
        recordings.push((name.clone(), size));
    }
    let index = out.join("index.html");
    let html = index_html(entries, &recordings);
    bytes += write(index.clone(), html.as_bytes())?;
    Ok(Publication {
        index,
        recordings,
        bytes,
    })
}

/// The viewer's page may load and connect to its own site only (script, style, wasm,
/// the recordings). The pinned web viewer otherwise fetches a font from Google and
/// sends usage analytics to rerun.io, which it has no setting to turn off: a class's
/// browsers should not report to third parties, and a page served without internet
/// must not wait on them.
pub const VIEWER_POLICY: &str = "default-src 'self'; script-src 'self' 'unsafe-inline' 'wasm-unsafe-eval'; style-src 'self' 'unsafe-inline'; img-src 'self' data: blob:; font-src 'self' data:; connect-src 'self'; worker-src 'self' blob:";

/// The viewer's page with [`VIEWER_POLICY`] as its first element.
fn with_policy(index_html: &[u8]) -> Vec<u8> {
    let meta =
        format!("<meta http-equiv=\"Content-Security-Policy\" content=\"{VIEWER_POLICY}\" />\n");
    let text = String::from_utf8_lossy(index_html);
    // Before anything the page loads: rerun's page opens with its meta tags.
    match text.find("<meta") {
        Some(at) => format!("{}{meta}{}", &text[..at], &text[at..]).into_bytes(),
        None => format!("{meta}{text}").into_bytes(),
    }
}

/// Text made safe inside HTML elements and attributes.
fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Percent-encoding of a file name for a URL path (letters, digits, `-._` kept).
fn url_path(name: &str) -> String {
    name.bytes()
        .map(|b| {
            if b.is_ascii_alphanumeric() || b"-._".contains(&b) {
                char::from(b).to_string()
            } else {
                format!("%{b:02X}")
            }
        })
        .collect()
}

/// A size in MB with one decimal.
fn megabytes(bytes: u64) -> String {
    format!("{:.1} MB", bytes as f64 / 1e6)
}

/// The index page: one card per recording, in the order given.
fn index_html(entries: &[Entry], recordings: &[(String, u64)]) -> String {
    let mut cards = String::new();
    for (e, (name, size)) in entries.iter().zip(recordings) {
        let stem = name.strip_suffix(".rrd").unwrap_or(name);
        let title = e.info.title.as_deref().unwrap_or(stem);
        let file = format!("{RECORDINGS_DIR}/{}", url_path(name));
        put!(cards, "<article class=\"lesson\">");
        put!(cards, "  <h2>{}</h2>", escape(title));
        if let Some(caption) = e.info.caption.as_deref().filter(|c| !c.is_empty()) {
            put!(cards, "  <p>{}</p>", escape(caption));
        }
        put!(
            cards,
            "  <p class=\"meta\">{:.2} s of simulated grinding · {} · <code>{}</code></p>",
            e.info.t_end_s,
            megabytes(*size),
            escape(name)
        );
        put!(
            cards,
            "  <p><a class=\"open\" data-rrd=\"{file}\" href=\"{VIEWER_DIR}/?url={}\">Open in the viewer</a> <a class=\"download\" href=\"{file}\" download>Download the recording</a></p>",
            url_path(&file)
        );
        put!(cards, "</article>");
    }
    PAGE.replace("{cards}", &cards)
        .replace("{version}", env!("CARGO_PKG_VERSION"))
}

/// The page around the cards. Plain HTML and a few lines of JavaScript: the links
/// get the recording's absolute URL (the viewer fetches what `url` names), and a page
/// opened from disk says that it needs a web server.
const PAGE: &str = r#"<!doctype html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>Grinding lessons: vibrogrind recordings</title>
<link rel="icon" href="viewer/favicon.ico">
<style>
  body { font: 17px/1.5 system-ui, sans-serif; max-width: 52rem; margin: 2rem auto; padding: 0 1rem; color: #1d2430; background: #fbfbfa; }
  h1 { font-size: 1.7rem; margin-bottom: 0.2rem; }
  .lead { color: #4a5565; margin-top: 0; }
  .lesson { background: #fff; border: 1px solid #d9dde3; border-left: 5px solid #1f78b4; border-radius: 6px; padding: 0.6rem 1.2rem; margin: 1rem 0; }
  .lesson h2 { font-size: 1.2rem; margin: 0.4rem 0; }
  .meta { color: #5b6575; font-size: 0.9rem; }
  a.open { display: inline-block; background: #1f78b4; color: #fff; padding: 0.35rem 0.9rem; border-radius: 4px; text-decoration: none; font-weight: 600; }
  a.download { margin-left: 1rem; color: #1f78b4; }
  #local { display: none; background: #fff4e0; border: 1px solid #e6a23c; padding: 0.6rem 1rem; border-radius: 6px; }
  footer { color: #5b6575; font-size: 0.85rem; margin-top: 2rem; border-top: 1px solid #d9dde3; padding-top: 0.6rem; }
  code { font-size: 0.9em; }
</style>
</head>
<body>
<h1>Grinding lessons</h1>
<p class="lead">Surface grinding with and without a superimposed oscillation of the workpiece, simulated by vibrogrind. Each lesson opens in the Rerun web viewer in this browser: nothing to install. Press play (space bar) and watch the lesson panel: its captions follow the time cursor.</p>
<p id="local">This page was opened from a file. Browsers do not load the viewer from files: serve this folder from a web server (for a test on this computer, run <code>python3 -m http.server</code> in this folder and open <code>http://localhost:8000</code>).</p>
{cards}<footer>
Made with vibrogrind {version}. The viewer in <code>viewer/</code> is Rerun 0.36.3, the version that wrote these recordings; it loads nothing from other sites and sends no usage data. A downloaded recording also opens in the native viewer: <code>pip install rerun-sdk==0.36.3</code>, then <code>rerun FILE.rrd</code>.
</footer>
<script>
  if (location.protocol === "file:") {
    document.getElementById("local").style.display = "block";
  }
  for (const a of document.querySelectorAll("a.open")) {
    const rrd = new URL(a.dataset.rrd, location.href).href;
    a.href = "viewer/?url=" + encodeURIComponent(rrd);
  }
</script>
</body>
</html>
"#;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn titles_and_names_are_escaped_and_encoded() {
        assert_eq!(escape("a <b> & \"c\""), "a &lt;b&gt; &amp; &quot;c&quot;");
        assert_eq!(url_path("lesson one+2.rrd"), "lesson%20one%2B2.rrd");
    }
}
