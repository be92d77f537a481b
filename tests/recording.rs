//! Recordings read back with rerun's own decoder: the entities are there, the series
//! hold the simulation's own values at the plotting rate, a compare recording stays
//! under 10 MB per simulated second, compare mode holds both
//! machines, an interrupted run still decodes, and the pinned CLI verifies the files.
#![cfg(feature = "viewer")]
// Tests may unwrap: a failure is the test failing.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::root;

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use rerun::{ChunkStore, ChunkStoreConfig, Scalars};
use vibrogrind::parts;
use vibrogrind::scene::{Mode, Scene};
use vibrogrind::session::{Pace, StreamOptions, Streamed};
use vibrogrind::sim;
use vibrogrind::viz::{self, relief};

fn scene(name: &str, t_end_s: f64) -> Scene {
    let mut s = common::scene(name);
    s.t_end_s = t_end_s;
    s
}

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join("vibrogrind-tests");
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn options(modes: Vec<Mode>, stop: Arc<AtomicBool>, pace: Pace) -> StreamOptions {
    StreamOptions {
        pace,
        stop,
        ..StreamOptions::new(modes)
    }
}

/// Records `scene` headless into `file`.
fn record(scene: &Scene, opts: &StreamOptions, file: &Path) -> Streamed {
    let rec = viz::open(
        &viz::Target::Save(file.to_path_buf()),
        &viz::Shown::new(scene, &opts.modes),
    )
    .unwrap();
    let streamed =
        vibrogrind::session::run(scene, opts, |frames| viz::log_session(&rec, frames)).unwrap();
    drop(rec);
    streamed
}

/// The recording (not the blueprint) in an .rrd file.
fn load(file: &Path) -> ChunkStore {
    let mut f = std::fs::File::open(file).unwrap();
    let stores = ChunkStore::from_rrd_reader(&ChunkStoreConfig::DEFAULT, &mut f).unwrap();
    stores
        .into_values()
        .find(|s| s.id().kind() == rerun::StoreKind::Recording)
        .expect("a recording store")
}

fn entities(store: &ChunkStore) -> BTreeSet<String> {
    store
        .all_entities()
        .iter()
        .map(|e| e.to_string().trim_start_matches('/').to_string())
        .collect()
}

/// `(sim_time in s, value)` of a scalar series, in time order.
fn series(store: &ChunkStore, entity: &str) -> Vec<(f64, f64)> {
    let component = Scalars::descriptor_scalars().component;
    let mut out = Vec::new();
    for chunk in store.iter_physical_chunks() {
        if chunk.entity_path().to_string().trim_start_matches('/') != entity {
            continue;
        }
        let times: Vec<f64> = chunk
            .iter_component_indices("sim_time".into(), component)
            .map(|(t, _)| t.as_i64() as f64 * 1e-9)
            .collect();
        let values: Vec<f64> = chunk.iter_slices::<f64>(component).map(|v| v[0]).collect();
        out.extend(times.into_iter().zip(values));
    }
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    out
}

#[test]
fn a_headless_recording_holds_the_machine_and_each_series_at_the_plotting_rate() {
    let sc = scene("paper-conventional.toml", 0.2);
    let file = temp("conventional.rrd");
    let streamed = record(
        &sc,
        &options(vec![Mode::Conventional], Arc::default(), Pace::Max),
        &file,
    );
    assert!(streamed.interrupted_at_s.is_none());

    // Every sample at least the plotting interval after the last plotted one.
    let mut expected: Vec<sim::Sample> = Vec::new();
    sim::run(&sc, Mode::Conventional, 1, |s| {
        if expected
            .last()
            .is_none_or(|last| s.t_s - last.t_s >= viz::PLOT_INTERVAL_S * (1.0 - 1e-6))
        {
            expected.push(*s);
        }
    })
    .unwrap();
    // At the paper's step of 1e-4 s about every other step is plotted.
    assert!((990..=1010).contains(&expected.len()), "{}", expected.len());

    let store = load(&file);
    let names = entities(&store);
    for e in [
        "machine/conventional/bed",
        "machine/conventional/column",
        "machine/conventional/table",
        "machine/conventional/table/osc",
        "machine/conventional/table/osc/surface/block",
        "machine/conventional/table/osc/surface/tile_00",
        "machine/conventional/table/osc/surface/legend",
        "machine/conventional/spindle",
        "machine/conventional/spindle/rotor/wheel",
        "machine/conventional/ghost",
        "machine/conventional/forces",
        "machine/conventional/contact/wheel/rotor/waviness",
        "machine/conventional/contact/forces",
        "plots/z_rel/conventional",
        "plots/f_n/conventional",
        "plots/mean_f_n/conventional",
        "info",
        "events",
    ] {
        assert!(names.contains(e), "missing {e} in {names:?}");
    }
    let f_n = series(&store, "plots/f_n/conventional");
    assert_eq!(f_n.len(), expected.len());
    for i in [0, 1, 777, expected.len() / 2, expected.len() - 1] {
        let (t, v) = f_n[i];
        assert!((t - expected[i].t_s).abs() < 1e-9, "time at {i}");
        assert_eq!(v, expected[i].f_n_n, "F_n at t = {t}");
    }
    let depth = series(&store, "plots/depth/conventional");
    assert_eq!(depth.len(), expected.len());
    assert!((depth[500].1 - expected[500].depth_m * 1e6).abs() < 1e-12);
}

