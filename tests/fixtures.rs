//! Same numbers before and after a change that should not move them: the metrics of
//! every shipped scene (what `summary --json` prints, wall times left out) and every
//! tenth sample of a short compare run (what the recording's frames carry), against
//! the files in `tests/fixtures/`. A change that moves a number on purpose writes
//! them anew with `VIBROGRIND_UPDATE_FIXTURES=1 cargo test --release --test fixtures`
//! and says in its commit message why the numbers moved.

// Tests may unwrap: a failure is the test failing.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use serde_json::{Value, json};
use vibrogrind::analysis::relief;
use vibrogrind::scene::{Mode, Scene};
use vibrogrind::sim::{self, Sample};

fn without_wall_times(v: &mut Value) {
    match v {
        Value::Object(map) => {
            map.remove("wall_s");
            map.values_mut().for_each(without_wall_times);
        }
        Value::Array(items) => items.iter_mut().for_each(without_wall_times),
        _ => {}
    }
}

/// Compares `value` with the fixture `name`, or writes it when asked to. The text is
/// compared: serde_json writes each f64 in its shortest exact form, so equal text is
/// equal numbers (parsing it back need not be exact).
fn check(name: &str, value: &Value) {
    let path = common::root().join("tests/fixtures").join(name);
    let text = serde_json::to_string_pretty(value).expect("serialisable") + "\n";
    if std::env::var_os("VIBROGRIND_UPDATE_FIXTURES").is_some() {
        std::fs::write(&path, text).expect("fixture written");
        return;
    }
    let stored = std::fs::read_to_string(&path).unwrap_or_else(|e| {
        panic!(
            "{}: {e} (write it with VIBROGRIND_UPDATE_FIXTURES=1)",
            path.display()
        )
    });
    if let Some((i, (now, before))) = text
        .lines()
        .zip(stored.lines())
        .enumerate()
        .find(|(_, (a, b))| a != b)
    {
        panic!(
            "{name}:{}: now `{now}`, fixture `{before}`; if the change is meant, write the \
             fixtures anew (VIBROGRIND_UPDATE_FIXTURES=1) and say why in the commit",
            i + 1
        );
    }
    assert_eq!(
        text.lines().count(),
        stored.lines().count(),
        "{name}: length differs"
    );
}

/// The metrics of a scene as `summary --json` reports them (both modes and β for a
/// compare scene).
fn metrics(scene: &Scene) -> Value {
    let mut v = if scene.compare {
        serde_json::to_value(relief::compare(scene, None).expect("runs")).expect("serialisable")
    } else {
        serde_json::to_value(sim::run(scene, scene.mode, usize::MAX, |_| {}).expect("runs"))
            .expect("serialisable")
    };
    without_wall_times(&mut v);
    v
}

#[test]
fn every_shipped_scene_gives_the_metrics_of_its_fixture() {
    let dir = common::root().join("scenes");
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .expect("scenes/")
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        // Hidden files are not shipped scenes (the fuzz test's mutants, while it runs).
        .filter(|n| n.ends_with(".toml") && !n.starts_with('.'))
        .collect();
    names.sort();
    assert!(names.len() >= 8, "{names:?}");
    for name in names {
        let scene = common::scene(&name);
        let value = metrics(&scene);
        no_amplitude_beyond_its_samples(&name, &value);
        check(&name.replace(".toml", ".json"), &value);
    }
}

/// No pass reports a line larger than its own motion: the dominant line's amplitude
/// is at most the pass's peak-to-peak z_rel (a sinusoid of amplitude A spans 2A).
fn no_amplitude_beyond_its_samples(name: &str, v: &Value) {
    let mut passes = Vec::new();
    for run in [
        &v["passes"],
        &v["conventional"]["passes"],
        &v["vibratory"]["passes"],
    ] {
        passes.extend(run.as_array().into_iter().flatten());
    }
    assert!(!passes.is_empty(), "{name}: no passes");
    for p in passes {
        let (Some(a), Some(range)) = (
            p["dominant_amplitude_um"].as_f64(),
            p["p2p_z_rel_um"].as_f64(),
        ) else {
            continue;
        };
        assert!(
            a <= range,
            "{name}, pass {}: a line of {a} µm in {range} µm",
            p["pass"]
        );
    }
}

fn row(s: &Sample) -> Value {
    json!([
        s.t_s,
        s.pass,
        s.q,
        s.v,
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
        s.v_w_m_per_s,
        s.surface_m,
        s.wheel_wear_m
    ])
}

#[test]
fn a_short_compare_run_gives_the_samples_of_its_fixture() {
    let mut scene = common::scene("paper-compare.toml");
    scene.t_end_s = 0.05;
    let mut runs = serde_json::Map::new();
    for mode in [Mode::Conventional, Mode::Vibratory] {
        let mut rows = Vec::new();
        sim::run(&scene, mode, 10, |s| rows.push(row(s))).expect("runs");
        runs.insert(mode.name().to_string(), Value::Array(rows));
    }
    check("paper-compare-samples.json", &Value::Object(runs));
}

/// Results can be stored and read back (as sweeps and merges need): the metrics of a
/// run survive a round trip through JSON unchanged.
#[test]
fn run_metrics_read_back_from_their_json() {
    let scene = common::scene("paper-vibratory.toml");
    let m = sim::run(&scene, scene.mode, usize::MAX, |_| {}).expect("runs");
    let text = serde_json::to_string(&m).expect("serialisable");
    let back: sim::RunMetrics = serde_json::from_str(&text).expect("deserialisable");
    assert_eq!(back.mode, Mode::Vibratory);
    assert_eq!(back.passes.len(), m.passes.len());
    // serde_json's default parser may round the last bit of a number.
    assert!((back.mean_fn_n - m.mean_fn_n).abs() <= 1e-15 * m.mean_fn_n);
    assert!((back.passes[3].rms_z_rel_um - m.passes[3].rms_z_rel_um).abs() <= 1e-15);
}
