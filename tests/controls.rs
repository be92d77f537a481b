//! Live controls driven through the command channel: pause, changes at the next step,
//! refused values, exact replay of a recorded run, and lesson events in a recording.

// Tests may unwrap: a failure is the test failing.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::scene;

use std::thread;
use std::time::Duration;

use crossbeam_channel::{Receiver, Sender, bounded, unbounded};
use vibrogrind::scene::{Control, Mode, Scene, recorded_scene};
use vibrogrind::session::{Command, Frame, Pace, Status, StreamOptions, Streamed, stream};
use vibrogrind::sim::{Sample, Simulation};

/// A live run: its command sender, its status receiver, and a handle that yields the
/// result and every sample.
type Live = (
    Sender<Command>,
    Receiver<Status>,
    thread::JoinHandle<(Streamed, Vec<Sample>)>,
);

/// Runs `scene` in a simulation thread with a command channel.
fn live(scene: Scene, pace: Pace) -> Live {
    let (command_tx, command_rx) = unbounded();
    let (status_tx, status_rx) = bounded(1);
    let handle = thread::spawn(move || {
        let opts = StreamOptions {
            pace,
            commands: Some((command_rx, status_tx)),
            ..StreamOptions::new(vec![scene.mode])
        };
        let (tx, rx) = bounded(1 << 20);
        let streamed = stream(&scene, &opts, &tx).unwrap();
        drop(tx);
        let samples = rx
            .iter()
            .filter_map(|f| match f {
                Frame::Sample { sample, .. } => Some(sample),
                _ => None,
            })
            .collect();
        (streamed, samples)
    });
    (command_tx, status_rx, handle)
}

/// A status report made after this call (an older one may wait in the channel).
fn next_status(rx: &Receiver<Status>) -> Status {
    let _ = rx.try_iter().count();
    rx.recv_timeout(Duration::from_secs(10))
        .expect("a status report")
}

/// The first status report that satisfies `condition` (within 100 reports, some
/// seconds), so that a test waits for a state and not for a guessed time.
fn status_when(rx: &Receiver<Status>, condition: impl Fn(&Status) -> bool) -> Status {
    for _ in 0..100 {
        let s = next_status(rx);
        if condition(&s) {
            return s;
        }
    }
    panic!("no status report met the condition")
}

#[test]
fn pause_halts_simulated_time_and_resume_goes_on() {
    let mut s = scene("paper-conventional.toml");
    s.t_end_s = 5.0;
    let (commands, status, handle) = live(s, Pace::Speed(0.5));
    commands.send(Command::TogglePause).unwrap();
    let first = status_when(&status, |s| s.paused);
    // Several reports later, simulated time has not moved.
    for _ in 0..3 {
        let later = next_status(&status);
        assert!(later.paused);
        assert_eq!(first.t_s, later.t_s, "time moved while paused");
    }
    commands.send(Command::TogglePause).unwrap();
    status_when(&status, |s| !s.paused && s.t_s > first.t_s);
    commands.send(Command::Quit).unwrap();
    let (streamed, _) = handle.join().unwrap();
    assert!(streamed.quit);
    assert!(streamed.interrupted_at_s.is_some_and(|t| t < 5.0));
}

#[test]
fn a_change_takes_effect_at_the_next_step_and_shows_in_the_samples() {
    let s = scene("paper-vibratory.toml");
    let mut sim = Simulation::new(&s, Mode::Vibratory).unwrap();
    for _ in 0..100 {
        sim.advance().unwrap();
    }
    let before = sim.sample();
    let force_before = sim.model().exciter_n();
    sim.control(Control::DepthOfCutMm(0.010)).unwrap();
    sim.control(Control::ExciterFrequencyHz(200.0)).unwrap();
    let after = sim.sample();
    // Same instant, same state: the change is continuous in the state.
    assert_eq!(before.t_s, after.t_s);
    assert_eq!(before.q, after.q);
    assert_eq!(after.set_depth_m, 1e-5);
    // The exciter's phase is kept; its amplitude is the one that gives 9 µm at 200 Hz.
    let force_after = sim.model().exciter_n();
    assert!(force_after > force_before);
    assert!((after.f_w2_n / force_after - before.f_w2_n / force_before).abs() < 1e-12);
    sim.advance().unwrap();
    assert!(
        sim.sample().f_n_n > before.f_n_n,
        "the deeper cut raises the force"
    );
    assert_eq!(sim.applied().len(), 2);
    // Vibration off: the table is blocked again, and the exciter stops.
    sim.control(Control::Vibration(false)).unwrap();
    sim.advance().unwrap();
    assert_eq!(sim.mode(), Mode::Conventional);
    assert_eq!(sim.sample().f_w2_n, 0.0);
}

