//! The `vibrogrind` command line: parses arguments, calls the library, prints; one
//! file per subcommand.

/// `println!` that returns the write's error instead of panicking: standard output
/// may be a closed pipe (`vibrogrind check … | head`) or a full disk.
macro_rules! say {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        writeln!(std::io::stdout(), $($arg)*).map_err(crate::cli::stdout_error)
    }};
}

/// `print!` likewise.
macro_rules! say_raw {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        write!(std::io::stdout(), $($arg)*).map_err(crate::cli::stdout_error)
    }};
}

mod bench;
mod check;
mod class;
mod converge;
mod fit;
mod frf;
mod kinematics;
mod lessons;
#[cfg(feature = "viewer")]
mod panel;
mod publish;
mod reproduce;
mod run;
mod stability;
mod summary;
mod sweep;
mod view;

use std::path::Path;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use anyhow::Result;
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use vibrogrind::scene::Scene;
use vibrogrind::session::Pace;
use vibrogrind::sim;

/// A progress bar on stderr for a library job that reports `(done, total)`: hidden
/// until the job has run for a second, then what is done, the share and the time
/// left. indicatif draws to stderr only when it is a terminal, so piped output stays
/// as it is.
struct Bar {
    bar: ProgressBar,
    /// What `done` and `total` count: simulated seconds, or the items named.
    unit: Unit,
}

