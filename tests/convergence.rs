//! The paper runs converge under refinement, at pass starts too, and the surface
//! history keeps both sides of its jumps (the "trustworthy numbers" issue).
//!
//! Before the history knew its discontinuities, a finer step moved the answer away
//! from the converged one: the read one pass back from the first pass start took the
//! initial function (ζ = 0) instead of the surface's right-hand value, each pass
//! start's jump in ζ was smeared by interpolation across it, and F_n read zero on
//! both sides of every pass start from 0.3 s on.

// Tests may unwrap: a failure is the test failing.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{samples, scene};
use vibrogrind::analysis::convergence::{self, Convergence, QuantityConvergence};
use vibrogrind::scene::{Method, Mode};
use vibrogrind::sim::{self, Sample};

fn get<'a>(c: &'a Convergence, name: &str) -> &'a QuantityConvergence {
    c.quantities
        .iter()
        .find(|q| q.quantity == name)
        .unwrap_or_else(|| panic!("no {name} in {c:?}"))
}

/// h, h/2, h/4 at the paper's step: the successive differences of the pointwise
/// quantities fall at the method's 5th order (2^5 = 32; at least 24 over the run),
/// and at least 0.8 · 2^5 in the windows around every pass start (20.3 on the
/// vibratory run before the first step after a jump sampled the surface inside it).
#[test]
fn paper_runs_converge_at_fifth_order_under_step_halving() {
    for name in ["paper-conventional.toml", "paper-vibratory.toml"] {
        let c = convergence::study(&scene(name), None).unwrap();
        assert!(c.converging, "{name}: {c:?}");
        assert_eq!(c.levels[2].step_s, 2.5e-5);
        for q in ["z_rel_um", "f_n_n", "depth_um"] {
            let q = get(&c, q);
            assert!(q.ratio >= 24.0, "{name}: {q:?}");
            let at_starts = q.lowest_ratio_at_pass_starts.unwrap();
            assert!(at_starts >= 25.6, "{name}: {q:?}");
        }
        // The paper's step is good to about 1e-5 µm in the relative motion.
        let z = get(&c, "z_rel_um");
        assert!(z.error_estimate.unwrap() < 2e-5, "{name}: {z:?}");
    }
}

/// The contact filter's window is cut short over the last l_c/v0 of each pass: a kink
/// in the surface met, located as an event and stepped onto. The pass starts then
/// converge at a ratio of about 12 from the paper's step (6.0 before), the first
/// steps after them still short of the asymptotic range the finer two levels reach.
#[test]
fn the_contact_filter_steps_onto_the_shortening_of_its_window() {
    let sc = scene("what-if-contact-filter.toml");
    let c = convergence::study(&sc, None).unwrap();
    assert!(c.converging, "{c:?}");
    for q in ["z_rel_um", "f_n_n", "depth_um"] {
        let q = get(&c, q);
        assert!(q.ratio >= 24.0, "{q:?}");
        assert!(q.lowest_ratio_at_pass_starts.unwrap() >= 10.0, "{q:?}");
    }
}

/// rtol 1e-6, 1e-8, 1e-10: the differences fall, and the finest two agree to 1e-5 µm.
#[test]
fn adaptive_runs_converge_monotonically_as_the_tolerance_falls() {
    let mut sc = scene("paper-conventional.toml");
    sc.solver.method = Method::Adaptive;
    sc.solver.rtol = 1e-6;
    sc.solver.atol = 1e-12;
    let c = convergence::study(&sc, None).unwrap();
    assert_eq!(c.levels[2].rtol, Some(1e-10));
    for q in ["z_rel_um", "f_n_n", "depth_um"] {
        let q = get(&c, q);
        assert!(q.difference_2 < q.difference_1, "{q:?}");
    }
    let z = get(&c, "z_rel_um");
    assert!(z.difference_2 <= 1e-5, "{z:?}");
}

/// With a quarter of the bearing damping the run chatters and loses contact about
/// fifty times: each loss and regain is located and stepped onto, with steps graded
/// towards it, and the differences still fall. Near the events the contact law's
/// a^ε is weakly singular (docs/model.md §5), so the ratio there is lower than the
/// method's order.
#[test]
fn runs_that_lose_contact_converge_with_located_events() {
    let sc = scene("what-if-low-bearing-damping.toml");
    let run = sim::run(&sc, sc.mode, usize::MAX, |_| {}).unwrap();
    assert!(run.contact_events >= 20, "{run:?}");
    let c = convergence::study(&sc, None).unwrap();
    for q in ["z_rel_um", "f_n_n", "depth_um"] {
        let q = get(&c, q);
        assert!(q.ratio > 4.0, "{q:?}");
    }
    assert!(get(&c, "z_rel_um").difference_1 < 1e-4);
}

/// The converged conventional run keeps grinding through every pass start: about
/// 8.3 N before and 2.9 N after the one at 0.3 s (the independent check's figures).
/// Reading the initial function one pass back, as before, gave zero on both sides.
#[test]
fn every_pass_start_has_contact_on_both_sides() {
    let sc = scene("paper-conventional.toml");
    let s = samples(&sc, Mode::Conventional);
    for k in 1..=6 {
        let t = 0.15 * f64::from(k);
        let at: Vec<&Sample> = s.iter().filter(|s| (s.t_s - t).abs() < 1e-9).collect();
        assert_eq!(
            at.len(),
            2,
            "both sides of the pass start at {t} s are sampled"
        );
        let (before, after) = (at[0], at[1]);
        assert_eq!((before.pass, after.pass), (k - 1, k));
        assert!(
            before.f_n_n > 1.0 && after.f_n_n > 0.5,
            "{t} s: {} N, {} N",
            before.f_n_n,
            after.f_n_n
        );
        if k == 2 {
            assert!((before.f_n_n - 8.3).abs() < 0.1 && (after.f_n_n - 2.9).abs() < 0.1);
        }
    }
}

/// The surface the second pass meets at its start is the one the first pass left
/// just after t = 0 (ζ(0⁺) = 5 µm set minus the 1.6 µm first cut), not the uncut
/// stock before it.
#[test]
fn the_second_pass_starts_on_the_surface_the_first_pass_left() {
    let sc = scene("paper-conventional.toml");
    let s = samples(&sc, Mode::Conventional);
    let first = s.iter().find(|s| s.t_s == 0.0 && s.pass == 0).unwrap();
    let zeta_0 = first.surface_m;
    assert!((zeta_0 - 3.39e-6).abs() < 0.01e-6, "ζ(0+) = {zeta_0}");
    let start = s.iter().find(|s| s.pass == 1).expect("a second pass");
    // Spark-out: a = ζ(t − τ_p) − (deflections), ζ(t) = ζ(t − τ_p) − a.
    assert!(
        (start.surface_m + start.depth_m - zeta_0).abs() < 1e-12,
        "read {} m, left {} m",
        start.surface_m + start.depth_m,
        zeta_0
    );
}
