//! `vibrogrind run`: a scene in the viewer or into an .rrd file, with the control panel.

use std::path::PathBuf;

use anyhow::Result;
use clap::ValueEnum;

use vibrogrind::session::{Exaggeration, Pace};

use super::{FLAGSHIP_SCENE, WebArgs, parse_speed};

#[derive(clap::Args)]
pub(super) struct RunArgs {
    #[arg(default_value = FLAGSHIP_SCENE)]
    pub(super) scene: PathBuf,
    /// Which runs to show; default: both if the scene sets `compare = true`, else its mode.
    #[arg(long, value_enum)]
    mode: Option<ModeArg>,
    /// Simulated seconds per wall second, or `max` (live default 0.1; headless always max).
    #[arg(long, default_value = "0.1", value_parser = parse_speed)]
    speed: Pace,
    /// Factor on the machine's deflections in the 3D views.
    #[arg(long, default_value_t = Exaggeration::default().deflections)]
    exaggerate: f64,
    /// Factor on the motion the exciter imposes on the oscillating table (1: true to
    /// scale against the feed).
    #[arg(long, default_value_t = Exaggeration::default().imposed_motion)]
    exaggerate_motion: f64,
    /// Factor on the heights of the ground surface's relief and the wheel's waviness.
    #[arg(long, default_value_t = Exaggeration::default().relief)]
    exaggerate_relief: f64,
    /// The tab the main area opens on: the machine in 3D, the contact close-up, the
    /// ground surface from above, one grit's path and chip, or the spectra of the
    /// relative motion (each pass's, with the wheel's, the exciter's and the predicted
    /// chatter frequency marked). Default: the scene's `view`, else the machine.
    #[arg(long, value_enum)]
    view: Option<ViewArg>,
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
    /// No viewer: save to a new recordings/<scene>-<n>.rrd as fast as possible.
    #[arg(long)]
    headless: bool,
    /// No control panel in the terminal (there is none without a terminal anyway).
    #[arg(long)]
    no_controls: bool,
    /// Write the changes made during the run as a scene that replays it exactly.
    #[arg(long, value_name = "FILE.toml")]
    record_controls: Option<PathBuf>,
    /// Write the normal force's fluctuation as a WAV that plays in real time
    /// (`FILE-conventional.wav` and `FILE-vibratory.wav` when both run).
    #[arg(long, value_name = "FILE.wav")]
    audio: Option<PathBuf>,
    #[command(flatten)]
    web: WebArgs,
}

#[derive(Clone, Copy, ValueEnum)]
enum ModeArg {
    Conventional,
    Vibratory,
    Compare,
}

#[derive(Clone, Copy, ValueEnum)]
enum ViewArg {
    Machine,
    Contact,
    Surface,
    Grit,
    Spectrum,
}

impl RunArgs {
    pub(super) fn run(&self) -> Result<()> {
        #[cfg(feature = "viewer")]
        {
            live::run(self)
        }
        #[cfg(not(feature = "viewer"))]
        {
            anyhow::bail!(
                "this vibrogrind was built without the `viewer` feature, which `run` needs; build it with the default features (cargo build --release)"
            )
        }
    }
}

/// The run itself, with the viewer.
#[cfg(feature = "viewer")]
mod live {
    use std::path::Path;

    use anyhow::{Context, Result};

    use vibrogrind::scene::{Mode, View};
    use vibrogrind::session;
    use vibrogrind::session::{Exaggeration, Pace, StreamOptions};
    use vibrogrind::sim::audio::ForceTrace;
    use vibrogrind::viz::{self, Shown, Target};

    use super::{ModeArg, RunArgs, ViewArg};
    use crate::cli::{Bar, Interrupted, Unit, load};

