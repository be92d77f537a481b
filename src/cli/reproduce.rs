//! `vibrogrind reproduce`: the paper's cases, the report and its recording.

use std::path::Path;

use anyhow::{Context, Result};

use vibrogrind::analysis::reproduce;
use vibrogrind::report;
#[cfg(feature = "viewer")]
use vibrogrind::viz;

use super::Bar;

pub(super) fn reproduce(out: &Path, quick: bool, scenes: &Path) -> Result<()> {
    let bar = Bar::new();
    let opts = reproduce::Options {
        quick,
        // rayon's count: every core, or RAYON_NUM_THREADS (as for sweeps).
        threads: rayon::current_num_threads(),
        progress: Some(bar.progress()),
    };
    let rep = reproduce::reproduce(scenes, &opts);
    bar.finish();
    let rep = rep?;
    report::write_report(&rep, out)
        .with_context(|| format!("cannot write the report into {}", out.display()))?;
    #[cfg(feature = "viewer")]
    viz::save_reproduction(&rep, &out.join("reproduce.rrd"))?;
    #[cfg(not(feature = "viewer"))]
    eprintln!("reproduce.rrd not written: this vibrogrind was built without the `viewer` feature");
    for c in &rep.claims {
        say!("{:<22} {} — model: {}", c.verdict.text(), c.claim, c.model)?;
    }
    for (case, t) in &rep.timings {
        say!("{t:>8.2} s  {case}")?;
    }
    say!(
        "{:>8.2} s  in all; report in {}",
        rep.wall_s,
        out.join("report.md").display()
    )?;
    Ok(())
}