/// The longest compare lesson (3 s of both modes and their plots, spectra, relief and
/// grit views) takes at most 10 MB per simulated second, so that a page of lessons
/// stays small enough to send to a class.
#[test]
fn a_compare_recording_takes_at_most_10_mb_per_simulated_second() {
    let sc = common::scene("lesson-passes-in-phase.toml");
    assert!(sc.compare && sc.t_end_s >= 3.0);
    let file = temp("passes-in-phase.rrd");
    let modes = vec![Mode::Conventional, Mode::Vibratory];
    record(&sc, &options(modes, Arc::default(), Pace::Max), &file);
    let bytes = std::fs::metadata(&file).unwrap().len() as f64;
    let per_s = bytes / sc.t_end_s;
    assert!(
        per_s <= 10e6,
        "{:.1} MB per simulated second ({:.1} MB for {} s)",
        per_s / 1e6,
        bytes / 1e6,
        sc.t_end_s
    );
}

/// The rows of `component` logged at `entity`, each with its time in ns, in the order
/// they were logged.
fn rows<C: rerun::Component + Clone>(
    store: &ChunkStore,
    entity: &str,
    component: rerun::ComponentIdentifier,
) -> Vec<(i64, Vec<C>)> {
    let mut rows = Vec::new();
    for chunk in store.iter_physical_chunks() {
        if chunk.entity_path().to_string().trim_start_matches('/') != entity {
            continue;
        }
        let index: Vec<_> = chunk
            .iter_component_indices("sim_time".into(), component)
            .collect();
        for ((t, id), row) in index.into_iter().zip(chunk.iter_component::<C>(component)) {
            rows.push((t.as_i64(), id, row.to_vec()));
        }
    }
    rows.sort_by_key(|r| (r.0, r.1));
    rows.into_iter().map(|(t, _, r)| (t, r)).collect()
}

/// The last row of `component` at `entity` logged by `t_ns` (within 1 µs, the
/// recording's rounding of the time).
fn at_pass_end<C: rerun::Component + Clone>(
    store: &ChunkStore,
    entity: &str,
    component: rerun::ComponentIdentifier,
    t_ns: i64,
) -> Vec<C> {
    rows(store, entity, component)
        .into_iter()
        .rfind(|r| r.0 <= t_ns + 1000)
        .unwrap_or_else(|| panic!("{entity} has no row by t = {t_ns} ns"))
        .1
}

