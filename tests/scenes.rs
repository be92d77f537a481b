//! Scene files: the shipped scenes load, and every file in `tests/bad-scenes/` fails
//! with the error its header promises (`# error: …`, and `# line: N` where the error
//! must point at a line).

// Tests may unwrap: a failure is the test failing.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::root;

use std::path::PathBuf;
use std::process::Command;

use vibrogrind::scene::{Mode, Scene};

fn expect_error(file: &str) {
    let path: PathBuf = root().join("tests/bad-scenes").join(file);
    let text = std::fs::read_to_string(&path).unwrap();
    let header = |tag: &str| {
        text.lines()
            .find_map(|l| l.strip_prefix(tag))
            .map(str::trim)
            .map(str::to_string)
    };
    let expected = header("# error:").expect("a bad scene states its error");
    let err = vibrogrind::sim::load(&path)
        .expect_err("a bad scene must not load")
        .to_string();
    assert!(
        err.contains(&expected),
        "{file}: got «{err}», expected «{expected}»"
    );
    assert!(
        !err.contains('\n'),
        "{file}: the error must be one line: «{err}»"
    );
    if let Some(line) = header("# line:") {
        let at = format!("{file}:{line}: ");
        assert!(err.contains(&at), "{file}: «{err}» does not point at {at}");
    }
}

macro_rules! bad_scene {
    ($($name:ident => $file:literal),* $(,)?) => {
        $(#[test] fn $name() { expect_error($file); })*
    };
}

bad_scene! {
    unknown_key_is_rejected => "unknown-key.toml",
    wrong_type_is_rejected => "wrong-type.toml",
    negative_mass_is_rejected => "negative-mass.toml",
    zero_stiffness_is_rejected => "zero-stiffness.toml",
    step_too_long_for_the_machine_is_rejected => "step-too-long-for-the-machine.toml",
    step_longer_than_the_wheel_delay_is_rejected => "step-longer-than-the-wheel-delay.toml",
    negative_delay_is_rejected => "negative-delay.toml",
    negative_wheel_speed_is_rejected => "negative-wheel-speed.toml",
    epsilon_out_of_range_is_rejected => "epsilon-out-of-range.toml",
    two_exciter_amplitudes_are_rejected => "two-exciter-amplitudes.toml",
    unknown_mode_is_rejected => "unknown-mode.toml",
    missing_section_is_rejected => "missing-section.toml",
    missing_base_file_is_rejected => "missing-base-file.toml",
    extends_cycle_is_rejected => "cycle-a.toml",
    syntax_error_is_rejected => "syntax.toml",
    event_after_the_end_is_rejected => "event-after-the-end.toml",
    event_out_of_range_is_rejected => "event-out-of-range.toml",
    extends_to_a_device_is_refused_without_reading_it => "extends-device.toml",
    an_empty_extends_is_rejected => "extends-empty.toml",
    a_cycle_through_a_parent_folder_is_caught => "cycle-up-a.toml",
    an_unknown_solver_preset_is_rejected => "preset-unknown.toml",
    the_contact_filter_is_refused_with_the_surface_by_position => "surface-by-position-with-contact-filter.toml",
    reciprocating_passes_are_refused_with_the_surface_by_time => "reciprocating-by-time.toml",
    reciprocating_passes_need_an_overrun => "reciprocating-without-overrun.toml",
    a_steady_cut_needs_continuous_passes => "steady-cut-on-a-reciprocating-table.toml",
    a_structure_mode_takes_a_stiffness_or_a_mass_not_both => "structure-mode-with-stiffness-and-mass.toml",
    an_undamped_structure_mode_is_rejected => "structure-mode-undamped.toml",
    a_structure_mode_must_move_the_contact => "structure-mode-without-shape.toml",
    a_structure_mode_is_on_the_wheel_or_the_workpiece => "structure-mode-on-the-wrong-side.toml",
    an_unknown_view_is_rejected => "unknown-view.toml",
    an_overrun_of_a_micrometre_is_rejected => "overrun-of-a-micrometre.toml",
    a_preset_and_a_step_in_one_file_are_rejected => "preset-and-step-in-one-file.toml",
    a_huge_wheel_diameter_is_rejected => "huge-wheel-diameter.toml",
    a_vanishing_epsilon_is_rejected => "tiny-epsilon.toml",
    an_exciter_too_fast_for_the_step_is_rejected => "exciter-too-fast-for-the-step.toml",
    an_exciter_stroke_of_a_metre_is_rejected => "exciter-stroke-of-a-metre.toml",
    a_force_ratio_of_100_is_rejected => "force-ratio-100.toml",
    a_stiffness_near_overflow_is_blamed_on_itself => "stiffness-near-overflow.toml",
    an_event_that_stops_the_wheel_is_rejected => "wheel-stopped-by-an-event.toml",
    a_step_of_a_picosecond_is_rejected => "step-of-a-picosecond.toml",
    a_feed_of_a_billion_is_rejected => "feed-of-a-billion.toml",
    a_pass_shorter_than_the_step_is_rejected => "pass-shorter-than-the-step.toml",
    a_run_of_too_many_steps_is_rejected => "too-many-steps.toml",
    a_run_shorter_than_one_step_is_rejected => "run-shorter-than-a-step.toml",
    a_wheel_barely_turning_in_contact_is_rejected => "wheel-barely-turning-in-contact.toml",
    an_event_that_slows_the_wheel_below_the_work_is_rejected => "wheel-slowed-by-an-event.toml",
    a_value_of_1e308_is_echoed_short => "bearing-stiffness-of-1e308.toml",
    a_caption_with_an_unknown_placeholder_is_rejected => "caption-unknown-placeholder.toml",
    a_caption_before_the_start_is_rejected => "caption-before-the-start.toml",
    a_hertz_exponent_outside_its_physical_range_is_rejected => "hertz-exponent-of-1e-300.toml",
}

/// No error line is longer than 300 characters, whatever the value that caused it
/// (issue "Rough edges": 1e308 used to be echoed with all its 309 digits). The
/// scene's path is counted as its file name: where the clone lives is not the
/// message's length.
#[test]
fn every_bad_scene_error_is_a_short_line() {
    let dir = root().join("tests/bad-scenes");
    let mut checked = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let Err(e) = vibrogrind::sim::load(&path) else {
            continue;
        };
        let line = format!("error: {e}").replace(
            &path.display().to_string(),
            &path.file_name().unwrap().to_string_lossy(),
        );
        assert!(
            line.chars().count() <= 300,
            "{}: {} characters: {line}",
            path.display(),
            line.chars().count()
        );
        checked += 1;
    }
    assert!(checked >= 40, "only {checked} bad scenes");
}

