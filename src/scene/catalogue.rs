//! The shipped lessons and what-ifs: each scene file's purpose is the first sentence
//! of the comment it opens with.

use std::path::{Path, PathBuf};

/// One scene of the catalogue.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Entry {
    pub file: PathBuf,
    /// What the scene is for, in one sentence.
    pub purpose: String,
    /// The tab the viewer opens on (the scene's `view`).
    pub view: super::View,
}

/// Which kind of scene a file is, by its name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Lesson,
    WhatIf,
}

/// The longest purpose shown, in characters.
const MAX_PURPOSE_CHARS: usize = 200;

/// A purpose shorter than this (a headline) takes the next sentence too.
const HEADLINE_CHARS: usize = 40;

/// The first sentence of the comment block a scene file opens with (the next one too
/// after a headline), without its "Lesson:".
pub fn purpose(text: &str) -> String {
    let comment: Vec<&str> = text
        .lines()
        .map_while(|l| l.trim_start().strip_prefix('#'))
        .map(str::trim)
        .collect();
    let joined = comment.join(" ");
    let joined = joined.strip_prefix("Lesson:").unwrap_or(&joined).trim();
    let end_after = |from: usize| {
        joined[from..]
            .char_indices()
            .find(|&(i, c)| {
                matches!(c, '.' | '?')
                    && joined[from + i + 1..]
                        .chars()
                        .next()
                        .is_none_or(char::is_whitespace)
            })
            .map_or(joined.len(), |(i, c)| from + i + c.len_utf8())
    };
    let mut end = end_after(0);
    if joined[..end].chars().count() < HEADLINE_CHARS && end < joined.len() {
        end = end_after(end);
    }
    let sentence = &joined[..end];
    match sentence.char_indices().nth(MAX_PURPOSE_CHARS) {
        Some((at, _)) => format!("{}…", &sentence[..at]),
        None => sentence.to_string(),
    }
}

/// The lessons (`lesson-*.toml`) and what-ifs (`what-if-*.toml`) in `dir`, lessons
/// first, each in name order.
pub fn catalogue(dir: &Path) -> std::io::Result<Vec<(Kind, Entry)>> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir)? {
        let path = entry?.path();
        let Some(name) = path.file_name().map(|n| n.to_string_lossy().into_owned()) else {
            continue;
        };
        let kind = if name.starts_with("lesson-") {
            Kind::Lesson
        } else if name.starts_with("what-if-") {
            Kind::WhatIf
        } else {
            continue;
        };
        if !name.ends_with(".toml") {
            continue;
        }
        let text = std::fs::read_to_string(&path)?;
        out.push((
            kind,
            Entry {
                purpose: purpose(&text),
                // A scene that does not load opens where `run` says why.
                view: super::Scene::load(&path).map_or_else(|_| super::View::default(), |s| s.view),
                file: path,
            },
        ));
    }
    out.sort_by(|a, b| (a.0 == Kind::WhatIf, &a.1.file).cmp(&(b.0 == Kind::WhatIf, &b.1.file)));
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_purpose_is_the_first_sentence_of_the_opening_comment() {
        assert_eq!(
            purpose(
                "# Lesson: a step in the depth of cut.\n# Four passes. Then more.\nt_end_s = 1\n"
            ),
            "a step in the depth of cut. Four passes."
        );
        assert_eq!(
            purpose(
                "# What if the table reciprocated, as a grinder's does,\n# instead of passing? Here it runs.\n"
            ),
            "What if the table reciprocated, as a grinder's does, instead of passing?"
        );
        // A decimal point is no sentence's end.
        assert_eq!(
            purpose("# At 1.5 s the exciter moves.\n"),
            "At 1.5 s the exciter moves."
        );
        assert_eq!(purpose("t_end_s = 1\n"), "");
    }
}
