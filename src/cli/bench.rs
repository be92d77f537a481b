//! `vibrogrind bench`: the simulation alone, timed.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Result;

use vibrogrind::analysis::stability::chart::{self, ChartAxis};
use vibrogrind::analysis::stability::{self, twin};
use vibrogrind::scene::Mode;
use vibrogrind::sim::CallCosts;

use super::load;

/// What `bench` measures, with the key names `summary --json` uses where they exist.
#[derive(serde::Serialize)]
struct Bench {
    scene: String,
    mode: vibrogrind::scene::Mode,
    /// The solver setting in words, with its preset if it is one.
    solver: String,
    sim_time_s: f64,
    steps: u64,
    rhs_evaluations: u64,
    /// The median wall time of the timed runs, and the fastest.
    wall_s: f64,
    wall_s_min: f64,
    repeats: u32,
    realtime_factor: f64,
    ns_per_rhs_evaluation: f64,
    newton_iterations_per_evaluation: f64,
    history_reads_per_step: f64,
    history_values: usize,
    /// One call of each part timed alone, at the run's end.
    call_costs: CallCosts,
    /// The median wall time split by part: the model (the right-hand sides without
    /// their delayed reads), the history (the delayed reads) and the solver (the rest:
    /// stages, step control, history writes, breaking points, plausibility checks).
    /// From `call_costs` times the counts, so the model and history parts are lower
    /// bounds and the solver part an upper one.
    wall_split_s: WallSplit,
}

#[derive(serde::Serialize)]
struct WallSplit {
    model: f64,
    history: f64,
    solver: f64,
}

/// Calls per part for `call_costs`.
const COST_CALLS: u32 = 20_000;

#[derive(clap::Args)]
pub(super) struct BenchArgs {
    scene: PathBuf,
    /// Number of timed runs; the median is reported (and the fastest).
    #[arg(long, default_value_t = 5)]
    repeat: u32,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
    /// Time the stability analysis instead: a 100 × 100 conventional chart, a
    /// 20 × 20 vibratory chart and the twin-run validation of the scene.
    #[arg(long)]
    stability: bool,
    /// Time a headless recording of the scene instead (both modes if it compares):
    /// its wall time, its size and the parts' share of it.
    #[cfg(feature = "viewer")]
    #[arg(long, conflicts_with = "stability")]
    recording: bool,
    /// Measure work against precision instead: fixed steps and adaptive tolerances
    /// over a range, each run's error in z_rel against a run at a 5e-6 s step, written
    /// to DIR as CSV and as two SVG charts (against wall time, against evaluations).
    #[arg(long, value_name = "DIR", conflicts_with = "stability")]
    work_precision: Option<PathBuf>,
}

impl BenchArgs {
    pub(super) fn run(&self) -> Result<()> {
        bench(self)
    }
}

fn bench(args: &BenchArgs) -> Result<()> {
    let (path, repeat, json) = (args.scene.as_path(), args.repeat, args.json);
    let scene = load(path)?;
    if args.stability {
        return bench_stability(&scene);
    }
    if let Some(dir) = &args.work_precision {
        return bench_work_precision(&scene, path, dir, repeat, json);
    }
    #[cfg(feature = "viewer")]
    if args.recording {
        return bench_recording(&scene, repeat.max(1), json);
    }
    let timed = vibrogrind::analysis::work_precision::timed(&scene, repeat)?;
    let (sim, median) = (timed.last, timed.wall_s);
    let stats = sim.stats();
    let newton = sim.model().newton_iterations();
    let costs = sim.call_costs(COST_CALLS);
    let evaluations = stats.rhs_evaluations.max(1) as f64;
    let reads = stats.history_reads as f64;
    let history_s = 1e-9 * costs.history_read_ns * reads;
    let model_s = (1e-9 * costs.rhs_ns * evaluations - history_s).max(0.0);
    let b = Bench {
        scene: path.display().to_string(),
        mode: scene.mode,
        solver: scene.solver.describe(),
        sim_time_s: scene.t_end_s,
        steps: stats.accepted_steps,
        rhs_evaluations: stats.rhs_evaluations,
        wall_s: median,
        wall_s_min: timed.wall_s_min,
        repeats: repeat.max(1),
        realtime_factor: scene.t_end_s / median,
        ns_per_rhs_evaluation: 1e9 * median / evaluations,
        newton_iterations_per_evaluation: newton as f64 / evaluations,
        history_reads_per_step: reads / stats.accepted_steps.max(1) as f64,
        history_values: sim.history_len(),
        call_costs: costs,
        wall_split_s: WallSplit {
            model: model_s,
            history: history_s,
            solver: (median - model_s - history_s).max(0.0),
        },
    };
    if json {
        say!("{}", serde_json::to_string_pretty(&b)?)?;
        return Ok(());
    }
    say!("scene = {}", b.scene)?;
    say!("mode = {}", b.mode.name())?;
    say!("solver = {}", b.solver)?;
    say!("steps = {}", b.steps)?;
    say!("rhs_evaluations = {}", b.rhs_evaluations)?;
    say!("sim_time_s = {}", b.sim_time_s)?;
    say!(
        "wall_s = {:.6} (median of {}; fastest {:.6})",
        b.wall_s,
        b.repeats,
        b.wall_s_min
    )?;
    say!("realtime_factor = {:.1}", b.realtime_factor)?;
    say!("ns_per_rhs_evaluation = {:.0}", b.ns_per_rhs_evaluation)?;
    say!(
        "newton_iterations_per_evaluation = {:.3}",
        b.newton_iterations_per_evaluation
    )?;
    say!("history_reads_per_step = {:.2}", b.history_reads_per_step)?;
    say!("history_values = {}", b.history_values)?;
    say!(
        "call_costs_ns = rhs {:.0}, history read {:.0} (each timed alone)",
        b.call_costs.rhs_ns,
        b.call_costs.history_read_ns
    )?;
    let w = &b.wall_split_s;
    say!(
        "wall_split_s = model {:.4}, history {:.4}, solver {:.4} (estimated from the call costs)",
        w.model,
        w.history,
        w.solver
    )?;
    Ok(())
}