/// The refusal in one of the next twenty status reports, if any.
fn refusal(status: &Receiver<Status>) -> Option<String> {
    (0..20).find_map(|_| next_status(status).message)
}

/// A new depth in spark-out would change nothing (no infeed is left): it is refused
/// with the reason, not shown as if it had been applied.
#[test]
fn a_depth_in_spark_out_is_refused_saying_why() {
    let mut s = scene("paper-conventional.toml");
    s.t_end_s = 0.5;
    assert_eq!(s.process.grinding_passes, 1);
    let (commands, status, handle) = live(s, Pace::Speed(0.5));
    // Pass 1 (from 0.15 s) is the first of spark-out.
    status_when(&status, |s| s.t_s > 0.2);
    commands
        .send(Command::Control(Control::DepthOfCutMm(0.010)))
        .unwrap();
    let refused = refusal(&status);
    let why = refused.expect("the depth was not refused");
    assert!(why.contains("spark-out"), "{why}");
    commands.send(Command::Quit).unwrap();
    let (streamed, _) = handle.join().unwrap();
    assert!(streamed.applied.is_empty(), "{:?}", streamed.applied);
}

#[test]
fn out_of_range_values_are_refused_and_never_reach_the_model() {
    for bad in [
        Control::ExciterFrequencyHz(5000.0),
        Control::ExciterAmplitudeUm(-1.0),
        Control::DepthOfCutMm(5.0),
        Control::FeedMPerMin(0.0),
        Control::WheelSpeedMPerS(f64::NAN),
    ] {
        assert!(bad.check().is_err(), "{bad:?} accepted");
    }
    let mut s = scene("paper-conventional.toml");
    s.t_end_s = 0.5;
    let (commands, status, handle) = live(s, Pace::Speed(0.2));
    commands
        .send(Command::Control(Control::ExciterFrequencyHz(5000.0)))
        .unwrap();
    let refused = refusal(&status);
    assert!(refused.is_some_and(|m| m.contains("5000")));
    commands.send(Command::Quit).unwrap();
    let (streamed, _) = handle.join().unwrap();
    assert!(streamed.applied.is_empty());
}

#[test]
fn a_recorded_live_run_replays_to_bit_identical_samples() {
    let mut s = scene("paper-conventional.toml");
    // Long enough for the five changes: each waits for a fresh status report (one
    // every 0.1 s of wall time, at real time as much simulated time), which at 0.6 s
    // the run could outlast.
    s.t_end_s = 2.0;
    let (commands, status, handle) = live(s.clone(), Pace::Speed(1.0));
    let changes = [
        Control::DepthOfCutMm(0.008),
        Control::Vibration(true),
        Control::ExciterFrequencyHz(200.0),
        Control::WheelSpeedMPerS(40.0),
        Control::FeedMPerMin(12.0),
    ];
    // Each change once the run has gone on a little past the one before: it may
    // arrive on a pass start or a breaking point, which the replay must meet alike.
    let mut t_s = 0.0;
    for c in changes {
        t_s = status_when(&status, |s| s.t_s > t_s + 0.05).t_s;
        commands.send(Command::Control(c)).unwrap();
    }
    // The panel goes away; the run finishes on its own.
    drop(commands);
    drop(status);
    let (live_run, live_samples) = handle.join().unwrap();
    assert_eq!(live_run.applied.len(), changes.len());
    assert!(live_run.applied.windows(2).all(|w| w[0].t_s <= w[1].t_s));

    let dir = std::env::temp_dir().join("vibrogrind-tests");
    std::fs::create_dir_all(&dir).unwrap();
    let base = dir.join("replay-base.toml");
    std::fs::write(&base, s.to_toml()).unwrap();
    let recorded = dir.join("replay.toml");
    std::fs::write(
        &recorded,
        recorded_scene(&base, &recorded, &live_run.applied).unwrap(),
    )
    .unwrap();
    let replay_scene = Scene::load(&recorded).unwrap();
    assert_eq!(replay_scene.events, live_run.applied);

    let (_, _, replay) = live(replay_scene, Pace::Max);
    let (replay_run, replay_samples) = replay.join().unwrap();
    assert_eq!(replay_run.applied, live_run.applied);
    assert_eq!(replay_samples.len(), live_samples.len());
    for (a, b) in live_samples.iter().zip(&replay_samples) {
        assert_eq!(format!("{a:?}"), format!("{b:?}"), "at t = {}", a.t_s);
    }
}

