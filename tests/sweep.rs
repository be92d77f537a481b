//! Sweep plans and shards: the shipped plans load, every file in `tests/bad-sweeps/`
//! fails with the error its header promises, shards split a plan into disjoint parts
//! whose union is the plan, a killed shard resumes with only what is missing and the
//! same results, merge names missing and duplicate points, and the report's β map is
//! the engine's.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::root;
use vibrogrind::scene::Solver;
use vibrogrind::sweep::plan::{Design, Plan};
use vibrogrind::sweep::study::{self, Shard, StudyError, Table};

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir()
        .join("vibrogrind-tests/sweep")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A small grid plan of short runs in `dir`: 3 frequencies × 2 amplitudes, β.
fn small_plan(dir: &Path) -> PathBuf {
    let scene = dir.join("short.toml");
    std::fs::write(
        &scene,
        format!(
            "extends = \"{}\"\nt_end_s = 0.05\n",
            root().join("scenes/paper-vibratory.toml").display()
        ),
    )
    .unwrap();
    let plan = dir.join("plan.toml");
    std::fs::write(
        &plan,
        "base = \"short.toml\"\ncompute = [\"metrics\", \"pass_rms\", \"beta\"]\n\
         [[axes]]\npath = \"exciter.frequency_hz\"\nvalues = [100.0, 140.0, 200.0]\n\
         [[axes]]\npath = \"exciter.displacement_amplitude_um\"\nfrom = 5.0\nto = 15.0\nn = 2\n",
    )
    .unwrap();
    plan
}

#[test]
fn every_bad_plan_fails_with_its_promised_error_in_one_line() {
    let dir = root().join("tests/bad-sweeps");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert!(files.len() >= 10);
    for path in files {
        let text = std::fs::read_to_string(&path).unwrap();
        let header = |tag: &str| {
            text.lines()
                .find_map(|l| l.strip_prefix(tag))
                .map(|s| s.trim().to_string())
        };
        let expected = header("# error:").expect("a bad plan states its error");
        let err = Plan::load(&path)
            .expect_err("a bad plan must not load")
            .to_string();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        assert!(
            err.contains(&expected),
            "{name}: got «{err}», expected «{expected}»"
        );
        assert!(!err.contains('\n'), "{name}: «{err}»");
        if let Some(line) = header("# line:") {
            assert!(
                err.contains(&format!("{name}:{line}: ")),
                "{name}: «{err}» does not point at line {line}"
            );
        }
    }
}

#[test]
fn the_shipped_plans_load_and_expand_deterministically() {
    // The β map stays at the paper's step with the report's paper runs (its corner
    // cuts intermittently); the others name the `accurate` preset.
    for (name, points, solver) in [
        ("beta-map.toml", 56, Solver::PAPER),
        ("stability-work-speed.toml", 10, Solver::ACCURATE),
        ("monte-carlo-damping.toml", 200, Solver::ACCURATE),
    ] {
        let plan = Plan::load(&root().join("sweeps").join(name)).unwrap();
        assert_eq!(plan.base.solver, solver, "{name}");
        let a = plan.points();
        assert_eq!(a.len(), points, "{name}");
        assert_eq!(plan.points_len(), points, "{name}");
        assert_eq!(
            a,
            Plan::load(&root().join("sweeps").join(name))
                .unwrap()
                .points()
        );
        for p in a.iter().take(5) {
            plan.scene(p)
                .unwrap_or_else(|e| panic!("{name}: point {}: {e}", p.index));
        }
    }
}

/// Latin hypercube: each axis has exactly one point in each of its n
/// equal-probability strata; the sample mean of a normal axis is near its mean.
#[test]
fn a_latin_hypercube_stratifies_every_axis() {
    let plan = Plan::load(&root().join("sweeps/monte-carlo-damping.toml")).unwrap();
    assert!(matches!(plan.design, Design::LatinHypercube { n: 200, .. }));
    let points = plan.points();
    // Axis 0 is log-normal(mu, 0.2): its strata in ln space are those of a normal.
    let n = points.len();
    let mut ranks: Vec<usize> = (0..n).collect();
    ranks.sort_by(|&a, &b| points[a].values[0].total_cmp(&points[b].values[0]));
    let mut seen = vec![false; n];
    for &i in &ranks {
        // Φ((ln x − mu)/sigma) falls in stratum floor(n·Φ).
        let z = (points[i].values[0].ln() - 6.8248) / 0.2;
        let phi = 0.5 * (1.0 + erf(z / std::f64::consts::SQRT_2));
        let s = ((phi * n as f64) as usize).min(n - 1);
        assert!(!seen[s], "two points in stratum {s}");
        seen[s] = true;
    }
    let mean_k: f64 = points.iter().map(|p| p.values[2]).sum::<f64>() / n as f64;
    assert!((mean_k - 7.2e6).abs() < 0.01 * 7.2e6, "{mean_k}");
}

