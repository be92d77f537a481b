//! `vibrogrind converge`: the scene at three refinements and the error of its settings.

use std::path::PathBuf;

use anyhow::Result;

use vibrogrind::analysis::convergence;

use super::{Bar, Unit, load};

#[derive(clap::Args)]
pub(super) struct ConvergeArgs {
    scene: PathBuf,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

impl ConvergeArgs {
    pub(super) fn run(&self) -> Result<()> {
        converge(self)
    }
}

fn converge(args: &ConvergeArgs) -> Result<()> {
    let path = args.scene.as_path();
    let scene = load(path)?;
    let bar = Bar::new(Unit::Items("runs"));
    let c = convergence::study(&scene, Some(&bar.progress()));
    bar.finish();
    let c = c?;
    if args.json {
        say!("{}", serde_json::to_string_pretty(&c)?)?;
        return Ok(());
    }
    say!(
        "# {} ({} run; solver: {}, refined twice)",
        path.display(),
        c.mode,
        scene.solver.describe()
    )?;
    say!("level  step_s     rtol      steps   rhs_evaluations  breaking_points  wall_s")?;
    for (i, l) in c.levels.iter().enumerate() {
        let rtol = l.rtol.map_or("-".to_string(), |r| format!("{r:.0e}"));
        say!(
            "{i:<6} {:<10.3e} {rtol:<9} {:<7} {:<16} {:<16} {:.3}",
            l.step_s,
            l.steps,
            l.rhs_evaluations,
            l.breaking_points,
            l.wall_s
        )?;
    }
    say!()?;
    say!(
        "quantity        |0-1|       |1-2|       ratio   at_s      ratio at pass starts  error of level 0"
    )?;
    for q in &c.quantities {
        say!(
            "{:<15} {:<11.3e} {:<11.3e} {:<7.1} {:<9.4} {:<21} {}",
            q.quantity,
            q.difference_1,
            q.difference_2,
            q.ratio,
            q.at_s,
            q.pass_start_ratio_text(),
            q.error_text()
        )?;
    }
    say!()?;
    if c.converging {
        say!(
            "converging: every ratio above, over the run and at the pass starts, exceeds 1.5; the error of the scene's settings is estimated above"
        )?;
    } else {
        say!("NOT converging: refine the step or tolerances before trusting these figures:")?;
        for why in &c.not_converging {
            say!("  {why}")?;
        }
    }
    Ok(())
}