/// Values are echoed in the shortest form that reads back exactly.
#[test]
fn values_are_shown_in_their_shortest_exact_form() {
    use vibrogrind::scene::limits::shown;
    for (v, text) in [
        (1e308, "1e308"),
        (1.7e308, "1.7e308"),
        (5e-324, "5e-324"),
        (0.005, "0.005"),
        (2000.0, "2000"),
        (-7.5, "-7.5"),
    ] {
        assert_eq!(shown(v), text);
        assert_eq!(text.parse::<f64>().unwrap(), v);
    }
}

/// A scene in a temporary folder (removed with the returned guard).
fn temporary(name: &str, text: &str) -> (tempdir::Dir, PathBuf) {
    let dir = tempdir::Dir::new(name);
    let path = dir.0.join("scene.toml");
    std::fs::write(&path, text).unwrap();
    (dir, path)
}

mod tempdir {
    pub struct Dir(pub std::path::PathBuf);
    impl Dir {
        pub fn new(name: &str) -> Self {
            let dir =
                std::env::temp_dir().join(format!("vibrogrind-{name}-{}", std::process::id()));
            let _ = std::fs::remove_dir_all(&dir);
            std::fs::create_dir_all(&dir).unwrap();
            Dir(dir)
        }
    }
    impl Drop for Dir {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

fn base_line() -> String {
    format!(
        "extends = \"{}\"\n",
        root().join("scenes/paper-conventional.toml").display()
    )
}

#[test]
fn an_extends_to_a_fifo_does_not_block() {
    let (dir, path) = temporary("fifo", "");
    let fifo = dir.0.join("pipe.toml");
    let made = Command::new("mkfifo").arg(&fifo).status();
    assert!(made.is_ok_and(|s| s.success()), "mkfifo {}", fifo.display());
    std::fs::write(&path, "extends = \"pipe.toml\"\n").unwrap();
    let err = vibrogrind::sim::load(&path).unwrap_err().to_string();
    assert!(
        err.contains("pipe.toml: cannot read the scene: not a regular file"),
        "{err}"
    );
}

#[test]
fn a_scene_over_the_size_limit_is_refused() {
    let mut text = base_line();
    while text.len() as u64 <= vibrogrind::scene::MAX_SCENE_BYTES {
        text.push_str("# padding padding padding padding padding padding padding\n");
    }
    let (_dir, path) = temporary("big", &text);
    let err = vibrogrind::sim::load(&path).unwrap_err().to_string();
    assert!(
        err.contains("more than the 1048576 a scene may have"),
        "{err}"
    );
}

#[test]
fn a_megabyte_key_is_not_echoed() {
    let key = "k".repeat(1_000_000);
    let text = format!("{}[table]\n{key} = 1.0\n", base_line());
    let (_dir, path) = temporary("long-key", &text);
    let err = vibrogrind::sim::load(&path).unwrap_err().to_string();
    assert!(err.len() < 1000, "{} characters: {err}", err.len());
    assert!(
        err.contains("(1000006 characters)") && !err.contains('\n'),
        "{}",
        &err[..200]
    );
}

/// The line lookup is linear: 100 000 keys (80 kB of lines) are checked at once
/// (they took 54 s when every key's line was searched from the top of the file).
#[test]
fn many_keys_are_checked_in_linear_time() {
    let mut text = base_line();
    text.push_str("[many]\n");
    for i in 0..100_000 {
        text.push_str(&format!("k{i} = 1\n"));
    }
    let (_dir, path) = temporary("many-keys", &text);
    let start = std::time::Instant::now();
    let err = vibrogrind::sim::load(&path).unwrap_err().to_string();
    assert!(err.contains("many"), "{err}");
    // Generous: the point is the complexity, not the figure.
    assert!(start.elapsed().as_secs_f64() < 5.0, "{:?}", start.elapsed());
}

#[test]
fn a_solver_preset_sets_the_solver_and_a_file_above_it_may_override_a_key() {
    let (_dir, base) = temporary(
        "preset-base.toml",
        &format!("{}\n[solver]\npreset = \"accurate\"\n", base_line()),
    );
    let scene = Scene::load(&base).unwrap();
    let accurate = &vibrogrind::scene::Solver::PRESETS[1];
    assert_eq!(accurate.0, "accurate");
    assert_eq!(scene.solver, accurate.1);
    assert_ne!(
        scene.solver,
        common::scene("paper-conventional.toml").solver
    );
    let top = base.with_file_name("preset-top.toml");
    std::fs::write(&top, "extends = \"scene.toml\"\n[solver]\nstep_s = 5e-5\n").unwrap();
    let scene = Scene::load(&top).unwrap();
    assert_eq!(scene.solver.step_s, 5e-5);
    assert_eq!(scene.solver.method, accurate.1.method);
}

/// `with_value` sets any numeric key, keys tied with `+`, and the keys of an array's
/// entries (`structure_modes[1].damping_ratio`), and validates the result.
#[test]
fn a_value_can_be_set_at_any_key_tied_keys_and_array_entries() {
    let sc = common::scene("what-if-modal-machine.toml");
    let s = sc
        .with_value("structure_modes[1].damping_ratio", 0.05)
        .unwrap();
    assert_eq!(s.structure_modes[1].damping_ratio, 0.05);
    assert_eq!(s.value_at("structure_modes[1].damping_ratio"), Some(0.05));
    let s = sc
        .with_value("spindle.k4z_n_per_m+spindle.k5z_n_per_m", 3e7)
        .unwrap();
    assert_eq!((s.spindle.k4z_n_per_m, s.spindle.k5z_n_per_m), (3e7, 3e7));
    for (path, value, wanted) in [
        (
            "structure_modes[2].frequency_hz",
            100.0,
            "key `structure_modes[2].frequency_hz`: is not a parameter",
        ),
        (
            "structure_modes[0].damping_ratio",
            1.5,
            "must lie in (0, 1)",
        ),
        (
            "spindle.k4z_n_per_m+nope.x",
            3e7,
            "key `nope.x`: is not a parameter",
        ),
        (
            "structure_modes[x].frequency_hz",
            100.0,
            "is not a parameter",
        ),
    ] {
        let e = sc.with_value(path, value).unwrap_err().to_string();
        assert!(e.contains(wanted), "{path}: {e}");
    }
}

#[test]
fn every_bad_scene_file_has_a_test() {
    let tested = include_str!("scenes.rs");
    for entry in std::fs::read_dir(root().join("tests/bad-scenes")).unwrap() {
        let name = entry.unwrap().file_name().into_string().unwrap();
        // cycle-b.toml and cycle-up-b.toml are the other halves of their cycles.
        assert!(
            name.ends_with("-b.toml") || tested.contains(&format!("\"{name}\"")),
            "{name} has no test"
        );
    }
}

#[test]
fn shipped_scenes_load_and_extends_overrides_only_what_it_names() {
    let load = |n: &str| Scene::load(&root().join("scenes").join(n)).unwrap();
    let conventional = load("paper-conventional.toml");
    let vibratory = load("paper-vibratory.toml");
    assert_eq!(conventional.mode, Mode::Conventional);
    assert_eq!(vibratory, conventional.with_mode(Mode::Vibratory));
    let idle = load("idle-spindle.toml");
    assert!(!idle.process.in_contact);
    assert_eq!(idle.wheel.speed_m_per_s, 0.0);
    assert_eq!(idle.spindle, conventional.spindle);
}

#[test]
fn check_prints_the_effective_scene_as_toml_that_loads_back_the_same() {
    let out = Command::new(env!("CARGO_BIN_EXE_vibrogrind"))
        .args(["check", "scenes/paper-vibratory.toml"])
        .current_dir(root())
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let file = std::env::temp_dir().join("vibrogrind-check-roundtrip.toml");
    std::fs::write(&file, &text).unwrap();
    let again = Scene::load(&file).unwrap();
    assert_eq!(
        again,
        Scene::load(&root().join("scenes/paper-vibratory.toml")).unwrap()
    );
    assert!(text.contains("# exciter force A2 = "));
}

#[test]
fn the_command_line_reports_a_bad_scene_in_one_line_and_fails() {
    for args in [
        vec!["check", "tests/bad-scenes/negative-mass.toml"],
        vec!["summary", "tests/bad-scenes/unknown-key.toml"],
        vec!["summary", "no/such/scene.toml"],
        vec!["frf", "scenes/paper-conventional.toml", "--axis", "z"],
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_vibrogrind"))
            .args(&args)
            .current_dir(root())
            .output()
            .unwrap();
        let err = String::from_utf8(out.stderr).unwrap();
        assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
        assert!(
            err.starts_with("error: ") && !err.contains("panicked"),
            "{args:?}: {err}"
        );
    }
}

/// `check` describes the scene, not only its start: the events and what each
/// changes, the exciter's force for when it runs, and the modes behind the natural
/// frequencies (issue "Rough edges", §5).
#[test]
fn check_lists_the_events_and_names_the_modes() {
    let out = Command::new(env!("CARGO_BIN_EXE_vibrogrind"))
        .args(["check", "scenes/lesson-switch-on-vibration.toml"])
        .current_dir(root())
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("#   t = 0.9 s: vibration on"), "{text}");
    assert!(text.contains("an event switches it on"), "{text}");
    assert!(!text.contains("A2 = 0.0000 N"), "{text}");
    for mode in [
        "spindle tilting, the wheel vertically (α4x)",
        "oscillating table along the feed",
        "table on its guideways (vibratory)",
    ] {
        assert!(text.contains(mode), "{mode} missing: {text}");
    }
}

/// The README lists every placeholder a caption may quote, and the shipped lessons
/// have captions (issue "Teach it", §2: at least five each).
#[test]
fn the_placeholders_are_documented_and_the_lessons_captioned() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    for (name, _) in vibrogrind::scene::PLACEHOLDERS {
        assert!(readme.contains(&format!("| `{{{name}}}` |")), "{name}");
    }
    for lesson in [
        "lesson-switch-on-vibration.toml",
        "lesson-depth-step.toml",
        "lesson-wheel-speed.toml",
        "lesson-passes-in-phase.toml",
        "lesson-grain-path.toml",
        "lesson-chatter-spectrum.toml",
        "paper-compare.toml",
    ] {
        let s = common::scene(lesson);
        assert!(
            s.captions.len() >= 5,
            "{lesson}: {} captions",
            s.captions.len()
        );
        assert!(s.captions.iter().all(|c| c.t_s <= s.t_end_s), "{lesson}");
    }
}

