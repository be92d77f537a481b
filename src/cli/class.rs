//! `vibrogrind class SCENE`: a class run from the browser. Serves the web viewer and,
//! beside it, a control page (`viz::class`); prints the teacher's URL (with its
//! token) and the students' before anything else, waits for the teacher's start,
//! then runs the scene with the page's changes as the terminal's keys would make
//! them, and goes on serving until Ctrl-C.

use std::path::PathBuf;
#[cfg(feature = "web")]
use std::sync::atomic::Ordering;
#[cfg(feature = "web")]
use std::time::Duration;

#[cfg(feature = "web")]
use anyhow::Context;
use anyhow::Result;

#[cfg(feature = "web")]
use super::WebArgs;
use super::parse_speed;
use vibrogrind::session::Pace;

#[derive(clap::Args)]
pub(super) struct ClassArgs {
    /// The lesson or scene to run.
    #[arg(default_value = "scenes/paper-compare.toml")]
    scene: PathBuf,
    /// Simulated seconds per wall second, or `max`.
    #[arg(long, default_value = "0.1", value_parser = parse_speed)]
    speed: Pace,
    /// Write the changes made in class as a scene that replays the run exactly.
    #[arg(long, value_name = "FILE.toml")]
    record_controls: Option<PathBuf>,
    /// The viewer's port; the stream uses the next one and the class page the one
    /// after.
    #[arg(long, default_value_t = 9090)]
    port: u16,
    /// The address to serve on: 0.0.0.0 for a class on the room's network.
    #[arg(long, default_value = "127.0.0.1")]
    bind: std::net::IpAddr,
}

impl ClassArgs {
    pub(super) fn run(&self) -> Result<()> {
        #[cfg(feature = "web")]
        {
            class(self)
        }
        #[cfg(not(feature = "web"))]
        {
            anyhow::bail!(
                "this vibrogrind was built without the `web` feature, which `class` needs; build it with the default features"
            )
        }
    }
}

/// A token nobody guesses: two of the standard library's randomly keyed hashes (its
/// keys come from the operating system's random source).
#[cfg(feature = "web")]
fn token() -> String {
    use std::hash::BuildHasher;
    let a = std::collections::hash_map::RandomState::new().hash_one(std::time::SystemTime::now());
    let b = std::collections::hash_map::RandomState::new().hash_one(std::process::id());
    format!("{a:016x}{b:016x}")
}

