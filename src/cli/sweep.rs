//! `vibrogrind sweep`: parameter studies from plan files, in shards on one machine
//! or as a Slurm array job, merged into one Parquet table, and mapped.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};

use vibrogrind::analysis::contour::level_line;
use vibrogrind::report::stability::BOUNDARY_LABEL;
use vibrogrind::report::svg::{Diverging, HeatMap};
use vibrogrind::sweep::plan::Plan;
use vibrogrind::sweep::slurm::{self, SlurmOptions};
use vibrogrind::sweep::study::{self, RESULT_COLUMNS, Shard};

use super::{Bar, Unit};

#[derive(clap::Args)]
#[command(args_conflicts_with_subcommands = true)]
pub(super) struct SweepArgs {
    #[command(subcommand)]
    action: Option<SweepAction>,
    /// The plan file.
    plan: Option<PathBuf>,
    /// Folder of the results (part files in DIR/parts; points already there are
    /// skipped, so a killed shard re-run does only what is missing).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Run shard I of N (0 <= I < N: the points whose index is I modulo N). Default:
    /// from SLURM_ARRAY_TASK_ID/COUNT or JOB_COMPLETION_INDEX with
    /// VIBROGRIND_SHARD_COUNT, else the whole plan.
    #[arg(long, value_name = "I/N")]
    shard: Option<String>,
}