/// erf by Abramowitz & Stegun 7.1.26 (|error| < 1.5e-7), enough to find a stratum.
fn erf(x: f64) -> f64 {
    let t = 1.0 / (1.0 + 0.327_591_1 * x.abs());
    let y = 1.0
        - (((((1.061_405_429 * t - 1.453_152_027) * t) + 1.421_413_741) * t - 0.284_496_736) * t
            + 0.254_829_592)
            * t
            * (-x * x).exp();
    y.copysign(x)
}

#[test]
fn shards_are_disjoint_and_together_the_whole_plan() {
    let plan = Plan::load(&root().join("sweeps/beta-map.toml")).unwrap();
    let points = plan.points();
    for count in [1, 2, 3, 7, 100] {
        let mut owner = vec![None; points.len()];
        for index in 0..count {
            let shard = Shard::parse(&format!("{index}/{count}")).unwrap();
            for p in points.iter().filter(|p| shard.takes(p)) {
                assert!(owner[p.index].is_none(), "point {} in two shards", p.index);
                owner[p.index] = Some(index);
            }
        }
        assert!(
            owner.iter().all(Option::is_some),
            "{count} shards miss a point"
        );
    }
}

/// Where β is among the result columns.
fn beta_column() -> usize {
    study::RESULT_COLUMNS
        .iter()
        .position(|c| *c == "beta")
        .unwrap()
}