    pub(super) fn run(args: &RunArgs) -> Result<()> {
        let scene = load(&args.scene)?;
        let exaggeration = exaggeration(args)?;
        let modes = match args.mode {
            Some(ModeArg::Conventional) => vec![Mode::Conventional],
            Some(ModeArg::Vibratory) => vec![Mode::Vibratory],
            Some(ModeArg::Compare) => vec![Mode::Conventional, Mode::Vibratory],
            None if scene.compare => vec![Mode::Conventional, Mode::Vibratory],
            None => vec![scene.mode],
        };
        let target = target(args)?;
        let first = match args.view {
            None => scene.view,
            Some(ViewArg::Machine) => View::Machine,
            Some(ViewArg::Contact) => View::Contact,
            Some(ViewArg::Surface) => View::Surface,
            Some(ViewArg::Grit) => View::Grit,
            Some(ViewArg::Spectrum) => View::Spectrum,
        };
        let recording = viz::open(
            &target,
            &Shown {
                first,
                exaggeration,
                ..Shown::new(&scene, &modes)
            },
        )?;
        // A viewer is watching: the native one, or browsers.
        let watched = match target {
            Target::Save(_) | Target::Stdout => false,
            _ => recording.fallback.is_none() || served(&recording).is_some(),
        };
        announce(&recording);
        let pace = if watched { args.speed } else { Pace::Max };
        let (streamed, traces) = stream(args, &scene, modes, pace, watched, &recording);
        // A failed recording does not lose the run: the simulation went on to its end.
        let (streamed, sink_error) = match streamed {
            Ok(streamed) => (streamed, None),
            Err(session::SessionError::Consumer(failed)) => (*failed.streamed, Some(failed.error)),
            Err(e) => {
                // The recording up to the failure is finished when the stream closes.
                drop(recording.stream);
                let e = anyhow::Error::new(e);
                return Err(match &recording.file {
                    Some(f) => {
                        anyhow::anyhow!(
                            "{e:#}; the recording up to there is saved in {}",
                            f.display()
                        )
                    }
                    None => e,
                });
            }
        };
        if let Some(file) = &args.record_controls {
            crate::cli::write_recorded_controls(&args.scene, file, &streamed.applied)?;
        }
        let viewer_dropped = recording.viewer_dropped();
        // The file's footer is written here; the web viewer's servers stay up.
        drop(recording.stream);
        // One line about the viewer: a lost connection says how much it missed.
        if viewer_dropped > 0 && sink_error.is_none() {
            eprintln!(
                "vibrogrind: the viewer fell behind or went away; {viewer_dropped} messages did not reach it (the file copy has them all)"
            );
        }
        let sink_failure = sink_error
            .and_then(|e| sink_failure(&target, recording.file.as_deref(), &e, viewer_dropped));
        print_results(&streamed);
        if let Some(failure) = sink_failure {
            return Err(failure);
        }
        let saved = recording.file.as_ref().map_or_else(String::new, |f| {
            format!("; recording saved to {}", f.display())
        });
        // The sound last: a file that cannot be written loses nothing else.
        if let Some(file) = &args.audio {
            crate::cli::write_audio(file, &scene, &traces)
                .map_err(|e| anyhow::anyhow!("{e:#}{saved}"))?;
        }
        match streamed.interrupted_at_s {
            Some(t) if streamed.quit => eprintln!("quit at t = {t:.4} s{saved}"),
            // Ctrl-C or a signal stops the serving too.
            Some(t) => {
                return Err(Interrupted(format!("interrupted at t = {t:.4} s{saved}")).into());
            }
            None if !saved.is_empty() => eprintln!("{}", saved.trim_start_matches("; ")),
            None => {}
        }
        #[cfg(feature = "web")]
        if let Some(server) = &recording.web {
            eprintln!(
                "vibrogrind: the run has ended; still serving {} for scrubbing until Ctrl-C",
                server.url()
            );
            crate::cli::serve_until_interrupted(server);
        }
        Ok(())
    }

    /// The 3D views' factors, each refused unless positive.
    fn exaggeration(args: &RunArgs) -> Result<Exaggeration> {
        for (flag, factor) in [
            ("--exaggerate", args.exaggerate),
            ("--exaggerate-motion", args.exaggerate_motion),
            ("--exaggerate-relief", args.exaggerate_relief),
        ] {
            if !(factor.is_finite() && factor > 0.0) {
                anyhow::bail!("{flag} must be a positive number, got {factor}");
            }
        }
        Ok(Exaggeration {
            deflections: args.exaggerate,
            imposed_motion: args.exaggerate_motion,
            relief: args.exaggerate_relief,
        })
    }

    /// Where the recording goes. A run without --save keeps its copy in a file of its
    /// own, never over an earlier run's (recordings/<scene>-latest.rrd links to the
    /// newest).
    fn target(args: &RunArgs) -> Result<Target> {
        let stem = args
            .scene
            .file_stem()
            .map_or_else(|| "run".into(), |s| s.to_string_lossy().into_owned());
        let copy = || {
            let dir = Path::new("recordings");
            viz::next_recording(dir, &stem)
                .with_context(|| format!("cannot create a recording in {}", dir.display()))
        };
        #[cfg(not(feature = "web"))]
        if args.web.web {
            anyhow::bail!(
                "this vibrogrind was built without the `web` feature, which `--web` needs; build it with the default features"
            );
        }
        Ok(
            match (&args.save, &args.connect, args.stdout, args.headless) {
                (Some(file), ..) => Target::Save(file.clone()),
                (None, _, _, true) => Target::Save(copy()?),
                (None, _, true, _) => Target::Stdout,
                (None, Some(url), ..) => Target::Connect {
                    url: url.clone(),
                    copy: copy()?,
                },
                #[cfg(feature = "web")]
                (None, None, false, false) if args.web.web => Target::Web {
                    web: crate::cli::web_options(&args.web),
                    copy: copy()?,
                },
                (None, None, false, false) => Target::Spawn {
                    copy: copy()?,
                    #[cfg(feature = "web")]
                    web: crate::cli::web_options(&args.web),
                },
            },
        )
    }

