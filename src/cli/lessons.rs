//! `vibrogrind lessons`: the shipped lessons and what-ifs, each with its purpose and
//! the command that runs it.

use std::path::PathBuf;

use anyhow::{Context, Result};

use vibrogrind::scene::View;
use vibrogrind::scene::catalogue::{self, Kind};

#[derive(clap::Args)]
pub(super) struct LessonsArgs {
    /// The folder of scenes.
    #[arg(long, default_value = "scenes")]
    dir: PathBuf,
}

impl LessonsArgs {
    pub(super) fn run(&self) -> Result<()> {
        let entries = catalogue::catalogue(&self.dir)
            .with_context(|| format!("cannot read the scenes in {}", self.dir.display()))?;
        if entries.is_empty() {
            anyhow::bail!(
                "no lesson-*.toml or what-if-*.toml in {}",
                self.dir.display()
            );
        }
        let mut heading = None;
        for (kind, e) in &entries {
            if heading != Some(*kind) {
                heading = Some(*kind);
                say!(
                    "{}",
                    match kind {
                        Kind::Lesson => "Lessons (docs/teaching.md gives an order):",
                        Kind::WhatIf => "\nWhat-ifs:",
                    }
                )?;
            }
            let mut purpose = e.purpose.clone();
            if let Some(first) = purpose.get(..1) {
                purpose = first.to_uppercase() + &purpose[1..];
            }
            say!("  {purpose}")?;
            if e.view == View::default() {
                say!("      vibrogrind run {}", e.file.display())?;
            } else {
                say!(
                    "      vibrogrind run {}   (opens on its {} view)",
                    e.file.display(),
                    e.view.name()
                )?;
            }
        }
        Ok(())
    }
}