#[cfg(feature = "viewer")]
#[test]
fn the_lesson_scene_switches_the_vibration_on_in_its_recording() {
    let mut s = scene("lesson-switch-on-vibration.toml");
    assert_eq!(s.events.len(), 1);
    s.t_end_s = 1.0;
    let file = std::env::temp_dir().join("vibrogrind-tests/lesson.rrd");
    std::fs::create_dir_all(file.parent().unwrap()).unwrap();
    let rec = vibrogrind::viz::open(
        &vibrogrind::viz::Target::Save(file.clone()),
        &vibrogrind::viz::Shown::new(&s, &[Mode::Conventional]),
    )
    .unwrap();
    let opts = StreamOptions::new(vec![Mode::Conventional]);
    let streamed = vibrogrind::session::run(&s, &opts, |frames| {
        vibrogrind::viz::log_session(&rec, frames)
    })
    .unwrap();
    drop(rec);
    assert_eq!(streamed.applied.len(), 1);
    assert!(streamed.applied[0].t_s >= 0.9 && streamed.applied[0].t_s < 0.9 + 2e-4);

    let mut f = std::fs::File::open(&file).unwrap();
    let stores =
        rerun::ChunkStore::from_rrd_reader(&rerun::ChunkStoreConfig::DEFAULT, &mut f).unwrap();
    let store = stores
        .values()
        .find(|s| s.id().kind() == rerun::StoreKind::Recording)
        .unwrap();
    let component = rerun::Scalars::descriptor_scalars().component;
    let mut steps: Vec<(i64, f64)> = Vec::new();
    let mut texts: Vec<String> = Vec::new();
    let mut names: Vec<String> = Vec::new();
    let mut control_plotted = false;
    for chunk in store.iter_physical_chunks() {
        let path = chunk.entity_path().to_string();
        control_plotted |= path == "/plots/z_rel/control";
        if path == "/machine/conventional/name" {
            let label = rerun::Points3D::descriptor_labels().component;
            for t in chunk.iter_slices::<String>(label) {
                names.extend(t.iter().map(ToString::to_string));
            }
        }
        if path == "/controls/vibration/conventional" {
            let times = chunk
                .iter_component_indices("sim_time".into(), component)
                .map(|(t, _)| t.as_i64());
            let values = chunk.iter_slices::<f64>(component).map(|v| v[0]);
            steps.extend(times.zip(values));
        }
        if path == "/events" {
            let text = rerun::TextLog::descriptor_text().component;
            for t in chunk.iter_slices::<String>(text) {
                texts.extend(t.iter().map(ToString::to_string));
            }
        }
    }
    steps.sort_by_key(|s| s.0);
    assert_eq!(steps.first().map(|s| s.1), Some(0.0), "{steps:?}");
    assert_eq!(steps.last().map(|s| s.1), Some(1.0), "{steps:?}");
    assert!(
        texts.iter().any(|t| t.contains("vibration on")),
        "{texts:?}"
    );
    // The machine's name follows the change.
    assert!(
        names
            .iter()
            .any(|n| n == "conventional grinding, vibration on from 0.9 s"),
        "{names:?}"
    );
    // The control run, the scene without its event, is plotted and noted, and is
    // the plain run's to the bit.
    assert!(control_plotted);
    assert!(
        texts
            .iter()
            .any(|t| t.starts_with("control (conventional, without the scene's changes): pass 5")),
        "{texts:?}"
    );
    let mut plain = s.clone();
    plain.events.clear();
    let expected = vibrogrind::sim::run(&plain, Mode::Conventional, usize::MAX, |_| {}).unwrap();
    let control = streamed.control.expect("a control run");
    assert_eq!(control.passes.len(), expected.passes.len());
    for (a, b) in control.passes.iter().zip(&expected.passes) {
        assert_eq!(a.rms_z_rel_um.to_bits(), b.rms_z_rel_um.to_bits());
        assert_eq!(a.mean_fn_n.to_bits(), b.mean_fn_n.to_bits());
    }
    // Before the switch the two runs are one.
    assert_eq!(
        control.passes[0].rms_z_rel_um.to_bits(),
        streamed.metrics[0].passes[0].rms_z_rel_um.to_bits()
    );
}

