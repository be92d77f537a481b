//! Output that cannot be written: a closed pipe, a full device, a full disk under a
//! recording. Nothing panics, each failure is one line naming what and why, and
//! what was computed is still reported.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::io::Read;
use std::process::{Command, Stdio};

use common::root;

fn vibrogrind() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_vibrogrind"));
    c.current_dir(root());
    c
}

/// A reader that stops after a few bytes: the writer meets a broken pipe and ends
/// quietly with the status of SIGPIPE.
#[test]
fn a_closed_pipe_ends_the_output_quietly() {
    for args in [
        vec![
            "summary",
            "scenes/paper-conventional.toml",
            "--samples",
            "/dev/stdout",
        ],
        vec![
            "stability",
            "scenes/paper-conventional.toml",
            "--csv",
            "/dev/stdout",
        ],
    ] {
        let mut child = vibrogrind()
            .args(&args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut head = [0u8; 64];
        child.stdout.take().unwrap().read_exact(&mut head).unwrap();
        // The pipe closes here, with megabytes still to come.
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert_eq!(out.status.code(), Some(141), "{args:?}: {err}");
    }
}

#[test]
fn a_full_standard_output_is_one_line_naming_the_cause() {
    // Linux's /dev/full: every write fails with ENOSPC.
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .expect("/dev/full");
    for args in [
        vec!["check", "scenes/paper-conventional.toml"],
        vec!["summary", "scenes/paper-conventional.toml", "--json"],
        vec!["bench", "scenes/paper-conventional.toml", "--repeat", "1"],
    ] {
        let out = vibrogrind()
            .args(&args)
            .stdout(full.try_clone().unwrap())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
        assert!(
            err.contains("cannot write to standard output") && err.contains("No space left"),
            "{args:?}: {err}"
        );
    }
}

/// A recording onto a disk that fills up: the run still ends with its metrics, the
/// error names the file and the cause, and the part written is kept as `.partial`.
/// Needs a small tmpfs, which only root can mount.
#[cfg(feature = "viewer")]
#[test]
#[ignore = "needs root to mount a 256 KiB tmpfs (.ci/run runs it); run with --ignored"]
fn a_full_disk_under_a_recording_names_the_file_and_keeps_the_part() {
    let dir = std::env::temp_dir().join(format!("vibrogrind-full-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mounted = Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=256k", "tmpfs"])
        .arg(&dir)
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    assert!(
        mounted,
        "cannot mount a small tmpfs on {} (needs root)",
        dir.display()
    );
    let file = dir.join("run.rrd");
    let out = vibrogrind()
        .args(["run", "scenes/paper-compare.toml", "--save"])
        .arg(&file)
        .output()
        .unwrap();
    let _ = Command::new("umount").arg(&dir).status();
    let _ = std::fs::remove_dir(&dir);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(out.status.code(), Some(1), "{err}");
    let last = err.lines().last().unwrap_or_default();
    assert!(
        last.contains(&format!("cannot write {}", file.display()))
            && last.contains("No space left on device")
            && last.contains("run.rrd.partial"),
        "{err}"
    );
    // The metrics of the run were still reported.
    assert!(err.contains("conventional: mean F_n"), "{err}");
}

/// `bench --json` names its figures as `summary --json` does, where they exist.
#[test]
fn bench_json_uses_the_summary_key_names() {
    let out = vibrogrind()
        .args([
            "bench",
            "scenes/paper-conventional.toml",
            "--json",
            "--repeat",
            "1",
        ])
        .output()
        .unwrap();
    assert!(out.status.success());
    let bench: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let out = vibrogrind()
        .args(["summary", "scenes/paper-conventional.toml", "--json"])
        .output()
        .unwrap();
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in ["steps", "rhs_evaluations"] {
        assert!(bench[key].as_u64().is_some_and(|n| n > 0), "{key}: {bench}");
        assert_eq!(bench[key], summary[key], "{key}");
    }
    for key in ["wall_s", "realtime_factor", "ns_per_rhs_evaluation"] {
        assert!(
            bench[key].as_f64().is_some_and(|v| v > 0.0),
            "{key}: {bench}"
        );
    }
}

/// `summary --json` says which model options (docs/model.md §9) the run used, with
/// or without `--compare`.
#[test]
fn summary_json_names_the_model_options() {
    for extra in [None, Some("--compare")] {
        let mut args = vec!["summary", "scenes/what-if-contact-filter.toml", "--json"];
        args.extend(extra);
        let out = vibrogrind().args(&args).output().unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let o = &v["model_options"];
        assert_eq!(o["contact_filter"], "uniform", "{args:?}: {v}");
        assert_eq!(o["exciter_reaction_on_table"], false);
        assert_eq!(o["gyroscopic_form"], "paper");
    }
}

/// `summary --samples FILE.parquet` writes the same columns and values as the CSV.
#[test]
fn samples_go_to_parquet_with_the_csv_columns() {
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
    let dir = std::env::temp_dir().join("vibrogrind-tests/samples");
    std::fs::create_dir_all(&dir).unwrap();
    let (csv, pq) = (dir.join("run.csv"), dir.join("run.parquet"));
    for file in [&csv, &pq] {
        let out = vibrogrind()
            .args(["summary", "scenes/paper-vibratory.toml", "--samples"])
            .arg(file)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    let reader = ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(&pq).unwrap())
        .unwrap()
        .build()
        .unwrap();
    let mut n = 0;
    for batch in reader {
        let batch = batch.unwrap();
        let names: Vec<String> = batch
            .schema()
            .fields()
            .iter()
            .map(|f| f.name().clone())
            .collect();
        assert_eq!(names, header);
        for (c, name) in header.iter().enumerate() {
            let column = batch
                .column_by_name(name)
                .unwrap()
                .as_any()
                .downcast_ref::<arrow_array::Float64Array>()
                .unwrap();
            for (i, v) in column.values().iter().enumerate() {
                assert_eq!(*v, rows[n + i][c], "{name}, row {}", n + i);
            }
        }
        n += batch.num_rows();
    }
    assert_eq!(n, rows.len());
    assert!(n > 10_000, "{n} rows");
}

/// A scene whose work takes more than a second: the paper's process for 80 s.
fn long_scene() -> std::path::PathBuf {
    let dir = std::env::temp_dir().join("vibrogrind-tests/long");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("long.toml");
    std::fs::write(
        &path,
        format!(
            "extends = \"{}\"\nt_end_s = 80.0\n",
            root().join("scenes/paper-conventional.toml").display()
        ),
    )
    .unwrap();
    path
}

/// Long work says how far it has got on a terminal, and nothing extra in a pipe:
/// piped JSON stays clean.
#[test]
fn a_progress_bar_shows_on_a_terminal_and_never_in_a_pipe() {
    let scene = long_scene();
    let out = vibrogrind()
        .args(["summary", "--json"])
        .arg(&scene)
        .output()
        .unwrap();
    assert!(out.status.success());
    assert!(
        out.stderr.is_empty(),
        "stderr in a pipe: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["sim_time_s"].as_f64().unwrap() > 79.9);
    // Under a pseudo-terminal (util-linux's `script`), the bar is drawn.
    let command = format!(
        "{} summary {} --json > /dev/null",
        env!("CARGO_BIN_EXE_vibrogrind"),
        scene.display()
    );
    let tty = Command::new("script")
        .args(["-qfec", &command, "/dev/null"])
        .output()
        .expect("util-linux's script");
    let shown = String::from_utf8_lossy(&tty.stdout);
    assert!(tty.status.success(), "{shown}");
    assert!(
        shown.contains("of 80 s simulated") && shown.contains("left"),
        "no bar on a terminal: {shown}"
    );
}

/// A scene with `compare = true` is summarised in both modes, as the viewer runs
/// it; `--mode` picks one.
#[test]
fn summary_honours_a_compare_scene() {
    let out = vibrogrind()
        .args(["summary", "scenes/lesson-passes-in-phase.toml", "--json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["beta"].is_f64(), "{v}");
    assert_eq!(v["conventional"]["mode"], "conventional");
    assert_eq!(v["vibratory"]["mode"], "vibratory");
    let one = vibrogrind()
        .args([
            "summary",
            "scenes/lesson-passes-in-phase.toml",
            "--json",
            "--mode",
            "conventional",
        ])
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&one.stdout).unwrap();
    assert_eq!(v["mode"], "conventional");
    assert!(v.get("beta").is_none());
    // One run's samples only.
    let both = vibrogrind()
        .args([
            "summary",
            "scenes/lesson-passes-in-phase.toml",
            "--samples",
            "/dev/null",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&both.stderr);
    assert!(!both.status.success() && err.contains("--mode"), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
}