/// What a job's progress counts.
#[derive(Clone, Copy)]
enum Unit {
    SimulatedSeconds,
    Items(&'static str),
}

impl Bar {
    fn new(unit: Unit) -> Self {
        let bar = ProgressBar::with_draw_target(Some(0), ProgressDrawTarget::hidden());
        bar.set_style(
            ProgressStyle::with_template(
                "[{bar:30}] {percent:>3}%  {msg}; {elapsed} so far, {eta} left",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        Self { bar, unit }
    }

    /// The callback the library reports to.
    fn progress(&self) -> sim::Progress {
        let (bar, unit) = (self.bar.clone(), self.unit);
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
            bar.set_message(match unit {
                Unit::SimulatedSeconds => format!("{done:.2} of {total} s simulated"),
                Unit::Items(what) => format!("{done:.0} of {total:.0} {what}"),
            });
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
    run: run::RunArgs,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scene in the Rerun viewer (or headless into an .rrd file).
    Run(run::RunArgs),
    /// Validate a scene and print its effective parameters (after `extends`), its
    /// events and the machine's modes.
    Check(check::CheckArgs),
    /// Run a scene headless and print its metrics.
    Summary(summary::SummaryArgs),
    /// Amplitude–frequency response of the idle spindle at the contact point (Fig. 7).
    Frf(frf::FrfArgs),
    /// Fit modes to a measured receptance (CSV or a Universal File's dataset 58) and
    /// print them as scene keys, with the fit over the data as SVG and a recording.
    Fit(fit::FitArgs),
    /// Open a saved recording (.rrd) in the native viewer, or serve it to browsers.
    View(view::ViewArgs),
    /// A class run from the browser: the web viewer and beside it a control page for
    /// the teacher (a token in its URL), which students open to watch; the run waits
    /// for the teacher's start.
    Class(class::ClassArgs),
    /// Write a folder of lessons for any static web host: an index of the recordings
    /// with their titles and first captions, the pinned web viewer and the recordings.
    Publish(publish::PublishArgs),
    /// Parameter studies: run a sweep plan (or a shard of it) into Parquet, merge the
    /// shards, map a result, or make a Slurm array job of it.
    Sweep(sweep::SweepArgs),
    /// Run the paper's cases and write a report with plots, CSV files and one .rrd.
    Reproduce(reproduce::ReproduceArgs),
    /// Run a scene at its solver settings and two refinements, and estimate the error
    /// of its settings (Richardson), before trusting a figure.
    Converge(converge::ConvergeArgs),
    /// Linear stability of the regenerative loop: gain per pass, growth rate,
    /// margin and characteristic roots, and every pass at its own depth.
    Stability(stability::StabilityArgs),
    /// Time the simulation alone, without output.
    Bench(bench::BenchArgs),
    /// List the shipped lessons and what-ifs, each with its purpose and its command.
    Lessons(lessons::LessonsArgs),
    /// One grit's path and chip at a time of the run (Fig. 5), beside the textbook.
    Kinematics(kinematics::KinematicsArgs),
}

/// Serving the viewer to browsers: with `--web`, or when no native viewer starts.
#[derive(clap::Args)]
struct WebArgs {
    /// Serve the viewer to browsers from this process instead of a native viewer: open
    /// the URL it prints, from any number of browsers. After the run it goes on
    /// serving until Ctrl-C.
    #[arg(long, conflicts_with_all = ["connect", "save", "stdout", "headless", "spawn"])]
    web: bool,
    /// The web page's port; the stream uses the next one.
    #[arg(long, default_value_t = 9090)]
    port: u16,
    /// The address to serve on. Anything but loopback lets anyone on that network watch.
    #[arg(long, default_value = "127.0.0.1")]
    bind: std::net::IpAddr,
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

pub fn main() -> Result<ExitCode> {
    let args = Args::parse();
    match args.command.unwrap_or(Command::Run(args.run)) {
        Command::Run(args) => args.run(),
        Command::Check(args) => args.run(),
        Command::Summary(args) => args.run(),
        Command::Frf(args) => args.run(),
        Command::Fit(args) => args.run(),
        Command::Converge(args) => args.run(),
        Command::Stability(args) => args.run(),
        Command::Bench(args) => args.run(),
        Command::Lessons(args) => args.run(),
        Command::Kinematics(args) => args.run(),
        Command::Reproduce(args) => args.run(),
        Command::View(args) => args.run(),
        Command::Publish(args) => args.run(),
        Command::Class(args) => args.run(),
        Command::Sweep(args) => args.run(),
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

/// A failed write to standard output, with its cause.
pub(crate) fn stdout_error(e: std::io::Error) -> anyhow::Error {
    anyhow::Error::new(e).context("cannot write to standard output")
}

/// Whether `e` is a closed pipe on the way out, which ends the program quietly with
/// the conventional status of SIGPIPE (128 + 13) instead of an error.
pub fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

/// A run ended by Ctrl-C; what was computed is saved.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
struct Interrupted(String);

/// The web options of the command line, warning when others can reach the stream.
#[cfg(feature = "web")]
fn web_options(args: &WebArgs) -> vibrogrind::viz::web::WebOptions {
    let opts = vibrogrind::viz::web::WebOptions {
        bind: args.bind,
        port: args.port,
    };
    if !opts.is_loopback() {
        eprintln!(
            "vibrogrind: warning: serving on {}: anyone who can reach this machine on that network can watch (the stream is read-only: no one else can add to it)",
            opts.bind
        );
    }
    opts
}

/// Keeps the web viewer's servers up until Ctrl-C (or SIGTERM), so that a finished
/// run or a file can still be watched and scrubbed.
#[cfg(feature = "web")]
fn serve_until_interrupted(_server: &vibrogrind::viz::web::WebServer) {
    let stop = interrupt_flag();
    while !stop.load(Ordering::Relaxed) {
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
}

/// A flag that Ctrl-C, SIGTERM and SIGHUP set. Installed once per process; a second
/// call gives the same flag.
#[cfg(feature = "viewer")]
fn interrupt_flag() -> std::sync::Arc<AtomicBool> {
    static FLAG: std::sync::OnceLock<std::sync::Arc<AtomicBool>> = std::sync::OnceLock::new();
    FLAG.get_or_init(|| {
        let flag = std::sync::Arc::new(AtomicBool::new(false));
        let set = std::sync::Arc::clone(&flag);
        // Without a handler (one is already installed) Ctrl-C keeps its default meaning.
        let _ = ctrlc::set_handler(move || set.store(true, Ordering::Relaxed));
        flag
    })
    .clone()
}

/// Writes the changes made during a live run of `scene` as a scene that replays it.
#[cfg(feature = "viewer")]
fn write_recorded_controls(
    scene: &Path,
    file: &Path,
    applied: &[vibrogrind::scene::Event],
) -> Result<()> {
    use anyhow::Context as _;
    let base = std::fs::canonicalize(scene).unwrap_or_else(|_| scene.to_path_buf());
    let text = vibrogrind::scene::recorded_scene(&base, file, applied)
        .with_context(|| format!("cannot write the recorded controls to {}", file.display()))?;
    std::fs::write(file, text).with_context(|| format!("cannot write {}", file.display()))?;
    eprintln!(
        "{} changes recorded in {} (replay: vibrogrind run {})",
        applied.len(),
        file.display(),
        file.display()
    );
    Ok(())
}

pub(super) fn load(path: &Path) -> Result<Scene> {
    Ok(sim::load(path)?)
}

/// Writes each run's sound (`sim::audio`): to `file` for one run, to
/// `<stem>-<mode>.wav` beside it for two, and says where.
fn write_audio(
    file: &Path,
    scene: &Scene,
    traces: &[(vibrogrind::scene::Mode, vibrogrind::sim::audio::ForceTrace)],
) -> Result<Vec<WrittenSound>> {
    let rate_hz = vibrogrind::sim::audio::rate_hz(scene);
    let mut written = Vec::new();
    for (mode, trace) in traces {
        let stem = file
            .file_stem()
            .map_or_else(|| "run".into(), |s| s.to_string_lossy().into_owned());
        let path = if traces.len() == 1 {
            file.to_path_buf()
        } else {
            file.with_file_name(format!("{stem}-{}.wav", mode.name()))
        };
        let sound = trace.sound(rate_hz)?;
        sound.write(&path)?;
        let (looped, repeats) = sound.looped();
        let looped_stem = path
            .file_stem()
            .map_or_else(|| stem.clone(), |s| s.to_string_lossy().into_owned());
        let looped_path = path.with_file_name(format!("{looped_stem}-each-pass-x{repeats}.wav"));
        looped.write(&looped_path)?;
        eprintln!(
            "sound of the {} run saved to {} ({:.2} s at {} Hz, real time) and {} (each pass played {repeats} times, {:.1} s); the level of each pass:",
            mode.name(),
            path.display(),
            sound.duration_s(),
            sound.rate_hz,
            looped_path.display(),
            looped.duration_s()
        );
        for p in &sound.passes {
            let lines: Vec<String> = p
                .lines
                .iter()
                .map(|l| format!("{:.1} Hz ({:.3} N)", l.frequency_hz, l.amplitude))
                .collect();
            eprintln!(
                "  pass {}: {:.1} dBFS, F_n's fluctuation {:.3} N RMS; strongest lines {}",
                p.pass,
                p.level_dbfs,
                p.fluctuation_rms_n,
                lines.join(", ")
            );
        }
        written.push(WrittenSound {
            mode: *mode,
            file: path.display().to_string(),
            looped_file: looped_path.display().to_string(),
            repeats,
            passes: sound.passes,
        });
    }
    Ok(written)
}

/// One of the two modes, as `--mode` names it where a compare run is not meant.
#[derive(Clone, Copy, clap::ValueEnum)]
enum ModeArg {
    Conventional,
    Vibratory,
}

impl From<ModeArg> for vibrogrind::scene::Mode {
    fn from(m: ModeArg) -> Self {
        match m {
            ModeArg::Conventional => Self::Conventional,
            ModeArg::Vibratory => Self::Vibratory,
        }
    }
}

/// A sound written by `--audio`, as `summary --json` reports it.
#[derive(serde::Serialize)]
struct WrittenSound {
    mode: vibrogrind::scene::Mode,
    file: String,
    looped_file: String,
    repeats: usize,
    passes: Vec<vibrogrind::sim::audio::PassLevel>,
}