/// With the surface by position the relief after a pass is the model's own profile:
/// each column's height over the relief's factor is the cut's deviation from the
/// pass's mean level, and its colour is that deviation's on the scale whose range the
/// legend gives at that time (issue "The machine and its surface"); the range is what
/// the profile calls for, or wider if the pass under way called for more.
#[test]
fn the_relief_after_a_pass_is_the_models_profile() {
    let mut sc = scene("what-if-reciprocating.toml", 0.5);
    sc.mode = Mode::Conventional;
    let file = temp("profile.rrd");
    record(
        &sc,
        &options(vec![Mode::Conventional], Arc::default(), Pace::Max),
        &file,
    );
    // The model's profile when the first pass ends, and the last sample's time.
    let mut sim = sim::Simulation::new(&sc, Mode::Conventional).unwrap();
    let mut t_end_ns = 0;
    while sim.pass() == 0 {
        t_end_ns = (sim.t() * 1e9).round() as i64;
        sim.advance().unwrap();
    }
    let (cut, spacing_m) = sim.model().profile().unwrap().cut_m();
    let length_m = sc.process.workpiece_length_mm * 1e-3;
    let columns = (length_m / relief::SPACING_M).round() as usize + 1;
    let column_m = length_m / (columns - 1) as f64;
    let height = |j: usize| -> f64 {
        let x = j as f64 * column_m / spacing_m;
        let i = (x.floor() as usize).min(cut.len() - 2);
        let k = x - i as f64;
        -(cut[i] * (1.0 - k) + cut[i + 1] * k)
    };
    let mean = (0..columns).map(height).sum::<f64>() / columns as f64;
    let deepest = cut.iter().copied().fold(0.0, f64::max);
    assert!(deepest > 1e-7, "pass 0 cut {deepest} m");

    let store = load(&file);
    let positions_c = rerun::Mesh3D::descriptor_vertex_positions().component;
    let colors_c = rerun::Mesh3D::descriptor_vertex_colors().component;
    let labels: Vec<rerun::components::Text> = at_pass_end(
        &store,
        "machine/conventional/table/osc/surface/legend/ticks",
        rerun::Points3D::descriptor_labels().component,
        t_end_ns,
    );
    // The heights' factor the middle tick gives (the scene's, or less on a wide
    // scale).
    let factor = labels[1]
        .as_str()
        .split_once("heights ×")
        .and_then(|(_, rest)| rest.split_once(','))
        .and_then(|(f, _)| f.parse::<f64>().ok())
        .unwrap_or_else(|| panic!("the legend's middle tick `{}`", labels[1].as_str()));
    let top = labels[2].as_str();
    let range_m = top
        .strip_prefix('+')
        .and_then(|t| t.strip_suffix(" µm"))
        .and_then(|t| t.parse::<f64>().ok())
        .unwrap_or_else(|| panic!("the legend's top tick `{top}`"))
        * 1e-6;
    let needed = relief::color_range_m((0..columns).map(|j| height(j) - mean));
    assert!(range_m >= needed * (1.0 - 1e-9), "{range_m} < {needed}");
    let mut seen = 0;
    for k in 0..(columns - 1).div_ceil(relief::COLUMNS_PER_TILE) {
        let entity = format!("machine/conventional/table/osc/surface/tile_{k:02}");
        let positions: Vec<rerun::components::Position3D> =
            at_pass_end(&store, &entity, positions_c, t_end_ns);
        let colors: Vec<rerun::components::Color> =
            at_pass_end(&store, &entity, colors_c, t_end_ns);
        assert_eq!(positions.len(), colors.len());
        for (p, c) in positions.iter().zip(&colors) {
            let j = ((0.5 * length_m - f64::from(p.x())) / column_m).round() as usize;
            let deviation = height(j) - mean;
            let drawn = f64::from(p.z()) / factor;
            assert!(
                (drawn - deviation).abs() < 1e-3 * deepest + 1e-10,
                "tile {k}, column {j}: drawn {drawn:e} m, profile {deviation:e} m"
            );
            // The profile reaches the viewer in f32: a channel may round the other way.
            let (drawn_c, scale_c) = (c.0.to_array(), relief::color(deviation, range_m));
            assert!(
                drawn_c.iter().zip(scale_c).all(|(a, b)| a.abs_diff(b) <= 1),
                "column {j}: {drawn_c:?} against the scale's {scale_c:?}"
            );
            seen += 1;
        }
    }
    // Two vertices (the grinding width's edges) per column, edge columns in two tiles.
    assert!(seen >= 2 * columns, "{seen} vertices for {columns} columns");
}

/// The one-grit drawing stays inside its view's bounds: at a low work speed with a
/// vibration larger than the depth, the scene's factors drew the grit's path and the
/// period's chips far outside them (issue 35, lesson-grain-path's view was nearly
/// empty), and the drawing now lowers them. Every line of the vibratory drawing of
/// that lesson to 0.6 s (the exciter at 6 and then 12 µm against a 6 µm depth).
#[test]
fn the_one_grit_drawing_stays_in_its_view() {
    let mut sc = scene("lesson-grain-path.toml", 0.6);
    let t_end_s = sc.t_end_s;
    sc.events.retain(|e| e.t_s < t_end_s);
    sc.captions.retain(|c| c.t_s < t_end_s);
    let file = temp("grit.rrd");
    record(
        &sc,
        &options(vec![Mode::Vibratory], Arc::default(), Pace::Max),
        &file,
    );
    let ([x0, x1], [y0, y1]) = viz::Shown::new(&sc, &[Mode::Vibratory]).grit.bounds_mm();
    let store = load(&file);
    let strips = rerun::LineStrips2D::descriptor_strips().component;
    for part in ["path", "material", "chip/outline", "chip/over_the_cycle"] {
        let entity = format!("grit/vibratory/{part}");
        let rows: Vec<(i64, Vec<rerun::components::LineStrip2D>)> = rows(&store, &entity, strips);
        assert!(rows.len() > 10, "{entity}: {} drawings", rows.len());
        for (t_ns, row) in &rows {
            for p in row.iter().flat_map(|s| s.0.iter()) {
                assert!(
                    (x0..=x1).contains(&p.x()) && (y0..=y1).contains(&p.y()),
                    "{entity} at {t_ns} ns: ({}, {}) outside x {x0}…{x1}, y {y0}…{y1} mm",
                    p.x(),
                    p.y()
                );
            }
        }
    }
}

