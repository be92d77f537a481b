//! The `vibrogrind` command line: parses arguments, calls the library, prints.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand, ValueEnum};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use vibrogrind::analysis::{convergence, frf, relief, report, reproduce};
use vibrogrind::model::{Axis, Model};
use vibrogrind::scene::{self, Mode, Scene};
use vibrogrind::sim::{self, Pace, RunMetrics, Sample, Simulation, StreamOptions};
use vibrogrind::viz::{self, Target, VizOptions};

/// A progress bar on stderr for a library job that reports `(done, total)`: hidden
/// until the job has run for a second, then the share done and the time left.
struct Bar {
    bar: ProgressBar,
}

impl Bar {
    fn new() -> Self {
        let bar = ProgressBar::with_draw_target(Some(0), ProgressDrawTarget::hidden());
        bar.set_style(
            ProgressStyle::with_template("[{bar:30}] {percent:>3}%  {elapsed} so far, {eta} left")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        Self { bar }
    }

    /// The callback the library reports to.
    fn progress(&self) -> sim::Progress {
        let bar = self.bar.clone();
        let start = Instant::now();
        let shown = AtomicBool::new(false);
        sim::Progress::new(move |done, total| {
            if !shown.load(Ordering::Relaxed) {
                if start.elapsed().as_secs_f64() < 1.0 {
                    return;
                }
                shown.store(true, Ordering::Relaxed);
                bar.set_draw_target(ProgressDrawTarget::stderr());
            }
            // Thousandths, as the bar counts in whole numbers.
            bar.set_length((total * 1000.0) as u64);
            bar.set_position((done * 1000.0) as u64);
        })
    }

    /// Clears the bar, if it was shown, for the lines that follow.
    fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

/// The scene `vibrogrind` runs when given no command.
const FLAGSHIP_SCENE: &str = "scenes/paper-compare.toml";

#[derive(Parser)]
#[command(
    name = "vibrogrind",
    version,
    about = "Surface grinding with and without a superimposed workpiece oscillation",
    after_help = "Without a command, runs `vibrogrind run scenes/paper-compare.toml`.",
    args_conflicts_with_subcommands = true
)]
struct Args {
    #[command(subcommand)]
    command: Option<Command>,
    /// `run`'s arguments, for a call without a command.
    #[command(flatten)]
    run: RunArgs,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scene in the Rerun viewer (or headless into an .rrd file).
    Run(RunArgs),
    /// Validate a scene and print its effective parameters (after `extends`).
    Check { scene: PathBuf },
    /// Run a scene headless and print its metrics.
    Summary {
        scene: PathBuf,
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
        /// Run both modes and add the dynamic relief β.
        #[arg(long)]
        compare: bool,
        /// Also write every sample of the run to this CSV file.
        #[arg(long, conflicts_with = "compare")]
        samples: Option<PathBuf>,
    },
    /// Amplitude–frequency response of the idle spindle at the contact point (Fig. 7).
    Frf {
        scene: PathBuf,
        #[arg(long, value_enum)]
        axis: AxisArg,
        #[arg(long, default_value_t = 1.0)]
        from: f64,
        #[arg(long, default_value_t = 500.0)]
        to: f64,
        #[arg(long, default_value_t = 1.0)]
        step: f64,
        /// Write the table to this file instead of standard output.
        #[arg(long)]
        csv: Option<PathBuf>,
    },
    /// Run the paper's cases and write a report with plots, CSV files and one .rrd.
    Reproduce {
        /// Folder for report.md, the figures, the CSV files and reproduce.rrd.
        #[arg(long, default_value = "reproduction")]
        out: PathBuf,
        /// A reduced set of cases (seconds instead of minutes).
        #[arg(long)]
        quick: bool,
        /// Folder with the shipped scenes.
        #[arg(long, default_value = "scenes")]
        scenes: PathBuf,
    },
    /// Run a scene at its solver settings and two refinements, and estimate the error
    /// of its settings (Richardson), before trusting a figure.
    Converge {
        scene: PathBuf,
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
    },
    /// Time the simulation alone, without output.
    Bench {
        scene: PathBuf,
        /// Number of timed runs; the fastest is reported.
        #[arg(long, default_value_t = 5)]
        repeat: u32,
    },
}