#[derive(clap::Subcommand)]
enum SweepAction {
    /// Combine the shards' results into DIR/merged.parquet, checking that every point
    /// is there exactly once.
    Merge {
        dir: PathBuf,
        /// Also write the table as CSV.
        #[arg(long)]
        csv: Option<PathBuf>,
    },
    /// Map a result column over two axes (SVG).
    Plot {
        dir: PathBuf,
        #[arg(long)]
        x: String,
        #[arg(long)]
        y: String,
        #[arg(long)]
        value: String,
        /// The SVG file (default DIR/VALUE-X-Y.svg).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Write a Slurm array job (one task per shard) and a merge job into DIR, and
    /// print the sbatch command.
    Slurm {
        plan: PathBuf,
        #[arg(long)]
        out: PathBuf,
        #[arg(long)]
        tasks: usize,
        #[arg(long)]
        partition: Option<String>,
        /// The time limit per task (sbatch --time).
        #[arg(long)]
        time: Option<String>,
        #[arg(long, default_value_t = 1)]
        cpus_per_task: usize,
    },
}

impl SweepArgs {
    pub(super) fn run(&self) -> Result<()> {
        sweep(self)
    }
}

fn sweep(args: &SweepArgs) -> Result<()> {
    match &args.action {
        Some(SweepAction::Merge { dir, csv }) => merge(dir, csv.as_deref()),
        Some(SweepAction::Plot {
            dir,
            x,
            y,
            value,
            out,
        }) => plot(dir, x, y, value, out.as_deref()),
        Some(SweepAction::Slurm {
            plan,
            out,
            tasks,
            partition,
            time,
            cpus_per_task,
        }) => {
            let plan = Plan::load(plan)?;
            let binary = std::env::current_exe().context("cannot find the vibrogrind binary")?;
            let scripts = slurm::write(
                &plan,
                out,
                &binary,
                &SlurmOptions {
                    tasks: *tasks,
                    partition: partition.clone(),
                    time: time.clone(),
                    cpus_per_task: *cpus_per_task,
                },
            )?;
            say!(
                "{} points in {tasks} tasks: wrote {} and {}; submit with\n  {}",
                plan.points_len(),
                scripts.sweep.display(),
                scripts.merge.display(),
                scripts.submit
            )
        }
        None => {
            let (Some(plan), Some(out)) = (&args.plan, &args.out) else {
                anyhow::bail!(
                    "`vibrogrind sweep` needs PLAN.toml and --out DIR (or merge, plot, slurm)"
                );
            };
            run(plan, out, args.shard.as_deref())
        }
    }
}

fn run(plan_file: &Path, out: &Path, shard: Option<&str>) -> Result<()> {
    let plan = Plan::load(plan_file)?;
    let shard = match shard {
        Some(s) => Shard::parse(s)?,
        None => Shard::from_env(|k| std::env::var(k).ok())?.unwrap_or(Shard::WHOLE),
    };
    let bar = Bar::new(Unit::Items("points"));
    let start = Instant::now();
    let done = study::run_shard(&plan, shard, out, Some(&bar.progress()));
    bar.finish();
    let done = done?;
    let wall_s = start.elapsed().as_secs_f64();
    let rate = if wall_s > 0.0 {
        done.ran as f64 / wall_s
    } else {
        0.0
    };
    say!(
        "shard {}/{}: {} of the plan's {} points; {} were done before, {} run now ({} failed) in {wall_s:.2} s, {rate:.1} points/s on {} threads, each at {}; results in {}",
        shard.index,
        shard.count,
        done.points,
        plan.points_len(),
        done.already_done,
        done.ran,
        done.failed,
        rayon::current_num_threads(),
        if plan.axes.iter().any(|(path, _)| path.contains("solver.")) {
            "its own solver setting".to_string()
        } else {
            plan.base.solver.describe()
        },
        out.join("parts").display()
    )
}

fn merge(dir: &Path, csv: Option<&Path>) -> Result<()> {
    let table = study::merge(dir)?;
    let merged = dir.join("merged.parquet");
    table.write(&merged)?;
    if let Some(csv) = csv {
        std::fs::write(csv, table.to_csv())
            .with_context(|| format!("cannot write {}", csv.display()))?;
    }
    let failed = table.rows.iter().filter(|r| r.error.is_some()).count();
    let wall: f64 = table.rows.iter().map(|r| r.wall_s).sum();
    say!(
        "{} points, each once ({} ok, {failed} failed), {wall:.1} s of point time; merged into {}{}",
        table.rows.len(),
        table.rows.len() - failed,
        merged.display(),
        csv.map_or_else(String::new, |c| format!(" and {}", c.display()))
    )?;
    for name in table.axes.iter().map(String::as_str).chain(RESULT_COLUMNS) {
        let values: Vec<f64> = table.column(name)?.into_iter().flatten().collect();
        if values.is_empty() {
            continue;
        }
        let (lo, hi) = values
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        let mean = values.iter().sum::<f64>() / values.len() as f64;
        say!("  {name:<24} min {lo:<12.6} mean {mean:<12.6} max {hi:.6}")?;
    }
    for r in table.rows.iter().filter(|r| r.error.is_some()).take(5) {
        say!(
            "  point {} failed: {}",
            r.point,
            r.error.as_deref().unwrap_or_default()
        )?;
    }
    Ok(())
}

fn plot(dir: &Path, x: &str, y: &str, value: &str, out: Option<&Path>) -> Result<()> {
    let table = study::merge(dir)?;
    let (xs_all, ys_all, vs) = (table.column(x)?, table.column(y)?, table.column(value)?);
    let distinct = |v: &[Option<f64>]| {
        let mut d: Vec<f64> = v.iter().flatten().copied().collect();
        d.sort_by(f64::total_cmp);
        d.dedup();
        d
    };
    let (xs, ys) = (distinct(&xs_all), distinct(&ys_all));
    if xs.len() < 2 || ys.len() < 2 {
        anyhow::bail!(
            "`{x}` and `{y}` need at least two values each for a map (a grid plan's axes)"
        );
    }
    if xs.len() * ys.len() > 1_000_000 {
        anyhow::bail!("`{x}` × `{y}` has more than a million cells: map two grid axes");
    }
    // A cell's value is the mean over the rows with its x and y (over the other axes).
    let mut sum = vec![vec![0.0; xs.len()]; ys.len()];
    let mut count = vec![vec![0usize; xs.len()]; ys.len()];
    for ((px, py), v) in xs_all.iter().zip(&ys_all).zip(&vs) {
        if let (Some(px), Some(py), Some(v)) = (px, py, v) {
            let (i, j) = (
                xs.partition_point(|a| a < px),
                ys.partition_point(|a| a < py),
            );
            sum[j][i] += v;
            count[j][i] += 1;
        }
    }
    let values: Vec<Vec<f64>> = sum
        .iter()
        .zip(&count)
        .map(|(s, c)| {
            s.iter()
                .zip(c)
                .map(|(s, &c)| if c > 0 { s / c as f64 } else { f64::NAN })
                .collect()
        })
        .collect();
    let title = format!(
        "{value} over {x} × {y}{}",
        if table.axes.len() > 2 {
            " (mean over the other axes)"
        } else {
            ""
        }
    );
    // β and the gain per pass have their meaning at 1: a diverging scale, and the
    // line where they are 1.
    let (diverging, contour_label) = match value {
        "gain_per_pass" => (Some(Diverging::GAIN), BOUNDARY_LABEL),
        "beta" => (
            Some(Diverging::around(1.0, &values)),
            "β = 1: the vibration leaves the force as it is",
        ),
        _ => (None, ""),
    };
    let contour = if diverging.is_some() {
        level_line(&xs, &ys, &values, 1.0)
    } else {
        Vec::new()
    };
    let map = HeatMap {
        title: &title,
        x_label: x,
        y_label: y,
        xs,
        ys,
        values,
        value_label: value,
        marker: None,
        diverging,
        contour,
        contour_label,
    };
    let file: PathBuf = out.map_or_else(
        || dir.join(format!("{value}-{x}-{y}.svg")),
        Path::to_path_buf,
    );
    std::fs::write(&file, map.to_svg())
        .with_context(|| format!("cannot write {}", file.display()))?;
    #[cfg(feature = "viewer")]
    {
        let rrd = file.with_extension("rrd");
        vibrogrind::viz::save_map(&map, &rrd)?;
        say!(
            "wrote {} and {} (vibrogrind view {})",
            file.display(),
            rrd.display(),
            rrd.display()
        )
    }
    #[cfg(not(feature = "viewer"))]
    say!("wrote {}", file.display())
}