/// After `r` the running mean of F_n that the viewer plots starts again with the run:
/// at each simulated time it equals the first run's (the viewer used to divide by a
/// time that included the restart offset, so the plot read low after a restart).
#[test]
fn after_a_restart_the_live_figures_start_again_with_the_run() {
    let mut s = scene("paper-conventional.toml");
    s.t_end_s = 0.3;
    let (commands, status_rx) = (unbounded(), bounded(1));
    let (command_tx, command_rx) = commands;
    let (status_tx, status_rx) = status_rx;
    let handle = thread::spawn(move || {
        let opts = StreamOptions {
            pace: Pace::Speed(0.5),
            commands: Some((command_rx, status_tx)),
            ..StreamOptions::new(vec![s.mode])
        };
        let (tx, rx) = bounded(1 << 20);
        stream(&s, &opts, &tx).unwrap();
        drop(tx);
        rx.iter().collect::<Vec<Frame>>()
    });
    while next_status(&status_rx).t_s < 0.1 {}
    command_tx.send(Command::Restart).unwrap();
    let frames = handle.join().unwrap();
    let restart = frames
        .iter()
        .position(|f| matches!(f, Frame::Restart { .. }))
        .expect("the run restarted");
    let stats = |frames: &[Frame]| -> Vec<(f64, f64)> {
        frames
            .iter()
            .filter_map(|f| match f {
                Frame::Sample { sample, stats, .. } => Some((sample.t_s, stats.mean_fn_n)),
                _ => None,
            })
            .collect()
    };
    let (first, second) = (stats(&frames[..restart]), stats(&frames[restart..]));
    assert!(first.len() > 500 && second.len() > first.len());
    for ((t1, m1), (t2, m2)) in first.iter().zip(&second) {
        assert_eq!(t1, t2);
        assert_eq!(m1, m2, "mean F_n at {t1} s");
    }
    let last = second.last().unwrap();
    assert!((last.0 - 0.3).abs() < 1e-9 && last.1 > 1.0, "{last:?}");
}

/// A recorded controls file extends its base scene by a relative path, so that it
/// still replays after both folders move together (issue "Rough edges", §4).
#[test]
fn a_recorded_controls_file_replays_after_both_folders_move() {
    let root_dir = std::env::temp_dir().join("vibrogrind-tests/moving");
    let _ = std::fs::remove_dir_all(&root_dir);
    let (scenes, records) = (root_dir.join("a/scenes"), root_dir.join("a/records"));
    std::fs::create_dir_all(&scenes).unwrap();
    std::fs::create_dir_all(&records).unwrap();
    let base = scenes.join("base.toml");
    std::fs::write(&base, scene("paper-conventional.toml").to_toml()).unwrap();
    let recorded = records.join("replay.toml");
    let events = vec![vibrogrind::scene::Event::from_control(
        0.2,
        Control::DepthOfCutMm(0.002),
    )];
    std::fs::write(
        &recorded,
        recorded_scene(&base, &recorded, &events).unwrap(),
    )
    .unwrap();
    let text = std::fs::read_to_string(&recorded).unwrap();
    assert!(text.contains("extends = \"../scenes/base.toml\""), "{text}");
    // Both folders move, together.
    std::fs::rename(root_dir.join("a"), root_dir.join("b")).unwrap();
    let moved = Scene::load(&root_dir.join("b/records/replay.toml")).unwrap();
    assert_eq!(moved.events, events);
    assert_eq!(moved.t_end_s, scene("paper-conventional.toml").t_end_s);
}