/// The work-precision diagram of the scene, written to `dir` as `<scene>.csv`,
/// `<scene>-wall.svg` and `<scene>-evaluations.svg`, each run's error in time as
/// `<scene>-error-in-time.csv` and `.svg`, and printed as a table (or as JSON).
fn bench_work_precision(
    scene: &vibrogrind::scene::Scene,
    path: &std::path::Path,
    dir: &std::path::Path,
    repeat: u32,
    json: bool,
) -> Result<()> {
    use anyhow::Context;
    use vibrogrind::analysis::work_precision;
    use vibrogrind::report::work_precision::{Work, csv, diagram, in_time_csv, in_time_diagram};

    let name = path
        .file_stem()
        .map_or_else(|| "scene".to_string(), |s| s.to_string_lossy().into_owned());
    let wp = work_precision::measure(scene, &work_precision::settings(), repeat)?;
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let files = [
        (format!("{name}.csv"), csv(&wp)),
        (
            format!("{name}-wall.svg"),
            diagram(&wp, &name, Work::WallTime),
        ),
        (
            format!("{name}-evaluations.svg"),
            diagram(&wp, &name, Work::Evaluations),
        ),
        (format!("{name}-error-in-time.csv"), in_time_csv(&wp)),
        (
            format!("{name}-error-in-time.svg"),
            in_time_diagram(&wp, &name),
        ),
    ];
    for (file, text) in files {
        let out = dir.join(file);
        std::fs::write(&out, text).with_context(|| format!("cannot write {}", out.display()))?;
    }
    if json {
        say!("{}", serde_json::to_string_pretty(&wp)?)?;
        return Ok(());
    }
    say!(
        "reference: fixed {:e} s; |ref − ref at twice its step| = {:.1e} µm (its error about a 31st)",
        wp.reference_step_s,
        wp.reference_check_um
    )?;
    say!("method    step_s   rtol     evaluations  wall_s    realtime  error_um  at_s")?;
    for p in &wp.points {
        let rtol = p
            .rtol
            .map_or_else(|| "-".to_string(), |r| format!("{r:.0e}"));
        match &p.failed {
            Some(why) => say!("{:<9} {:<8.1e} {rtol:<8} failed: {why}", p.method, p.step_s)?,
            None => say!(
                "{:<9} {:<8.1e} {rtol:<8} {:<12} {:<9.4} {:<9.1} {:<9.1e} {:.4}",
                p.method,
                p.step_s,
                p.rhs_evaluations,
                p.wall_s,
                wp.sim_time_s / p.wall_s,
                p.error_z_rel_um,
                p.error_at_s
            )?,
        }
    }
    say!("written to {}", dir.display())?;
    Ok(())
}