/// The machine is its parts (issue "The machine and its surface"): every part the
/// layout places is its committed `.glb` at its entity, the wheel is scaled to the
/// scene's diameter, and the moving parts' poses are sent at least eight times per
/// period of the fastest motion drawn (here the chatter predicted at the set depth).
#[test]
fn the_machine_is_its_parts_and_its_moving_parts_are_sampled_fast_enough() {
    let sc = scene("paper-conventional.toml", 0.2);
    let file = temp("parts.rrd");
    record(
        &sc,
        &options(vec![Mode::Conventional], Arc::default(), Pace::Max),
        &file,
    );
    let store = load(&file);
    let blob_c = rerun::Asset3D::descriptor_blob().component;
    let scale_c = rerun::Transform3D::descriptor_scale().component;
    let layout = viz::pose::Layout::new(&sc);
    assert!(layout.placements.len() >= 17);
    for p in &layout.placements {
        let entity = format!("machine/conventional/{}", p.path);
        let blob = store
            .iter_physical_chunks()
            .filter(|c| c.entity_path().to_string().trim_start_matches('/') == entity)
            .find_map(|c| {
                c.iter_component::<rerun::components::Blob>(blob_c)
                    .next()
                    .map(|b| b[0].clone())
            })
            .unwrap_or_else(|| panic!("no asset at {entity}"));
        let committed = std::fs::read(root().join(format!("assets/{}.glb", p.part))).unwrap();
        assert!(blob.0.0[..] == committed[..], "{entity}");
    }
    let wheel_scale = store
        .iter_physical_chunks()
        .filter(|c| c.entity_path().to_string() == "/machine/conventional/spindle/rotor/wheel")
        .find_map(|c| {
            c.iter_component::<rerun::components::Scale3D>(scale_c)
                .next()
                .map(|s| s[0])
        })
        .unwrap();
    let expected = (sc.wheel.diameter_mm * 1e-3 / parts::nominal::WHEEL_DIAMETER_M) as f32;
    assert!((wheel_scale.0.x() - expected).abs() < 1e-6);

    let chatter_hz = vibrogrind::analysis::stability::at_depth(
        &sc,
        Mode::Conventional,
        sc.process.depth_of_cut_mm * 1e-3,
    )
    .unwrap()
    .chatter_frequency_hz;
    let translation_c = rerun::Transform3D::descriptor_translation().component;
    for moving in ["table", "table/osc", "spindle", "contact/wheel"] {
        let entity = format!("machine/conventional/{moving}");
        let n = rows::<rerun::components::Translation3D>(&store, &entity, translation_c).len();
        let needed = 0.95 * 8.0 * chatter_hz * sc.t_end_s;
        assert!(n as f64 >= needed, "{entity}: {n} poses, {needed} needed");
    }
}

/// The blueprint saved with a recording has the machine view, a contact close-up and
/// a ground-surface view per machine, each named with what it exaggerates.
#[test]
fn the_blueprint_has_the_machine_contact_and_surface_views() {
    let sc = scene("paper-compare.toml", 0.02);
    let file = temp("blueprint.rrd");
    let modes = vec![Mode::Conventional, Mode::Vibratory];
    record(&sc, &options(modes, Arc::default(), Pace::Max), &file);
    let mut f = std::fs::File::open(&file).unwrap();
    let stores = ChunkStore::from_rrd_reader(&ChunkStoreConfig::DEFAULT, &mut f).unwrap();
    let blueprint = stores
        .into_values()
        .find(|s| s.id().kind() == rerun::StoreKind::Blueprint)
        .expect("a blueprint store");
    let mut names = Vec::new();
    for chunk in blueprint.iter_physical_chunks() {
        for (_, columns) in chunk.components().iter() {
            let Some(name) = columns.descriptor.component_type else {
                continue;
            };
            if name.as_str() != "rerun.components.Name" {
                continue;
            }
            let component = columns.descriptor.component;
            for row in chunk.iter_component::<rerun::components::Name>(component) {
                names.extend(row.iter().map(|n| n.as_str().to_string()));
            }
        }
    }
    let has = |prefix: &str| names.iter().filter(|n| n.starts_with(prefix)).count();
    assert_eq!(has("machine: deflections ×2000"), 1, "{names:?}");
    assert_eq!(has("contact, "), 2, "{names:?}");
    assert_eq!(has("ground surface, "), 2, "{names:?}");
    assert!(names.iter().any(|n| n.contains("×5000")), "{names:?}");
    assert!(names.contains(&"contact close-up".to_string()), "{names:?}");
}