/// Events and metrics take their figures from one place: on every lesson, each
/// pass's start announces the set depth the metrics give that pass (issue "Rough
/// edges", §5: `lesson-depth-step` announced 5 µm for a pass cut at 10 µm, its depth
/// event landing at the pass's start).
#[test]
fn pass_start_events_say_the_depth_the_metrics_give() {
    let mut checked = 0;
    let dir = common::root().join("scenes");
    let mut lessons: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            p.file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with("lesson-"))
        })
        .collect();
    lessons.sort();
    assert!(lessons.len() >= 4);
    for path in lessons {
        let s = vibrogrind::sim::load(&path).unwrap();
        let modes = if s.compare {
            vec![Mode::Conventional, Mode::Vibratory]
        } else {
            vec![s.mode]
        };
        let (streamed, frames) = streamed_frames(&s, modes);
        for f in frames {
            let Frame::Event { mode, message, .. } = f else {
                continue;
            };
            let Some(rest) = message.split(": pass ").nth(1) else {
                continue;
            };
            let Some((pass, depth)) = rest.split_once(" starts at set depth ") else {
                continue;
            };
            let pass: usize = pass.parse().unwrap();
            let depth: f64 = depth.trim_end_matches(" µm").parse().unwrap();
            let m = streamed.metrics.iter().find(|m| m.mode == mode).unwrap();
            let metric = m.passes[pass].set_depth_um;
            assert!(
                (depth - metric).abs() < 5e-4,
                "{}: pass {pass} announced at {depth} µm, the metrics say {metric} µm",
                path.display()
            );
            checked += 1;
        }
    }
    assert!(checked >= 10, "only {checked} pass starts checked");
}

/// Loss of contact is said once per pass, so that a lesson's own events stand out
/// (issue "Teach it", §2: 186 of 198 event lines were "wheel lost contact"); the
/// pass's metrics count every loss.
#[test]
fn loss_of_contact_is_said_once_per_pass() {
    let mut s = scene("lesson-switch-on-vibration.toml");
    s.t_end_s = 1.8;
    let (streamed, frames) = streamed_frames(&s, vec![s.mode]);
    let mut said: Vec<u32> = Vec::new();
    for f in frames {
        let Frame::Event { message, .. } = f else {
            continue;
        };
        if let Some(rest) = message
            .split("lost contact with the workpiece in pass ")
            .nth(1)
        {
            said.push(rest.split(' ').next().unwrap().parse().unwrap());
        }
    }
    let losing: Vec<u32> = streamed.metrics[0]
        .passes
        .iter()
        .filter(|p| p.contact_losses > 0)
        .map(|p| p.pass)
        .collect();
    let lost: u32 = streamed.metrics[0]
        .passes
        .iter()
        .map(|p| p.contact_losses)
        .sum();
    assert!(lost > 20, "{lost} losses in the run");
    // Each pass that lost contact is said once (the run's last, cut short, included).
    for p in &losing {
        assert_eq!(
            said.iter().filter(|s| *s == p).count(),
            1,
            "pass {p}: {said:?}"
        );
    }
    let mut unique = said.clone();
    unique.dedup();
    assert_eq!(unique, said, "a pass said twice");
}

/// Every frame of a headless stream of `s` in `modes`, with its results.
fn streamed_frames(s: &Scene, modes: Vec<Mode>) -> (vibrogrind::session::Streamed, Vec<Frame>) {
    let opts = StreamOptions::new(modes);
    let (tx, rx) = bounded(1 << 22);
    let streamed = stream(s, &opts, &tx).unwrap();
    drop(tx);
    (streamed, rx.iter().collect())
}