#[derive(clap::Args)]
struct RunArgs {
    #[arg(default_value = FLAGSHIP_SCENE)]
    scene: PathBuf,
    /// Which runs to show; default: both if the scene sets `compare = true`, else its mode.
    #[arg(long, value_enum)]
    mode: Option<ModeArg>,
    /// Simulated seconds per wall second, or `max` (live default 0.1; headless always max).
    #[arg(long, default_value = "0.1", value_parser = parse_speed)]
    speed: Pace,
    /// Factor on the deflections in the 3D view.
    #[arg(long, default_value_t = 2000.0)]
    exaggerate: f64,
    /// Spawn a viewer, or use one already listening (the default).
    #[arg(long, conflicts_with_all = ["connect", "save", "stdout", "headless"])]
    spawn: bool,
    /// Stream to a running viewer (default URL rerun+http://127.0.0.1:9876/proxy).
    #[arg(long, num_args = 0..=1, default_missing_value = "rerun+http://127.0.0.1:9876/proxy")]
    connect: Option<String>,
    /// Save the recording to this .rrd file, without a viewer.
    #[arg(long, conflicts_with_all = ["connect", "stdout"])]
    save: Option<PathBuf>,
    /// Write the recording to standard output.
    #[arg(long, conflicts_with_all = ["connect", "headless"])]
    stdout: bool,
    /// No viewer: save to recordings/<scene>.rrd as fast as possible.
    #[arg(long)]
    headless: bool,
    /// No control panel in the terminal (there is none without a terminal anyway).
    #[arg(long)]
    no_controls: bool,
    /// Write the changes made during the run as a scene that replays it exactly.
    #[arg(long, value_name = "FILE.toml")]
    record_controls: Option<PathBuf>,
}

#[derive(Clone, Copy, ValueEnum)]
enum ModeArg {
    Conventional,
    Vibratory,
    Compare,
}

fn parse_speed(s: &str) -> Result<Pace, String> {
    if s == "max" {
        return Ok(Pace::Max);
    }
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(Pace::Speed(v)),
        _ => Err(format!("`{s}` is not a positive number or `max`")),
    }
}

#[derive(Clone, Copy, ValueEnum)]
enum AxisArg {
    X,
    Z,
}

pub fn main() -> Result<ExitCode> {
    let args = Args::parse();
    match args.command.unwrap_or(Command::Run(args.run)) {
        Command::Run(args) => run(&args),
        Command::Check { scene } => check(&scene),
        Command::Summary {
            scene,
            json,
            compare,
            samples,
        } => summary(&scene, json, compare, samples.as_deref()),
        Command::Frf {
            scene,
            axis,
            from,
            to,
            step,
            csv,
        } => frequency_response(&scene, axis, from, to, step, csv.as_deref()),
        Command::Converge { scene, json } => converge(&scene, json),
        Command::Bench { scene, repeat } => bench(&scene, repeat),
        Command::Reproduce { out, quick, scenes } => reproduce(&out, quick, &scenes),
    }
    .map(|()| ExitCode::SUCCESS)
    .or_else(|e| match e.downcast_ref::<Interrupted>() {
        Some(_) => {
            eprintln!("vibrogrind: {e}");
            Ok(ExitCode::from(130))
        }
        None => Err(e),
    })
}

/// A run ended by Ctrl-C; what was computed is saved.
#[derive(Debug)]
struct Interrupted(String);

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Interrupted {}