#[cfg(feature = "web")]
fn class(args: &ClassArgs) -> Result<()> {
    use vibrogrind::scene::{CONTROLS, ControlState, Mode};
    use vibrogrind::session::{self, StreamOptions};
    use vibrogrind::viz::class::{ClassOptions, ClassServer};
    use vibrogrind::viz::{self, Shown, Target};

    let scene = super::load(&args.scene)?;
    let modes = if scene.compare {
        vec![Mode::Conventional, Mode::Vibratory]
    } else {
        vec![scene.mode]
    };
    let web = super::web_options(&WebArgs {
        web: true,
        port: args.port,
        bind: args.bind,
    });
    let class_port = web.port.checked_add(2).context(
        "--port leaves no port for the class page (it uses the port after the stream's)",
    )?;
    let stem = args
        .scene
        .file_stem()
        .map_or_else(|| "class".into(), |s| s.to_string_lossy().into_owned());
    let copy = viz::next_recording(std::path::Path::new("recordings"), &stem)
        .context("cannot create a recording in recordings")?;
    let recording = viz::open(
        &Target::Web {
            web,
            copy: copy.clone(),
        },
        &Shown::new(&scene, &modes),
    )?;
    let viewer_url = recording
        .web
        .as_ref()
        .map(|w| w.url().to_string())
        .context("the web viewer did not start")?;
    let state = ControlState::of(&scene, modes[0]);
    let class = ClassServer::start(ClassOptions {
        bind: web.bind,
        port: class_port,
        host: viz::web::host(web.bind),
        token: token(),
        scene: stem.clone(),
        viewer_url: viewer_url.clone(),
        captions: scene.captions.clone(),
        initial: CONTROLS.iter().map(|r| (r.get)(&state)).collect(),
    })?;
    eprintln!("vibrogrind class: {}", args.scene.display());
    eprintln!(
        "  teacher (keep this link to yourself): {}",
        class.teacher_url
    );
    eprintln!(
        "  students open:                        {}",
        class.student_url
    );
    eprintln!("  the viewer alone:                     {viewer_url}");
    eprintln!("  the run waits for the teacher's start; Ctrl-C ends the class");
    let stop = super::interrupt_flag();
    if !wait_for_start(&class, &stop)? {
        eprintln!("vibrogrind class: ended before the start");
        return Ok(());
    }
    class.started();
    eprintln!("  class: the run starts");
    let (command_tx, command_rx) = crossbeam_channel::unbounded();
    let (status_tx, status_rx) = crossbeam_channel::bounded(1);
    let opts = StreamOptions {
        pace: args.speed,
        stop: stop.clone(),
        commands: Some((command_rx, status_tx)),
        ..StreamOptions::new(modes)
    };
    let streamed = std::thread::scope(|s| {
        s.spawn(|| forward(&class, &status_rx, &command_tx));
        let streamed = session::run(&scene, &opts, |frames| viz::log_session(&recording, frames));
        drop(opts);
        streamed
    });
    class.ended();
    let streamed = streamed.map_err(|e| {
        anyhow::anyhow!("{e:#}; the recording up to there is in {}", copy.display())
    })?;
    if let Some(file) = &args.record_controls {
        super::write_recorded_controls(&args.scene, file, &streamed.applied)?;
    }
    // The file's footer is written here; the servers stay up for scrubbing.
    drop(recording.stream);
    eprintln!(
        "vibrogrind class: the run has ended (copy in {}); still serving {} until Ctrl-C",
        copy.display(),
        class.student_url
    );
    while !stop.load(Ordering::Relaxed) {
        say(&class);
        std::thread::sleep(Duration::from_millis(100));
    }
    Ok(())
}

/// What the page answered, in the terminal too.
#[cfg(feature = "web")]
fn say(class: &vibrogrind::viz::class::ClassServer) {
    for said in class.said().try_iter() {
        eprintln!("  class: {said}");
    }
}

/// Waits for the teacher's start; `false` if the class was ended first.
#[cfg(feature = "web")]
fn wait_for_start(
    class: &vibrogrind::viz::class::ClassServer,
    stop: &std::sync::atomic::AtomicBool,
) -> Result<bool> {
    use vibrogrind::viz::class::Request;
    loop {
        if stop.load(Ordering::Relaxed) {
            return Ok(false);
        }
        say(class);
        match class.requests().recv_timeout(Duration::from_millis(100)) {
            Ok(Request::Start) => return Ok(true),
            Ok(Request::Command(_)) | Err(crossbeam_channel::RecvTimeoutError::Timeout) => {}
            Err(crossbeam_channel::RecvTimeoutError::Disconnected) => {
                anyhow::bail!("the class page stopped")
            }
        }
    }
}

/// The page's requests become the run's commands and the run's status goes to the
/// page, until the run ends (its status channel closes); a change the run did not
/// apply is said in the terminal.
#[cfg(feature = "web")]
fn forward(
    class: &vibrogrind::viz::class::ClassServer,
    status: &crossbeam_channel::Receiver<vibrogrind::session::Status>,
    commands: &crossbeam_channel::Sender<vibrogrind::session::Command>,
) {
    use vibrogrind::viz::class::Request;
    let mut refused: Option<String> = None;
    loop {
        match status.recv_timeout(Duration::from_millis(50)) {
            Ok(s) => {
                if s.message != refused {
                    refused.clone_from(&s.message);
                    if let Some(why) = &refused {
                        eprintln!("  class: not applied: {why}");
                    }
                }
                class.status(s);
            }
            Err(crossbeam_channel::RecvTimeoutError::Disconnected) => return,
            Err(crossbeam_channel::RecvTimeoutError::Timeout) => {}
        }
        say(class);
        for request in class.requests().try_iter() {
            if let Request::Command(c) = request
                && commands.send(c).is_err()
            {
                return;
            }
        }
    }
}
