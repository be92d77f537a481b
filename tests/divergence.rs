//! A run that leaves the plausible is stopped with its time, its state and where to
//! look; it never ends as a success with non-finite figures. (Scene files cannot
//! reach this any more, their ranges refuse such values: the scenes here are edited
//! in code, past validation.)
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use vibrogrind::scene::Mode;
use vibrogrind::sim::{self, SimError};

#[test]
fn a_run_whose_force_runs_away_stops_with_its_state_and_a_suspect() {
    let mut sc = common::scene("paper-conventional.toml");
    sc.process.force_ratio = 100.0;
    let err = sim::run(&sc, Mode::Conventional, usize::MAX, |_| {}).unwrap_err();
    match &err {
        SimError::Diverged {
            t_s,
            state_norm,
            suspect,
            ..
        } => {
            assert!(*t_s > 0.0 && *t_s < sc.t_end_s, "{err}");
            assert!(state_norm.is_finite(), "{err}");
            assert_eq!(*suspect, "process.force_ratio");
        }
        other => panic!("{other:?}"),
    }
    let text = err.to_string();
    assert!(
        text.contains("largest coordinate") && !text.contains('\n'),
        "{text}"
    );
    // The scene file with the same value is refused before it runs.
    assert!(sc.validate().is_err());
}