fn run(args: &RunArgs) -> Result<()> {
    let scene = load(&args.scene)?;
    if !(args.exaggerate.is_finite() && args.exaggerate > 0.0) {
        anyhow::bail!(
            "--exaggerate must be a positive number, got {}",
            args.exaggerate
        );
    }
    let modes = match args.mode {
        Some(ModeArg::Conventional) => vec![Mode::Conventional],
        Some(ModeArg::Vibratory) => vec![Mode::Vibratory],
        Some(ModeArg::Compare) => vec![Mode::Conventional, Mode::Vibratory],
        None if scene.compare => vec![Mode::Conventional, Mode::Vibratory],
        None => vec![scene.mode],
    };
    let stem = args
        .scene
        .file_stem()
        .map_or_else(|| "run".into(), |s| s.to_string_lossy().into_owned());
    let copy = PathBuf::from("recordings").join(format!("{stem}.rrd"));
    let target = match (&args.save, &args.connect, args.stdout, args.headless) {
        (Some(file), ..) => Target::Save(file.clone()),
        (None, _, _, true) => Target::Save(copy),
        (None, _, true, _) => Target::Stdout,
        (None, Some(url), ..) => Target::Connect {
            url: url.clone(),
            copy,
        },
        (None, None, false, false) => Target::Spawn { copy },
    };
    let live = matches!(target, Target::Spawn { .. } | Target::Connect { .. });
    let recording = viz::open(&target, &modes)?;
    if let (Some(reason), Some(file)) = (&recording.fallback, &recording.file) {
        eprintln!(
            "vibrogrind: {reason}; {}; saving the run to {} instead",
            viz::VIEWER_HINT,
            file.display()
        );
    }
    let pace = if live && recording.fallback.is_none() {
        args.speed
    } else {
        Pace::Max
    };
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = Arc::clone(&stop);
        // A second handler cannot be installed (tests run several in one process);
        // Ctrl-C then keeps its default meaning.
        let _ = ctrlc::set_handler(move || stop.store(true, Ordering::Relaxed));
    }
    use std::io::IsTerminal;
    let panel =
        !args.no_controls && std::io::stdin().is_terminal() && std::io::stdout().is_terminal();
    let (command_tx, command_rx) = crossbeam_channel::unbounded();
    let (status_tx, status_rx) = crossbeam_channel::bounded(1);
    let bar = Bar::new();
    let opts = StreamOptions {
        modes,
        pace,
        stop,
        progress: (!panel && (!live || recording.fallback.is_some())).then(|| bar.progress()),
        commands: panel.then_some((command_rx, status_tx)),
    };
    let viz_opts = VizOptions {
        exaggerate: args.exaggerate,
        ..VizOptions::default()
    };
    let exaggerate = args.exaggerate;
    let panel_thread = panel.then(|| {
        std::thread::spawn(move || crate::panel::run(&command_tx, &status_rx, exaggerate))
    });
    let streamed = viz::record(&recording.stream, &scene, &opts, &viz_opts);
    bar.finish();
    // The panel ends when the stream's status channel closes.
    drop(opts);
    if let Some(handle) = panel_thread {
        match handle.join() {
            Ok(Err(e)) => eprintln!("vibrogrind: the control panel stopped: {e}"),
            Ok(Ok(())) => {}
            Err(panic) => std::panic::resume_unwind(panic),
        }
    }
    let streamed = streamed?;
    if let Some(file) = &args.record_controls {
        let base = std::fs::canonicalize(&args.scene).unwrap_or_else(|_| args.scene.clone());
        let text = scene::recorded_scene(&base, &streamed.applied)
            .with_context(|| format!("cannot write the recorded controls to {}", file.display()))?;
        std::fs::write(file, text).with_context(|| format!("cannot write {}", file.display()))?;
        eprintln!(
            "{} changes recorded in {} (replay: vibrogrind run {})",
            streamed.applied.len(),
            file.display(),
            file.display()
        );
    }
    drop(recording.stream);
    for m in &streamed.metrics {
        eprintln!(
            "{}: mean F_n {:.3} N, removed {:.3} of {:.3} um, {} steps in {:.2} s",
            m.mode, m.mean_fn_n, m.actual_depth_um, m.set_depth_um, m.steps, m.wall_s
        );
    }
    if let [c, v] = streamed.metrics.as_slice() {
        eprintln!("dynamic relief beta = {:.5}", v.mean_fn_n / c.mean_fn_n);
    }
    eprintln!(
        "queue peak {} of {} frames",
        streamed.queue_peak,
        viz::QUEUE_FRAMES
    );
    let saved = recording.file.as_ref().map_or_else(String::new, |f| {
        format!("; recording saved to {}", f.display())
    });
    match streamed.interrupted_at_s {
        Some(t) if streamed.quit => {
            eprintln!("quit at t = {t:.4} s{saved}");
            Ok(())
        }
        Some(t) => Err(Interrupted(format!("interrupted at t = {t:.4} s{saved}")).into()),
        None => {
            if !saved.is_empty() {
                eprintln!("{}", saved.trim_start_matches("; "));
            }
            Ok(())
        }
    }
}

