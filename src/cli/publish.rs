//! `vibrogrind publish FILE.rrd... --out DIR`: a folder of lessons that any static web
//! host serves, each recording opening from a link in the pinned web viewer.

use std::path::PathBuf;

use anyhow::Result;

#[derive(clap::Args)]
pub(super) struct PublishArgs {
    /// The recordings, in the order the page lists them.
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// The folder to write (created if missing; its index.html, viewer/ and the
    /// recordings' copies are replaced).
    #[arg(long, default_value = "published")]
    out: PathBuf,
}

impl PublishArgs {
    pub(super) fn run(&self) -> Result<()> {
        #[cfg(feature = "web")]
        {
            publish(self)
        }
        #[cfg(not(feature = "web"))]
        {
            anyhow::bail!(
                "this vibrogrind was built without the `web` feature, which `publish` needs (it ships the web viewer); build it with the default features"
            )
        }
    }
}

#[cfg(feature = "web")]
fn publish(args: &PublishArgs) -> Result<()> {
    use vibrogrind::report::page::{self, Entry};

    let mut entries = Vec::new();
    for file in &args.files {
        let info = vibrogrind::viz::recording_info(file)?;
        entries.push(Entry {
            source: file.clone(),
            info,
        });
    }
    let viewer = vibrogrind::viz::viewer_files()?;
    let published = page::publish(&args.out, &viewer, &entries)?;
    for ((name, bytes), e) in published.recordings.iter().zip(&entries) {
        say!(
            "  {name}: {} ({:.1} MB, {:.2} s simulated)",
            e.info.title.as_deref().unwrap_or("no lesson"),
            *bytes as f64 / 1e6,
            e.info.t_end_s
        )?;
    }
    say!(
        "vibrogrind: {} written ({} recordings, {:.1} MB with the viewer); serve {} from any web host, or try it here with `python3 -m http.server -d {}`",
        published.index.display(),
        published.recordings.len(),
        published.bytes as f64 / 1e6,
        args.out.display(),
        args.out.display()
    )?;
    Ok(())
}