    /// Says where to watch, and what was done instead of a viewer that could not be
    /// reached.
    fn announce(recording: &viz::Recording) {
        match (served(recording), &recording.fallback, &recording.file) {
            (Some(url), None, Some(file)) => eprintln!(
                "vibrogrind: watch at {url} (any number of browsers; after the run it goes on serving until Ctrl-C); copy in {}",
                file.display()
            ),
            (Some(url), Some(reason), Some(file)) => eprintln!(
                "vibrogrind: {reason}; watch in a browser at {url} (served until Ctrl-C after the run), or `pip install rerun-sdk==0.36.3` for the native viewer; copy in {}",
                file.display()
            ),
            (None, Some(reason), Some(file)) => eprintln!(
                "vibrogrind: {reason}; {}; saving the run to {} instead",
                viz::VIEWER_HINT,
                file.display()
            ),
            _ => {}
        }
    }

    /// What a session gave: the run, or why the recording failed (with the run).
    type Streamed = Result<session::Streamed, session::SessionError<viz::VizError>>;

    /// The session: the simulation thread, the logger, and the control panel where
    /// there is a terminal; with the force traces for `--audio`.
    fn stream(
        args: &RunArgs,
        scene: &vibrogrind::scene::Scene,
        modes: Vec<Mode>,
        pace: Pace,
        watched: bool,
        recording: &viz::Recording,
    ) -> (Streamed, Vec<(Mode, ForceTrace)>) {
        use std::io::IsTerminal;
        let panel =
            !args.no_controls && std::io::stdin().is_terminal() && std::io::stdout().is_terminal();
        let (command_tx, command_rx) = crossbeam_channel::unbounded();
        let (status_tx, status_rx) = crossbeam_channel::bounded(1);
        let bar = Bar::new(Unit::SimulatedSeconds);
        let opts = StreamOptions {
            pace,
            stop: crate::cli::interrupt_flag(),
            progress: (!panel && !watched).then(|| bar.progress()),
            commands: panel.then_some((command_rx, status_tx)),
            ..StreamOptions::new(modes)
        };
        let exaggeration = recording.shown.exaggeration;
        let panel_thread = panel.then(|| {
            std::thread::spawn(move || {
                crate::cli::panel::run(&command_tx, &status_rx, exaggeration)
            })
        });
        let mut traces = Vec::new();
        let streamed = session::run(scene, &opts, |frames| {
            if args.audio.is_none() {
                return viz::log_session(recording, frames);
            }
            let (logged, kept) =
                session::with_force_traces(frames, |frames| viz::log_session(recording, frames));
            traces = kept;
            logged
        });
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
        (streamed, traces)
    }

    /// Each run's figures in a line, and β of a comparison.
    fn print_results(streamed: &session::Streamed) {
        for m in &streamed.metrics {
            eprintln!(
                "{}: mean F_n {:.3} N, removed {:.3} of {:.3} um, {} steps in {:.2} s",
                m.mode, m.mean_fn_n, m.actual_depth_um, m.set_depth_um, m.steps, m.wall_s
            );
        }
        if let [c, v] = streamed.metrics.as_slice() {
            eprintln!("dynamic relief beta = {:.5}", v.beta_against(c));
        }
        eprintln!(
            "queue peak {} of {} frames",
            streamed.queue_peak,
            session::QUEUE_FRAMES
        );
    }

    /// The URL of the web viewer, if the recording is served to browsers.
    fn served(recording: &viz::Recording) -> Option<String> {
        #[cfg(feature = "web")]
        {
            recording.web.as_ref().map(|w| w.url().to_string())
        }
        #[cfg(not(feature = "web"))]
        {
            let _ = recording;
            None
        }
    }

    /// What a failed recording means. Writing the file failed (a full disk, a removed
    /// folder): an error that names the file and the cause, with the part written kept as
    /// `FILE.partial`. Only the viewer's connection failed, while the file copy is
    /// written: one warning, and the run ends as usual.
    fn sink_failure(
        target: &Target,
        file: Option<&std::path::Path>,
        error: &viz::VizError,
        viewer_dropped: u64,
    ) -> Option<anyhow::Error> {
        let viewer = !matches!(target, Target::Save(_) | Target::Stdout);
        let Some(file) = file else {
            return Some(anyhow::anyhow!("the recording failed: {error}"));
        };
        let why: Vec<String> =
            std::iter::successors(Some(error as &dyn std::error::Error), |e| e.source())
                .map(ToString::to_string)
                .collect();
        match viz::file_problem(file) {
            None if viewer => {
                let missed = if viewer_dropped > 0 {
                    format!(", which missed {viewer_dropped} messages")
                } else {
                    String::new()
                };
                eprintln!(
                    "vibrogrind: lost the viewer ({}){missed}; the run went on and its copy is in {}",
                    why.join(": "),
                    file.display()
                );
                None
            }
            problem => {
                let cause = problem.map_or_else(|| error.to_string(), |p| p.to_string());
                let partial = file.with_extension("rrd.partial");
                let kept = match std::fs::rename(file, &partial) {
                    Ok(()) => format!("; the part written is kept as {}", partial.display()),
                    Err(_) => String::new(),
                };
                Some(anyhow::anyhow!(
                    "cannot write {}: {cause}{kept}",
                    file.display()
                ))
            }
        }
    }
}