fn load(path: &Path) -> Result<Scene> {
    Ok(sim::load(path)?)
}

fn check(path: &Path) -> Result<()> {
    let scene = load(path)?;
    let model = Model::new(&scene, scene.mode);
    let freqs: Vec<String> = model
        .structure
        .natural_frequencies_hz()
        .iter()
        .map(|f| format!("{f:.1}"))
        .collect();
    println!("# {} is valid. Effective parameters:", path.display());
    print!("{}", scene.to_toml());
    println!();
    println!("# Derived");
    println!("# workpiece delay tau_p = {:.6} s", model.workpiece_delay_s);
    println!("# wheel delay tau_s = {:.6} s", model.wheel_delay_s);
    println!("# wheel speed omega0 = {:.2} rad/s", model.omega0_rad_per_s);
    println!("# unbalance force A1 = {:.4} N", model.unbalance_n);
    println!(
        "# exciter force A2 = {:.4} N ({} mode)",
        model.exciter_n,
        scene.mode.name()
    );
    println!("# undamped natural frequencies (Hz): {}", freqs.join(", "));
    Ok(())
}

fn summary(path: &Path, json: bool, compare: bool, samples: Option<&Path>) -> Result<()> {
    let scene = load(path)?;
    if compare {
        let c = relief::compare(&scene)?;
        if json {
            let own = match scene.mode {
                Mode::Conventional => &c.conventional,
                Mode::Vibratory => &c.vibratory,
            };
            let mut object = serde_json::to_value(own)?;
            if let Some(map) = object.as_object_mut() {
                map.insert(
                    "conventional".into(),
                    serde_json::to_value(&c.conventional)?,
                );
                map.insert("vibratory".into(), serde_json::to_value(&c.vibratory)?);
                map.insert("beta".into(), serde_json::to_value(c.beta)?);
                map.insert(
                    "beta_per_pass".into(),
                    serde_json::to_value(&c.beta_per_pass)?,
                );
            }
            println!("{}", serde_json::to_string_pretty(&object)?);
        } else {
            print_metrics(&c.conventional);
            println!();
            print_metrics(&c.vibratory);
            println!();
            println!(
                "dynamic relief beta = {:.6} (mean F_n vibratory / conventional)",
                c.beta
            );
            let per_pass: Vec<String> = c.beta_per_pass.iter().map(|b| format!("{b:.4}")).collect();
            println!("beta per pass: {}", per_pass.join(", "));
        }
        return Ok(());
    }
    let metrics = match samples {
        None => sim::run(&scene, scene.mode, usize::MAX, |_| {})?,
        Some(file) => {
            let context = || format!("cannot write {}", file.display());
            let mut out =
                std::io::BufWriter::new(std::fs::File::create(file).with_context(context)?);
            writeln!(out, "{}", SAMPLE_COLUMNS.join(",")).with_context(context)?;
            let mut failure = None;
            let metrics = sim::run(&scene, scene.mode, 1, |s| {
                if failure.is_none() {
                    failure = write_sample(&mut out, s).err();
                }
            })?;
            if let Some(e) = failure {
                return Err(e).with_context(context);
            }
            out.flush().with_context(context)?;
            metrics
        }
    };
    if json {
        println!("{}", serde_json::to_string_pretty(&metrics)?);
    } else {
        print_metrics(&metrics);
    }
    Ok(())
}