#[test]
fn sharded_runs_resume_and_merge_to_the_unsharded_table() {
    let dir = temp("resume");
    let plan = Plan::load(&small_plan(&dir)).unwrap();
    // The whole plan at once.
    let whole = dir.join("whole");
    let run = study::run_shard(&plan, Shard::WHOLE, &whole, None).unwrap();
    assert_eq!((run.points, run.ran, run.failed), (6, 6, 0));
    let reference = study::merge(&whole).unwrap();
    assert_eq!(reference.rows.len(), 6);
    assert!(
        reference
            .rows
            .iter()
            .all(|r| r.results[beta_column()].is_some_and(|b| b > 0.5 && b < 1.5))
    );
    assert!(
        reference
            .rows
            .iter()
            .all(|r| r.pass_rms_z_um.as_ref().is_some_and(|v| !v.is_empty()))
    );

    // Two shards; the second is "killed" after its first part: its part is deleted
    // and one row of another part removed, then it runs again.
    let sharded = dir.join("sharded");
    for i in 0..2 {
        study::run_shard(&plan, Shard { index: i, count: 2 }, &sharded, None).unwrap();
    }
    // Not complete without a shard: merge names the missing points.
    let part = std::fs::read_dir(sharded.join("parts"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.to_string_lossy().contains("shard-00001"))
        .unwrap();
    std::fs::remove_file(&part).unwrap();
    match study::merge(&sharded) {
        Err(StudyError::Missing { missing, list, .. }) => {
            assert_eq!(missing, 3);
            assert_eq!(list, "1, 3, 5");
        }
        other => panic!("{other:?}"),
    }
    // The resumed shard runs only what is missing.
    let again = study::run_shard(&plan, Shard { index: 1, count: 2 }, &sharded, None).unwrap();
    assert_eq!((again.already_done, again.ran), (0, 3));
    let again = study::run_shard(&plan, Shard { index: 1, count: 2 }, &sharded, None).unwrap();
    assert_eq!((again.already_done, again.ran), (3, 0));
    let merged = study::merge(&sharded).unwrap();
    // Identical to the unsharded run, bit for bit, except the wall times.
    let strip = |t: &Table| {
        t.rows
            .iter()
            .map(|r| study::Row {
                wall_s: 0.0,
                ..r.clone()
            })
            .collect::<Vec<_>>()
    };
    assert_eq!(strip(&merged), strip(&reference));

    // A part copied in twice is a duplicate, named.
    let first = std::fs::read_dir(sharded.join("parts"))
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    std::fs::copy(&first, sharded.join("parts/copy.parquet")).unwrap();
    assert!(matches!(
        study::merge(&sharded),
        Err(StudyError::Duplicate { .. })
    ));

    // Results of another plan in the same folder are refused.
    let other = Plan::load(&root().join("sweeps/beta-map.toml")).unwrap();
    assert!(matches!(
        study::run_shard(&other, Shard::WHOLE, &whole, None),
        Err(StudyError::OtherPlan { .. })
    ));
}

/// A point that fails (here a bad combination: the exciter step resolution) is a
/// row with its error, and the sweep goes on.
#[test]
fn a_failing_point_is_recorded_and_the_sweep_goes_on() {
    let dir = temp("failing");
    let scene = dir.join("short.toml");
    std::fs::write(
        &scene,
        format!(
            "extends = \"{}\"\nt_end_s = 0.02\n",
            root().join("scenes/paper-vibratory.toml").display()
        ),
    )
    .unwrap();
    let plan_file = dir.join("plan.toml");
    // 1900 Hz with a 1e-3 s step breaks h·2πf ≤ 1, which only the model's checks
    // (at run time) see; 140 Hz is fine.
    std::fs::write(
        &plan_file,
        "base = \"short.toml\"\nset = { \"solver.step_s\" = 1e-4 }\n[[axes]]\npath = \"exciter.frequency_hz\"\nvalues = [140.0, 1900.0]\n",
    )
    .unwrap();
    let plan = Plan::load(&plan_file).unwrap();
    let out = dir.join("out");
    let run = study::run_shard(&plan, Shard::WHOLE, &out, None).unwrap();
    assert_eq!((run.ran, run.failed), (2, 1));
    let table = study::merge(&out).unwrap();
    assert!(table.rows[0].error.is_none() && table.rows[0].results[0].is_some());
    let error = table.rows[1].error.as_deref().unwrap();
    assert!(error.contains("exciter.frequency_hz"), "{error}");
    assert!(table.rows[1].results.iter().all(Option::is_none));
}

/// The report's β map comes from the same engine and `sweeps/beta-map.toml`: its
/// values are those of the plan's points, bit for bit.
#[test]
fn the_reports_beta_map_is_the_shipped_plan() {
    let plan = Plan::load(&vibrogrind::reproduce::beta_map_plan(
        &root().join("scenes"),
    ))
    .unwrap();
    let points = plan.points();
    // Spot-check three points against direct runs of their scenes.
    for p in [&points[0], &points[27], &points[55]] {
        let rows = study::evaluate_points(&plan, std::slice::from_ref(p), None);
        let scene = plan.scene(p).unwrap();
        let vib = vibrogrind::jobs::Job::metrics(scene.clone(), scene.mode)
            .run()
            .unwrap()
            .metrics;
        let conv = vibrogrind::jobs::Job::metrics(
            common::scene("paper-conventional.toml"),
            vibrogrind::scene::Mode::Conventional,
        )
        .run()
        .unwrap()
        .metrics;
        assert_eq!(
            rows[0].results[beta_column()],
            Some(vib.beta_against(&conv)),
            "point {}",
            p.index
        );
    }
}

#[test]
fn the_command_line_runs_merges_plots_and_writes_a_slurm_job() {
    let dir = temp("cli");
    let plan = small_plan(&dir);
    let out = dir.join("out");
    let bin = env!("CARGO_BIN_EXE_vibrogrind");
    let run = |args: &[&str]| {
        let o = Command::new(bin).args(args).output().unwrap();
        let text = format!(
            "{}{}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        );
        (o.status.success(), text)
    };
    let (p, o) = (plan.to_str().unwrap(), out.to_str().unwrap());
    for shard in ["0/2", "1/2"] {
        let (ok, text) = run(&["sweep", p, "--out", o, "--shard", shard]);
        assert!(ok, "{text}");
        assert!(text.contains("3 run now (0 failed)"), "{text}");
    }
    let csv = dir.join("merged.csv");
    let (ok, text) = run(&["sweep", "merge", o, "--csv", csv.to_str().unwrap()]);
    assert!(ok, "{text}");
    assert!(
        text.contains("6 points, each once (6 ok, 0 failed)"),
        "{text}"
    );
    assert!(out.join("merged.parquet").exists());
    let csv_text = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(csv_text.lines().count(), 7);
    assert!(
        csv_text
            .starts_with("point,exciter.frequency_hz,exciter.displacement_amplitude_um,mean_fn_n")
    );
    let svg = dir.join("beta.svg");
    let (ok, text) = run(&[
        "sweep",
        "plot",
        o,
        "--x",
        "exciter.frequency_hz",
        "--y",
        "exciter.displacement_amplitude_um",
        "--value",
        "beta",
        "--out",
        svg.to_str().unwrap(),
    ]);
    assert!(ok, "{text}");
    assert!(std::fs::read_to_string(&svg).unwrap().contains("<svg"));
    #[cfg(feature = "viewer")]
    assert!(
        std::fs::metadata(svg.with_extension("rrd")).unwrap().len() > 1000,
        "{text}"
    );
    let (ok, text) = run(&[
        "sweep", "plot", o, "--x", "nope", "--y", "beta", "--value", "beta",
    ]);
    assert!(!ok && text.contains("no column `nope`"), "{text}");

    let cluster = dir.join("cluster");
    let (ok, text) = run(&[
        "sweep",
        "slurm",
        p,
        "--out",
        cluster.to_str().unwrap(),
        "--tasks",
        "4",
        "--time",
        "00:10:00",
    ]);
    assert!(ok, "{text}");
    assert!(
        text.contains("sbatch --parsable") && text.contains("--dependency=afterany:"),
        "{text}"
    );
    let script = std::fs::read_to_string(cluster.join("sweep.sbatch")).unwrap();
    assert!(
        script.contains("#SBATCH --array=0-3")
            && script.contains("--shard \"$SLURM_ARRAY_TASK_ID/4\""),
        "{script}"
    );
    assert!(script.contains("#SBATCH --time=00:10:00"));
    // The standalone plan gives the same points as the original.
    let standalone = Plan::load(&cluster.join("plan.toml")).unwrap();
    let original = Plan::load(&plan).unwrap();
    assert_eq!(standalone.points(), original.points());
    assert_eq!(standalone.fingerprint, original.fingerprint);
}

/// `compute = ["chatter"]` gives what the final pass rings at as the session's own
/// report of it does: the run's line at the predicted chatter frequency (here it has
/// grown out of the wheel's forced line and dominates) and no unexplained line.
#[test]
fn a_sweep_says_what_is_chatter_as_the_session_does() {
    let dir = temp("chatter");
    let plan_file = dir.join("plan.toml");
    std::fs::write(
        &plan_file,
        format!(
            "base = \"{}\"\ncompute = [\"metrics\", \"chatter\"]\n[[axes]]\npath = \"process.feed_m_per_min\"\nvalues = [10.0]\n",
            root().join("scenes/what-if-low-bearing-damping.toml").display()
        ),
    )
    .unwrap();
    let plan = Plan::load(&plan_file).unwrap();
    let out = dir.join("out");
    study::run_shard(&plan, Shard::WHOLE, &out, None).unwrap();
    let table = study::merge(&out).unwrap();
    let column = |name: &str| {
        let k = study::RESULT_COLUMNS
            .iter()
            .position(|c| *c == name)
            .unwrap();
        table.rows[0].results[k]
    };
    let scene = common::scene("what-if-low-bearing-damping.toml");
    let mut run = vibrogrind::session::reports(&scene, &[scene.mode], false, None, |_, _| {})
        .unwrap()
        .runs
        .remove(0);
    let last = run.passes.pop().unwrap();
    let line = last.chatter.unwrap();
    assert_eq!(
        column("final_pass_chatter_line_um"),
        Some(line.amplitude_um)
    );
    assert_eq!(column("final_pass_chatter_hz"), Some(line.frequency_hz));
    assert_eq!(column("mean_fn_n"), Some(run.metrics.mean_fn_n));
    // The final pass rings at the chatter, within 1/(2τ_p) of the root: no remark.
    let dominant = column("final_pass_dominant_frequency_hz").unwrap();
    assert!(
        (dominant - line.frequency_hz).abs() < 0.5 / 0.15,
        "{dominant}"
    );
    assert!(last.remark.is_none());
    assert_eq!(column("final_pass_unexplained_hz"), None);
}