/// A lesson's captions are in the recording at their own times, with the run's own
/// figures filled in (issue "Teach it", §2): the flagship's second caption quotes the
/// first pass's mean depth of both runs.
#[test]
fn the_captions_are_logged_at_their_times_with_the_runs_figures() {
    let sc = scene("paper-compare.toml", 0.35);
    let file = temp("captions.rrd");
    let modes = vec![Mode::Conventional, Mode::Vibratory];
    let streamed = record(&sc, &options(modes, Arc::default(), Pace::Max), &file);
    let store = load(&file);
    let text_c = rerun::TextDocument::descriptor_text().component;
    let captions = rows::<rerun::components::Text>(&store, "lesson", text_c);
    let times: Vec<f64> = captions.iter().map(|(t, _)| *t as f64 * 1e-9).collect();
    let expected: Vec<f64> = sc
        .captions
        .iter()
        .map(|c| c.t_s)
        .filter(|&t| t <= sc.t_end_s)
        .collect();
    assert_eq!(times.len(), expected.len(), "{times:?}");
    for (t, e) in times.iter().zip(&expected) {
        assert!((t - e).abs() < 1e-9, "{times:?} against {expected:?}");
    }
    let second = captions[1].1[0].as_str();
    let depth = |m: usize| format!("{:.3}", streamed.metrics[m].passes[0].mean_depth_um);
    assert!(
        second.contains(&format!(
            "conventional {}, vibratory {}",
            depth(0),
            depth(1)
        )),
        "{second}"
    );
    assert!(!second.contains('{'), "{second}");
}

#[test]
fn compare_mode_records_both_machines_and_the_running_relief() {
    let sc = scene("paper-compare.toml", 0.16);
    let file = temp("compare.rrd");
    let modes = vec![Mode::Conventional, Mode::Vibratory];
    let streamed = record(&sc, &options(modes, Arc::default(), Pace::Max), &file);
    assert_eq!(streamed.metrics.len(), 2);
    let store = load(&file);
    let names = entities(&store);
    for e in [
        "machine/conventional/spindle",
        "machine/vibratory/spindle",
        "plots/f_n/vibratory",
        "plots/beta",
    ] {
        assert!(names.contains(e), "missing {e}");
    }
    let beta = series(&store, "plots/beta");
    let last = beta.last().unwrap().1;
    let expected = streamed.metrics[1].mean_fn_n / streamed.metrics[0].mean_fn_n;
    assert!(
        (last - expected).abs() < 1e-3,
        "running β {last} vs {expected}"
    );
    assert_eq!(
        series(&store, "plots/z_rel/conventional").len(),
        series(&store, "plots/z_rel/vibratory").len()
    );
}

#[test]
fn an_interrupted_run_leaves_a_recording_that_decodes() {
    let sc = scene("paper-conventional.toml", 1.0);
    let file = temp("interrupted.rrd");
    let stop = Arc::new(AtomicBool::new(false));
    let opts = options(
        vec![Mode::Conventional],
        Arc::clone(&stop),
        Pace::Speed(1.0),
    );
    let stopper = std::thread::spawn(move || {
        std::thread::sleep(std::time::Duration::from_millis(150));
        stop.store(true, Ordering::Relaxed);
    });
    let streamed = record(&sc, &opts, &file);
    stopper.join().unwrap();
    let t = streamed.interrupted_at_s.expect("the run was stopped");
    assert!(t > 0.0 && t < 1.0);
    let store = load(&file);
    let f_n = series(&store, "plots/f_n/conventional");
    assert!(!f_n.is_empty());
    assert!(f_n.last().unwrap().0 <= t + 1e-9);
    assert!(verify(&file));
}

/// The pinned viewer's CLI, if installed (CI installs it into .venv).
fn rerun_cli() -> Option<PathBuf> {
    let venv = root().join(".venv/bin/rerun");
    if venv.exists() {
        return Some(venv);
    }
    Command::new("rerun")
        .arg("--version")
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|_| "rerun".into())
}

/// `rerun rrd verify` of the pinned CLI passes on `file`.
fn cli_verifies(cli: &Path, file: &Path) -> bool {
    Command::new(cli)
        .args(["rrd", "verify"])
        .arg(file)
        .env("RERUN_ANALYTICS", "off")
        .status()
        .is_ok_and(|s| s.success())
}