const SAMPLE_COLUMNS: [&str; 26] = [
    "t_s",
    "pass",
    "x1_m",
    "x2_m",
    "z2_m",
    "a2y_rad",
    "x4_m",
    "z4_m",
    "a4z_rad",
    "a4x_rad",
    "x3_m",
    "z3_m",
    "x_rel_m",
    "z_rel_m",
    "f_n_n",
    "f_t_n",
    "f_w1x_n",
    "f_w1z_n",
    "f_w2_n",
    "f_gx_n",
    "f_gz_n",
    "depth_m",
    "set_depth_m",
    "v_w_m_per_s",
    "surface_m",
    "wheel_wear_m",
];

fn write_sample(out: &mut impl Write, s: &Sample) -> std::io::Result<()> {
    write!(out, "{},{}", s.t_s, s.pass)?;
    for v in s.q.iter().chain(&[
        s.x3_m,
        s.z3_m,
        s.x_rel_m,
        s.z_rel_m,
        s.f_n_n,
        s.f_t_n,
        s.f_w1x_n,
        s.f_w1z_n,
        s.f_w2_n,
        s.f_gx_n,
        s.f_gz_n,
        s.depth_m,
        s.set_depth_m,
        s.v_w_m_per_s,
        s.surface_m,
        s.wheel_wear_m,
    ]) {
        write!(out, ",{v:e}")?;
    }
    writeln!(out)
}

fn print_metrics(m: &RunMetrics) {
    println!(
        "{} run: {:.3} s simulated in {} steps, {:.3} s wall",
        m.mode, m.sim_time_s, m.steps, m.wall_s
    );
    println!("pass  set_um  actual_um  rms_z_rel_um  p2p_z_rel_um  mean_fn_n  mean_ft_n");
    for p in &m.passes {
        println!(
            "{:>4}  {:>6.3}  {:>9.4}  {:>12.5}  {:>12.5}  {:>9.3}  {:>9.3}",
            p.pass,
            p.set_depth_um,
            p.actual_depth_um,
            p.rms_z_rel_um,
            p.p2p_z_rel_um,
            p.mean_fn_n,
            p.mean_ft_n
        );
    }
    println!(
        "mean F_n = {:.3} N, mean F_t = {:.3} N; depth set {:.3} um, removed {:.4} um; material removed {:.4} mm3",
        m.mean_fn_n, m.mean_ft_n, m.set_depth_um, m.actual_depth_um, m.material_removed_mm3
    );
    match m.g_ratio {
        Some(g) => println!("wheel wear {:.3e} mm3, G-ratio {g:.2}", m.wheel_wear_mm3),
        None => println!("wheel wear 0 mm3 (no G-ratio)"),
    }
}

fn frequency_response(
    path: &Path,
    axis: AxisArg,
    from: f64,
    to: f64,
    step: f64,
    csv: Option<&Path>,
) -> Result<()> {
    let scene = load(path)?;
    let axis = match axis {
        AxisArg::X => Axis::X,
        AxisArg::Z => Axis::Z,
    };
    let freqs = frf::frequency_grid(from, to, step)?;
    let threads = std::thread::available_parallelism().map_or(1, std::num::NonZero::get);
    let result = frf::frequency_response(&scene, axis, &freqs, threads)
        .with_context(|| format!("frequency response of {}", path.display()))?;
    let mut table = String::from("freq_hz,amp_sweep_m_per_n,amp_modal_m_per_n\n");
    for p in &result.points {
        table.push_str(&format!(
            "{},{:.9e},{:.9e}\n",
            p.freq_hz, p.amp_sweep_m_per_n, p.amp_modal_m_per_n
        ));
    }
    let peaks = format!(
        "# peak_sweep_hz = {:.3}\n# peak_modal_hz = {:.3}\n",
        result.peak_sweep_hz, result.peak_modal_hz
    );
    match csv {
        Some(file) => {
            std::fs::write(file, &table)
                .with_context(|| format!("cannot write {}", file.display()))?;
            print!("{peaks}");
        }
        None => {
            let mut out = std::io::stdout().lock();
            out.write_all(table.as_bytes())?;
            out.write_all(peaks.as_bytes())?;
        }
    }
    Ok(())
}