/// `vibrogrind lessons` lists every shipped lesson and what-if with its purpose and
/// the command that runs it, and a folder without scenes is one line of error.
#[test]
fn the_lessons_command_lists_every_lesson_and_what_if() {
    let out = Command::new(env!("CARGO_BIN_EXE_vibrogrind"))
        .arg("lessons")
        .current_dir(root())
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let mut listed = 0;
    for entry in std::fs::read_dir(root().join("scenes")).unwrap() {
        let name = entry.unwrap().file_name().to_string_lossy().into_owned();
        if name.starts_with("lesson-") || name.starts_with("what-if-") {
            let command = format!("vibrogrind run scenes/{name}");
            let at = text
                .find(&command)
                .unwrap_or_else(|| panic!("{name} missing:\n{text}"));
            // The purpose is the line above its command, and says something.
            let purpose = text[..at].trim_end().lines().last().unwrap().trim();
            assert!(purpose.len() > 15, "{name}: «{purpose}»");
            listed += 1;
        }
    }
    assert!(listed >= 9, "{listed} scenes listed");
    let out = Command::new(env!("CARGO_BIN_EXE_vibrogrind"))
        .args(["lessons", "--dir", "no-such-folder"])
        .current_dir(root())
        .output()
        .unwrap();
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(!out.status.success());
    assert!(
        err.contains("no-such-folder") && err.trim().lines().count() == 1,
        "{err}"
    );
}

