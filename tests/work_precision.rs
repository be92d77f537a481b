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
}

/// The command writes a row per setting and both charts, each with both families and
/// the goals drawn in.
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
}