fn reproduce(out: &Path, quick: bool, scenes: &Path) -> Result<()> {
    let bar = Bar::new();
    let opts = reproduce::Options {
        quick,
        threads: std::thread::available_parallelism().map_or(1, std::num::NonZero::get),
        progress: Some(bar.progress()),
    };
    let rep = reproduce::reproduce(scenes, &opts);
    bar.finish();
    let rep = rep?;
    report::write_report(&rep, out)
        .with_context(|| format!("cannot write the report into {}", out.display()))?;
    let rrd = out.join("reproduce.rrd");
    viz::save_reproduction(&rep, &rrd)?;
    for c in &rep.claims {
        println!("{:<22} {} — model: {}", c.verdict.text(), c.claim, c.model);
    }
    for (case, t) in &rep.timings {
        println!("{t:>8.2} s  {case}");
    }
    println!(
        "{:>8.2} s  in all; report in {}",
        rep.wall_s,
        out.join("report.md").display()
    );
    Ok(())
}

fn converge(path: &Path, json: bool) -> Result<()> {
    let scene = load(path)?;
    let c = convergence::study(&scene)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&c)?);
        return Ok(());
    }
    println!("# {} ({} run, {} steps)", path.display(), c.mode, c.method);
    println!("level  step_s     rtol      steps   rhs_evaluations  breaking_points  wall_s");
    for (i, l) in c.levels.iter().enumerate() {
        let rtol = l.rtol.map_or("-".to_string(), |r| format!("{r:.0e}"));
        println!(
            "{i:<6} {:<10.3e} {rtol:<9} {:<7} {:<16} {:<16} {:.3}",
            l.step_s, l.steps, l.rhs_evaluations, l.breaking_points, l.wall_s
        );
    }
    println!();
    println!(
        "quantity        |0-1|       |1-2|       ratio   at_s      ratio at pass starts  error of level 0"
    );
    for q in &c.quantities {
        let error = q
            .error_estimate
            .map_or("not converging".to_string(), |e| format!("{e:.2e}"));
        let local = q
            .lowest_ratio_at_pass_starts
            .map_or("-".to_string(), |r| format!("{r:.1}"));
        println!(
            "{:<15} {:<11.3e} {:<11.3e} {:<7.1} {:<9.4} {local:<21} {error}",
            q.quantity, q.difference_1, q.difference_2, q.ratio, q.at_s
        );
    }
    println!();
    if c.converging {
        println!("converging: the error of the scene's settings is estimated above");
    } else {
        println!("NOT converging: refine the step or tolerances before trusting these figures");
    }
    Ok(())
}

fn bench(path: &Path, repeat: u32) -> Result<()> {
    let scene = load(path)?;
    let mut best = f64::INFINITY;
    let mut steps = 0;
    let mut history = 0;
    for _ in 0..repeat.max(1) {
        let start = Instant::now();
        let mut sim = Simulation::new(&scene, scene.mode)?;
        while !sim.done() {
            sim.advance()?;
        }
        best = best.min(start.elapsed().as_secs_f64());
        steps = sim.stats().accepted_steps;
        history = sim.history_len();
    }
    println!("scene = {}", path.display());
    println!("mode = {}", scene.mode.name());
    println!("steps = {steps}");
    println!("sim_time_s = {}", scene.t_end_s);
    println!("wall_s = {best:.6}");
    println!("realtime_factor = {:.1}", scene.t_end_s / best);
    println!("history_values = {history}");
    Ok(())
}