/// The recording reads back whole: its header, its footer and every message, by the
/// check `vibrogrind view` makes; and by the pinned CLI's `rrd verify` too where it is
/// installed (the test below needs it, and CI runs it).
fn verify(file: &Path) -> bool {
    let ours = viz::Saved::read(file).is_ok();
    ours && rerun_cli().is_none_or(|cli| cli_verifies(&cli, file))
}

#[test]
#[ignore = "needs the pinned rerun CLI (rerun-sdk==0.36.3 in .venv, which .ci/run installs); run with --ignored"]
fn the_pinned_rerun_cli_verifies_a_compare_recording() {
    let cli = rerun_cli().expect(
        "the pinned rerun CLI: python3 -m venv .venv && .venv/bin/pip install rerun-sdk==0.36.3",
    );
    let version = Command::new(&cli).arg("--version").output().unwrap();
    let version = String::from_utf8_lossy(&version.stdout);
    assert!(
        version.contains("0.36.3"),
        "{} is not the pinned 0.36.3: {version}",
        cli.display()
    );
    let sc = scene("paper-compare.toml", 0.05);
    let file = temp("verify.rrd");
    record(
        &sc,
        &options(
            vec![Mode::Conventional, Mode::Vibratory],
            Arc::default(),
            Pace::Max,
        ),
        &file,
    );
    assert!(
        cli_verifies(&cli, &file),
        "rerun rrd verify failed on {}",
        file.display()
    );
    // A file cut short is refused: the check can fail.
    let bytes = std::fs::read(&file).unwrap();
    let cut = temp("verify-cut.rrd");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    assert!(
        !cli_verifies(&cli, &cut),
        "a recording cut in half verified"
    );
}

#[test]
fn without_a_viewer_the_run_says_so_in_one_line_and_saves_the_recording() {
    let dir = temp("fallback");
    // Each run numbers its own recording: start from none.
    let _ = std::fs::remove_dir_all(dir.join("recordings"));
    std::fs::create_dir_all(dir.join("scenes")).unwrap();
    let scene_file = dir.join("scenes/short.toml");
    std::fs::write(
        &scene_file,
        format!(
            "extends = \"{}\"\nt_end_s = 0.02\n",
            root().join("scenes/paper-compare.toml").display()
        ),
    )
    .unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_vibrogrind"))
        .args([
            "run",
            "scenes/short.toml",
            "--connect",
            "rerun+http://127.0.0.1:9/proxy",
        ])
        .current_dir(&dir)
        .output()
        .unwrap();
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(out.status.success(), "{err}");
    let hint: Vec<&str> = err
        .lines()
        .filter(|l| l.contains("pip install rerun-sdk==0.36.3"))
        .collect();
    assert_eq!(hint.len(), 1, "{err}");
    assert!(hint[0].contains("recordings/short-0001.rrd"), "{err}");
    let saved = dir.join("recordings/short-0001.rrd");
    assert!(!series(&load(&saved), "plots/f_n/vibratory").is_empty());
}

