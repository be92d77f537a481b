//! `bench --work-precision`: each setting's error against the reference falls at the
//! method's order, the reference is far finer than any setting, and the diagram is
//! written as CSV and SVG.

// Tests may unwrap: a failure is the test failing.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::process::Command;

use common::root;
use vibrogrind::analysis::work_precision::{self, ADAPTIVE_RTOLS, FIXED_STEPS_S};
use vibrogrind::scene::{Method, Solver};
use vibrogrind::sim;

const ENTRY: &str = "tests/fixtures/work-precision/paper-vibratory-entry.toml";
const PASS_START: &str = "tests/fixtures/work-precision/paper-conventional-pass-start.toml";

fn fixed(step_s: f64) -> Solver {
    Solver {
        method: Method::Fixed,
        step_s,
        rtol: 1e-6,
        atol: 1e-12,
    }
}

/// DOPRI5 is 5th order: halving the step divides the error by about 32 (here at
/// least 24, on the entry into the cut, where the paper runs' largest error is), and
/// the reference's own error bound lies far under the finest setting's error.
#[test]
fn the_errors_fall_at_fifth_order_and_the_reference_is_far_finer() {
    let scene = sim::load(&root().join(ENTRY)).unwrap();
    let wp = work_precision::measure(&scene, &[fixed(2e-4), fixed(1e-4), fixed(5e-5)], 1).unwrap();
    let errors: Vec<f64> = wp.points.iter().map(|p| p.error_z_rel_um).collect();
    for w in errors.windows(2) {
        let ratio = w[0] / w[1];
        assert!((24.0..48.0).contains(&ratio), "{errors:?}");
    }
    assert!(
        wp.reference_check_um < 1e-3 * errors[2],
        "{} against {errors:?}",
        wp.reference_check_um
    );
    // Each run's work is its own: halving the step doubles the evaluations.
    let evaluations: Vec<u64> = wp.points.iter().map(|p| p.rhs_evaluations).collect();
    assert!(
        evaluations.windows(2).all(|w| w[1] > w[0] * 19 / 10),
        "{evaluations:?}"
    );
    assert!(
        wp.points
            .iter()
            .all(|p| p.failed.is_none() && p.wall_s > 0.0)
    );
    // The error in time: a window per 5 ms of the run, the largest of them the run's.
    for p in &wp.points {
        assert_eq!(p.error_in_time_um.len(), 10);
        let largest = p.error_in_time_um.iter().copied().fold(0.0, f64::max);
        assert_eq!(largest, p.error_z_rel_um);
    }
}

/// A fixed step's error is made where a pass starts (the set depth steps there and
/// the machine rings) and decays after it: in the 5 ms after the pass start at
/// 0.15 s it is far larger than in the 5 ms before, and it has fallen again 40 ms on.
#[test]
fn a_fixed_steps_error_is_made_at_the_pass_start_and_decays_after_it() {
    let scene = sim::load(&root().join(PASS_START)).unwrap();
    let wp = work_precision::measure(&scene, &[fixed(3e-4), fixed(1.5e-4)], 1).unwrap();
    assert_eq!(wp.pass_starts_s.len(), 1, "{:?}", wp.pass_starts_s);
    assert!((wp.pass_starts_s[0] - 0.15).abs() < 1e-9);
    let at = |t: f64| (t / work_precision::ERROR_WINDOW_S).floor() as usize;
    for p in &wp.points {
        let e = &p.error_in_time_um;
        let (before, after, later) = (e[at(0.147)], e[at(0.152)], e[at(0.192)]);
        assert!(after > 100.0 * before, "{}: {e:?}", p.step_s);
        assert!(after > 2.0 * later, "{}: {e:?}", p.step_s);
    }
}

/// The command writes a row per setting and both charts, each with both families and
/// the goals drawn in, and each run's error in time with its chart.
#[test]
fn the_command_writes_the_table_and_both_charts() {
    let out = std::env::temp_dir().join("vibrogrind-tests/work-precision");
    let _ = std::fs::remove_dir_all(&out);
    let status = Command::new(env!("CARGO_BIN_EXE_vibrogrind"))
        .current_dir(root())
        .args(["bench", ENTRY, "--repeat", "1", "--work-precision"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(status.status.success(), "{status:?}");
    let csv = std::fs::read_to_string(out.join("paper-vibratory-entry.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    assert_eq!(
        rows.len(),
        FIXED_STEPS_S.len() + ADAPTIVE_RTOLS.len(),
        "{csv}"
    );
    // The last column, why a run failed, is empty on every row.
    assert!(rows.iter().all(|r| r.ends_with(',')), "{csv}");
    for (file, marks) in [
        (
            "paper-vibratory-entry-wall.svg",
            &["200× real time", "20× real time"][..],
        ),
        (
            "paper-vibratory-entry-evaluations.svg",
            &["evaluations"][..],
        ),
    ] {
        let svg = std::fs::read_to_string(out.join(file)).unwrap();
        for mark in [
            "DOPRI5 fixed steps",
            "DOPRI5 adaptive",
            "1e-4 µm: accurate",
            "1e-7 µm: reference",
        ]
        .iter()
        .chain(marks)
        {
            assert!(svg.contains(mark), "{file} has no {mark}");
        }
        assert_eq!(svg.matches("<polyline").count(), 4, "{file}");
    }
    // The error in time: a row per 5 ms window, a column per setting, and its chart
    // with the four fixed steps, the adaptive tolerance and the goal.
    let in_time =
        std::fs::read_to_string(out.join("paper-vibratory-entry-error-in-time.csv")).unwrap();
    let mut lines = in_time.lines();
    let header = lines.next().unwrap();
    assert_eq!(
        header.split(',').count(),
        1 + FIXED_STEPS_S.len() + ADAPTIVE_RTOLS.len(),
        "{header}"
    );
    assert!(header.contains("fixed_1.5e-4_s_um") && header.contains("adaptive_rtol_1e-5_um"));
    assert_eq!(lines.count(), 10, "{in_time}");
    let svg = std::fs::read_to_string(out.join("paper-vibratory-entry-error-in-time.svg")).unwrap();
    for mark in [
        "fixed 3e-4 s",
        "fixed 1.5e-4 s (accurate)",
        "fixed 1e-4 s (paper)",
        "fixed 4e-5 s (reference)",
        "adaptive rtol 1e-5",
        "1e-4 µm: accurate",
    ] {
        assert!(svg.contains(mark), "the error in time has no {mark}");
    }
    assert_eq!(svg.matches("<polyline").count(), 6);
}