/// The stability analysis' figures: a 100 × 100 conventional chart, a 20 × 20
/// vibratory chart and the twin-run validation, on the scene (both modes).
fn bench_stability(scene: &vibrogrind::scene::Scene) -> Result<()> {
    let axis = |s: &str| -> Result<ChartAxis> { s.parse().map_err(anyhow::Error::msg) };
    let conventional = scene.with_mode(Mode::Conventional);
    let vibratory = scene.with_mode(Mode::Vibratory);
    let start = Instant::now();
    let c = chart::chart(
        &conventional,
        &axis("depth_um=1:20:100")?,
        &axis("work_speed_m_per_min=1:20:100")?,
        None,
    )?;
    say!("conventional_chart_points = {}", c.points.len())?;
    say!(
        "conventional_chart_wall_s = {:.3}",
        start.elapsed().as_secs_f64()
    )?;
    let start = Instant::now();
    let v = chart::chart(
        &vibratory,
        &axis("exciter_frequency_hz=50:400:20")?,
        &axis("exciter_amplitude_um=0:30:20")?,
        None,
    )?;
    say!("vibratory_chart_points = {}", v.points.len())?;
    say!(
        "vibratory_chart_wall_s = {:.3}",
        start.elapsed().as_secs_f64()
    )?;
    let start = Instant::now();
    for s in [&conventional, &vibratory] {
        let a = stability::analyse(s, &stability::Options::default())?;
        twin::measure(
            s,
            s.mode,
            &[a.chatter_frequency_hz],
            &twin::TwinOptions::default(),
            None,
        )?;
    }
    say!(
        "twin_validation_both_modes_wall_s = {:.3}",
        start.elapsed().as_secs_f64()
    )?;
    Ok(())
}

/// What `bench --recording` measures.
#[cfg(feature = "viewer")]
#[derive(serde::Serialize)]
struct RecordingBench {
    modes: Vec<Mode>,
    sim_time_s: f64,
    /// The median wall time of the recordings, and the fastest.
    wall_s: f64,
    wall_s_min: f64,
    repeats: u32,
    recording_bytes: u64,
    /// The parts' `.glb` bytes the recording holds (each placement's, every machine).
    assets_bytes: usize,
}

/// Records the scene headless `repeat` times into a temporary file, as `run
/// --headless` does, and reports the median wall time and the file's size.
#[cfg(feature = "viewer")]
fn bench_recording(scene: &vibrogrind::scene::Scene, repeat: u32, json: bool) -> Result<()> {
    use anyhow::Context;
    use vibrogrind::session::StreamOptions;
    use vibrogrind::viz;

    let modes = if scene.compare {
        vec![Mode::Conventional, Mode::Vibratory]
    } else {
        vec![scene.mode]
    };
    let file = std::env::temp_dir().join(format!("vibrogrind-bench-{}.rrd", std::process::id()));
    let mut walls = Vec::new();
    for _ in 0..repeat {
        let start = Instant::now();
        let rec = viz::open(
            &viz::Target::Save(file.clone()),
            &viz::Shown::new(scene, &modes),
        )?;
        let opts = StreamOptions::new(modes.clone());
        vibrogrind::session::run(scene, &opts, |frames| viz::log_session(&rec, frames))?;
        drop(rec);
        walls.push(start.elapsed().as_secs_f64());
    }
    let bytes = std::fs::metadata(&file)
        .with_context(|| format!("cannot read {}", file.display()))?
        .len();
    // The file is the benchmark's own scratch copy.
    let _ = std::fs::remove_file(&file);
    walls.sort_by(f64::total_cmp);
    let assets_bytes = modes.iter().map(|_| viz::parts_bytes(scene)).sum::<usize>();
    let b = RecordingBench {
        modes,
        sim_time_s: scene.t_end_s,
        wall_s: walls[walls.len() / 2],
        wall_s_min: walls[0],
        repeats: repeat,
        recording_bytes: bytes,
        assets_bytes,
    };
    if json {
        say!("{}", serde_json::to_string_pretty(&b)?)?;
        return Ok(());
    }
    let names: Vec<&str> = b.modes.iter().map(|m| m.name()).collect();
    say!("modes = {}", names.join(", "))?;
    say!("sim_time_s = {}", b.sim_time_s)?;
    say!(
        "wall_s = {:.3} (median of {}; fastest {:.3})",
        b.wall_s,
        b.repeats,
        b.wall_s_min
    )?;
    say!("recording_bytes = {}", b.recording_bytes)?;
    say!(
        "assets_bytes = {} (the parts of every machine)",
        b.assets_bytes
    )?;
    Ok(())
}