/// SIGTERM (a batch system ending the job, `kill`) ends a run like Ctrl-C: the
/// recording is finished and verifies, and the exit status says it was interrupted.
#[test]
fn sigterm_to_a_saving_run_leaves_a_recording_that_verifies() {
    let file = temp("sigterm.rrd");
    let _ = std::fs::remove_file(&file);
    // Long enough (30 s simulated, several seconds of wall time) not to end first.
    let scene_file = temp("sigterm.toml");
    std::fs::write(
        &scene_file,
        format!(
            "extends = \"{}\"\nt_end_s = 30.0\n",
            root().join("scenes/paper-compare.toml").display()
        ),
    )
    .unwrap();
    let child = Command::new(env!("CARGO_BIN_EXE_vibrogrind"))
        .arg("run")
        .arg(&scene_file)
        .arg("--save")
        .arg(&file)
        .stdin(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Wait for the run to be under way: its file exists and grows.
    let start = std::time::Instant::now();
    while std::fs::metadata(&file).map_or(0, |m| m.len()) < 10_000 {
        assert!(start.elapsed().as_secs() < 30, "the run did not start");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let killed = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{err}");
    assert!(err.contains("interrupted"), "{err}");
    assert!(
        verify(&file),
        "rerun rrd verify failed on {}",
        file.display()
    );
    assert!(!series(&load(&file), "plots/f_n/conventional").is_empty());
}

/// A "viewer" that accepts the connection and never answers: the run does not wait
/// for it. It ends with exit 0, one warning about the viewer, its metrics, and a file
/// copy that verifies.
#[test]
fn a_stalled_viewer_never_holds_up_the_run_or_its_copy() {
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let port = listener.local_addr().unwrap().port();
    std::thread::spawn(move || {
        let mut held = Vec::new();
        for stream in listener.incoming().flatten() {
            held.push(stream);
        }
    });
    let dir = temp("stalled");
    let _ = std::fs::remove_dir_all(dir.join("recordings"));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("short.toml"),
        format!(
            "extends = \"{}\"\nt_end_s = 0.3\n",
            root().join("scenes/paper-compare.toml").display()
        ),
    )
    .unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_vibrogrind"))
        .args([
            "run",
            "short.toml",
            "--speed",
            "max",
            "--no-controls",
            "--connect",
        ])
        .arg(format!("rerun+http://127.0.0.1:{port}/proxy"))
        .current_dir(&dir)
        .stdin(std::process::Stdio::null())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert_eq!(err.matches("viewer").count(), 1, "{err}");
    assert!(err.contains("conventional: mean F_n"), "{err}");
    let copy = dir.join("recordings/short-0001.rrd");
    assert!(
        verify(&copy),
        "rerun rrd verify failed on {}",
        copy.display()
    );
    assert!(!series(&load(&copy), "plots/f_n/vibratory").is_empty());
}

/// After a live switch the plots' legends name the run as it now is: the static
/// series names (which every 50 ms window shows) are the run's name with the switch,
/// not the mode's alone (issue 35: the legends still said "conventional").
#[test]
fn the_legends_name_a_live_switch() {
    let sc = scene("lesson-switch-on-vibration.toml", 1.0);
    let file = temp("switch.rrd");
    record(
        &sc,
        &options(vec![Mode::Conventional], Arc::default(), Pace::Max),
        &file,
    );
    let store = load(&file);
    let names_c = rerun::SeriesLines::descriptor_names().component;
    for entity in ["plots/f_n/conventional", "plots/z_rel_dynamic/conventional"] {
        let mut names: Vec<(rerun::log::RowId, String)> = Vec::new();
        for chunk in store.iter_physical_chunks() {
            if !chunk.is_static()
                || chunk.entity_path().to_string().trim_start_matches('/') != entity
            {
                continue;
            }
            for (id, row) in chunk
                .row_ids()
                .zip(chunk.iter_component::<rerun::components::Name>(names_c))
            {
                names.extend(row.iter().map(|n| (id, n.as_str().to_string())));
            }
        }
        names.sort();
        let last = names.last().map(|n| n.1.clone()).unwrap_or_default();
        assert!(
            last.starts_with("conventional, vibration on from 0.9 s – "),
            "{entity}: {names:?}"
        );
    }
}

/// The last row of component `component` (of type `C`) logged at `entity`.
fn last_row<C: rerun::Component + Clone>(
    store: &ChunkStore,
    entity: &str,
    component: rerun::ComponentIdentifier,
) -> Vec<C> {
    rows(store, entity, component)
        .pop()
        .map(|r| r.1)
        .unwrap_or_default()
}

fn floats(t: &rerun::components::TensorData) -> Vec<f64> {
    match &t.0.buffer {
        rerun::datatypes::TensorBuffer::F32(v) => v.iter().map(|&x| f64::from(x)).collect(),
        rerun::datatypes::TensorBuffer::F64(v) => v.to_vec(),
        other => panic!("unexpected tensor buffer {other:?}"),
    }
}

/// Every recording holds what the run rings at (issue "Chatter where it happens"):
/// each pass's spectrum of z_rel as a bar chart on a frequency axis in Hz, whose
/// largest line is the pass's `dominant_frequency_hz`; the chatter predicted at the
/// pass's own depth marked; the live window's spectrum; and a verdict per pass.
#[test]
fn a_recording_holds_the_spectra_of_each_pass_and_a_verdict_lane() {
    let mut sc = scene("what-if-low-bearing-damping.toml", 0.9);
    sc.mode = Mode::Conventional;
    sc.compare = false;
    let file = temp("spectra.rrd");
    let streamed = record(
        &sc,
        &options(vec![Mode::Conventional], Arc::default(), Pace::Max),
        &file,
    );
    let store = load(&file);
    let names = entities(&store);
    for e in [
        "spectrum/pass/z_rel/conventional/spectrum",
        "spectrum/pass/z_rel/conventional/wheel",
        "spectrum/pass/z_rel/conventional/chatter",
        "spectrum/pass/f_n/conventional/spectrum",
        "spectrum/live/z_rel/conventional/spectrum",
        "spectrum/key",
        "verdict/conventional",
    ] {
        assert!(names.contains(e), "missing {e} in {names:?}");
    }
    let values_c = rerun::BarChart::descriptor_values().component;
    let abscissa_c = rerun::BarChart::descriptor_abscissa().component;
    let widths_c = rerun::BarChart::descriptor_widths().component;
    let entity = "spectrum/pass/z_rel/conventional/spectrum";
    let values = floats(&last_row::<rerun::components::TensorData>(&store, entity, values_c)[0]);
    let abscissa =
        floats(&last_row::<rerun::components::TensorData>(&store, entity, abscissa_c)[0]);
    let widths = last_row::<rerun::components::Length>(&store, entity, widths_c);
    assert_eq!(values.len(), abscissa.len());
    // Bars are centred on their bins: the left edge plus half the width is the bin.
    let bin = f64::from(widths[0].0.0);
    let centres: Vec<f64> = abscissa.iter().map(|a| a + 0.5 * bin).collect();
    assert!(centres[0].abs() < 1e-3 && (centres[1] - bin).abs() < 1e-3);
    let (k, _) = values
        .iter()
        .enumerate()
        .filter(|(i, _)| centres[*i] > 5.0)
        .max_by(|a, b| a.1.total_cmp(b.1))
        .unwrap();
    // The last pass (the run ends with pass 5).
    let m = &streamed.metrics[0];
    let last_full = m.passes.last().unwrap();
    assert_eq!(last_full.pass, 5);
    let dominant = last_full.dominant_frequency_hz.unwrap();
    assert!(
        dominant > 280.0 && (centres[k] - dominant).abs() <= bin,
        "largest bar at {} Hz, the pass's dominant line at {dominant} Hz",
        centres[k]
    );
    // The chatter mark is the analysis at the pass's own depth.
    let mark = floats(
        &last_row::<rerun::components::TensorData>(
            &store,
            "spectrum/pass/z_rel/conventional/chatter",
            abscissa_c,
        )[0],
    );
    let a = vibrogrind::analysis::stability::at_depth(
        &sc,
        Mode::Conventional,
        last_full.mean_depth_um * 1e-6,
    )
    .unwrap();
    assert!(
        (mark[0] + 2.5 - a.chatter_frequency_hz).abs() < 1e-3,
        "mark at {} Hz, root at {} Hz",
        mark[0] + 2.5,
        a.chatter_frequency_hz
    );
    let verdict = last_row::<rerun::components::Text>(
        &store,
        "verdict/conventional",
        rerun::StateChange::descriptor_state().component,
    );
    assert!(
        verdict[0].as_str().starts_with("chatter grows ×")
            || verdict[0].as_str().starts_with("contact lost"),
        "{:?}",
        verdict[0].as_str()
    );
}

/// A plain run never overwrites an earlier run's recording: each gets a file of its
/// own, the path is printed, and `<scene>-latest.rrd` is the newest (issue "Rough
/// edges", §5). `--save FILE` writes exactly FILE.
#[test]
fn each_headless_run_keeps_a_recording_of_its_own() {
    let dir = temp("numbered");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("scenes")).unwrap();
    std::fs::write(
        dir.join("scenes/short.toml"),
        format!(
            "extends = \"{}\"\nt_end_s = 0.02\n",
            root().join("scenes/paper-conventional.toml").display()
        ),
    )
    .unwrap();
    let run = |extra: &[&str]| {
        let out = Command::new(env!("CARGO_BIN_EXE_vibrogrind"))
            .args(["run", "scenes/short.toml", "--headless"])
            .args(extra)
            .current_dir(&dir)
            .output()
            .unwrap();
        let err = String::from_utf8(out.stderr).unwrap();
        assert!(out.status.success(), "{err}");
        err
    };
    let first = run(&[]);
    let second = run(&[]);
    assert!(first.contains("recordings/short-0001.rrd"), "{first}");
    assert!(second.contains("recordings/short-0002.rrd"), "{second}");
    let (a, b) = (
        dir.join("recordings/short-0001.rrd"),
        dir.join("recordings/short-0002.rrd"),
    );
    assert!(verify(&a) && verify(&b));
    let latest = dir.join("recordings/short-latest.rrd");
    assert_eq!(
        std::fs::read(&latest).unwrap(),
        std::fs::read(&b).unwrap(),
        "latest is the newest"
    );
    // --save writes exactly the file asked for, numbering nothing.
    let file = dir.join("mine.rrd");
    let _ = Command::new(env!("CARGO_BIN_EXE_vibrogrind"))
        .args(["run", "scenes/short.toml", "--save"])
        .arg(&file)
        .current_dir(&dir)
        .output()
        .unwrap();
    assert!(verify(&file));
    assert!(!dir.join("recordings/short-0003.rrd").exists());
}
