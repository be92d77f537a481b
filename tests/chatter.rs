//! A run's chatter grows as the analysis says: the run's own line at the rightmost
//! root's frequency, fitted over each whole pass, grows from pass to pass by the gain
//! per pass the analysis gives at the last pass's depth, in spark-out (with and
//! without the wheel's unbalance) and in a steady cut. The Hann-windowed peak of a
//! pass grows faster at first, because it mixes in the neighbouring roots 1/τ_p away,
//! which the entry into the cut seeded as strongly and which grow more slowly
//! (docs/model.md §8.8).
// Tests may unwrap: a failure is the test failing.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use vibrogrind::scene::{Mode, Scene};
use vibrogrind::session::{self, PassReport};

fn passes(sc: &Scene) -> Vec<PassReport> {
    session::reports(sc, &[Mode::Conventional], false, None, |_, _| {})
        .unwrap()
        .runs
        .remove(0)
        .passes
}

/// Each pass's chatter line's growth against the last pass's gain, less one, over
/// `passes`, where the wheel stayed in contact.
fn excess(reports: &[PassReport], passes: std::ops::RangeInclusive<usize>) -> Vec<(usize, f64)> {
    passes
        .filter(|&k| reports[k].metrics.out_of_contact_share == 0.0)
        .map(|k| {
            let growth = reports[k].chatter.unwrap().growth.unwrap();
            let gain = reports[k - 1].root().unwrap().gain_per_pass;
            (k, growth / gain - 1.0)
        })
        .collect()
}

fn paper(seconds: f64, unbalance: bool) -> Scene {
    let mut sc = common::scene("paper-conventional.toml");
    sc.t_end_s = seconds;
    if !unbalance {
        sc.wheel.eccentricity_um = 0.0;
    }
    sc
}

#[test]
fn the_chatter_line_grows_at_the_gain_in_spark_out() {
    for (unbalance, tolerance) in [(false, 0.01), (true, 0.015)] {
        let reports = passes(&paper(3.0, unbalance));
        let found = excess(&reports, 11..=18);
        assert!(found.len() >= 5, "{found:?}");
        for (k, e) in &found {
            assert!(
                e.abs() < tolerance,
                "unbalance {unbalance}, pass {k}: the line grows {:+.2} % off the gain",
                100.0 * e
            );
        }
        // The Hann peak of the same passes reads 3 % or more above the gain: the
        // neighbouring roots under its window.
        if !unbalance {
            for k in 11..=13 {
                let p = &reports[k].metrics;
                let before = &reports[k - 1].metrics;
                let hann = p.dominant_amplitude_um.unwrap() / before.dominant_amplitude_um.unwrap();
                let gain = reports[k - 1].root().unwrap().gain_per_pass;
                assert!(
                    hann / gain > 1.03,
                    "pass {k}: Hann ×{hann:.4} against ×{gain:.4}"
                );
            }
        }
    }
}

/// At a steady, shallow cut (0.15 µm set depth for ever, no unbalance) the line
/// grows at the gain to two parts in a thousand once the roots seeded at the entry
/// have sorted themselves out.
#[test]
fn the_chatter_line_grows_at_the_gain_in_a_steady_cut() {
    let mut sc = paper(6.0, false);
    sc.process.grinding_passes = 1000;
    sc.process.depth_of_cut_mm = 0.00015;
    let reports = passes(&sc);
    let found = excess(&reports, 30..=39);
    assert_eq!(found.len(), 10, "{found:?}");
    for (k, e) in &found {
        assert!(
            e.abs() < 0.002,
            "pass {k}: {:+.3} % off the gain",
            100.0 * e
        );
    }
}

/// `process.start = "steady_cut"` starts a run at the analysis's operating point:
/// the first pass already cuts the steady infeed's depth (a plunge's first pass cuts
/// a tenth of it), and the chatter line grows at the gain there, with and without the
/// wheel's unbalance: over passes 9 to 19, ×1.132 and ×1.152 per pass on average
/// against the gain's ×1.140. Pass by pass it scatters by up to ±12 %, as nothing but
/// the start's small remainders seeds it and the neighbouring roots beat with it.
#[test]
fn a_run_started_in_the_steady_cut_sits_at_the_operating_point() {
    use vibrogrind::analysis::stability;
    use vibrogrind::scene::Start;
    for unbalance in [false, true] {
        let mut sc = paper(3.0, unbalance);
        sc.process.start = Start::SteadyCut;
        sc.process.grinding_passes = 20;
        let a = stability::analyse(&sc, &Default::default()).unwrap();
        let reports = passes(&sc);
        let first_um = reports[0].metrics.mean_depth_um;
        assert!(
            (first_um / a.operating_depth_um - 1.0).abs() < 0.01,
            "unbalance {unbalance}: the first pass cut {first_um} µm, the operating point {} µm",
            a.operating_depth_um
        );
        assert!(
            reports
                .iter()
                .all(|r| r.metrics.out_of_contact_share == 0.0)
        );
        let line = |k: usize| reports[k].chatter.unwrap().amplitude_um;
        let mean_growth = (line(19) / line(9)).powf(0.1);
        assert!(
            (mean_growth / a.gain_per_pass - 1.0).abs() < 0.02,
            "unbalance {unbalance}: the line grows ×{mean_growth:.4} per pass over passes 9-19, the gain is ×{:.4}",
            a.gain_per_pass
        );
    }
}