/// A lesson opens where its captions point first: the scene's `view` is what a run's
/// recording shows first (unless `run --view` says otherwise).
#[test]
fn a_lesson_opens_on_its_view() {
    use vibrogrind::scene::View;
    let sc = common::scene("lesson-chatter-spectrum.toml");
    assert_eq!(sc.view, View::Spectrum);
    assert_eq!(
        vibrogrind::viz::Shown::new(&sc, &[sc.mode]).first,
        View::Spectrum
    );
    assert_eq!(common::scene("lesson-grain-path.toml").view, View::Grit);
    assert_eq!(common::scene("paper-compare.toml").view, View::Machine);
}

/// Every output that runs the model states its solver setting, and names the preset
/// when the setting is one (a fixed step is one whatever its unread tolerances).
#[test]
fn a_solver_setting_says_which_preset_it_is() {
    let paper = common::scene("paper-vibratory.toml").solver;
    assert_eq!(paper.describe(), "fixed 1e-4 s steps (preset paper)");
    for (name, preset) in vibrogrind::scene::Solver::PRESETS {
        assert_eq!(preset.preset_name(), Some(name));
    }
    let mut other = paper.clone();
    other.rtol = 1e-3;
    assert_eq!(other.preset_name(), Some("paper"));
    other.step_s = 7e-5;
    assert_eq!(other.preset_name(), None);
    assert_eq!(other.describe(), "fixed 7e-5 s steps");
    other.method = vibrogrind::scene::Method::Adaptive;
    assert_eq!(
        other.describe(),
        "adaptive steps up to 7e-5 s, rtol 1e-3, atol 1e-12"
    );
}
