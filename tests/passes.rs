//! Reciprocating passes (`process.passes = "reciprocating"`, docs/model.md §9.5): the
//! table runs past each end of the workpiece, reverses there and cuts the other way,
//! meeting the surface of the pass before at the same place.

// Tests may unwrap: a failure is the test failing.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::scene;
use vibrogrind::model::dof;
use vibrogrind::scene::{Control, Event, Mode, PassPattern, Scene, SurfaceIndex};
use vibrogrind::sim::{Sample, Simulation};

const OVERRUN_MM: f64 = 10.0;

fn reciprocating(name: &str) -> Scene {
    let mut sc = scene(name);
    sc.process.passes = PassPattern::Reciprocating;
    sc.process.overrun_mm = Some(OVERRUN_MM);
    sc.process.surface = SurfaceIndex::Position;
    vibrogrind::sim::validate(&sc).unwrap();
    sc
}

/// The idle machine (no contact, no exciter) on a reciprocating table for `t_end_s`:
/// its scene and every sample.
fn idle(t_end_s: f64) -> (Scene, Vec<Sample>) {
    let mut sc = reciprocating("paper-conventional.toml");
    sc.process.in_contact = false;
    sc.t_end_s = t_end_s;
    let samples = common::samples(&sc, Mode::Conventional);
    (sc, samples)
}

/// The idle machine's table follows the stroke: it reaches −o and L + o at the
/// turning points, cruises at ±v0, each stroke takes (L + 3o)/v0 (the first, from
/// −o/2, (L + 2o)/v0), and every other pass runs the other way.
#[test]
fn the_table_reverses_in_the_overruns() {
    let (sc, samples) = idle(1.0);
    let (l, o) = (25e-3, OVERRUN_MM * 1e-3);
    let v0 = sc.process.feed_m_per_min / 60.0;
    let (lo, hi) = samples
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), s| {
            (lo.min(s.drive_m), hi.max(s.drive_m))
        });
    assert!((hi - (l + o)).abs() < 1e-12, "farthest {hi} m");
    assert!((lo + o).abs() < 1e-12, "nearest {lo} m");
    let mut starts = vec![0.0];
    for w in samples.windows(2) {
        if w[1].pass != w[0].pass {
            starts.push(w[1].t_s);
            assert_eq!(w[1].cut_direction, -w[0].cut_direction);
            // A pass starts at a turning point, the table standing still.
            assert_eq!(w[1].drive_m_per_s, 0.0);
        }
    }
    assert!(starts.len() >= 3, "passes started at {starts:?}");
    assert!((starts[1] - (l + 2.0 * o) / v0).abs() < 1e-12);
    for w in starts.windows(2).skip(1) {
        assert!((w[1] - w[0] - (l + 3.0 * o) / v0).abs() < 1e-12);
    }
    for s in &samples {
        if (-0.5 * o..=l + 0.5 * o).contains(&s.drive_m) {
            assert!(
                (s.drive_m_per_s - s.cut_direction * v0).abs() < 1e-12,
                "t = {} s: drive at {} m/s over the work",
                s.t_s,
                s.drive_m_per_s
            );
        }
    }
}

/// Newton's second law for the two tables of the idle machine along the feed: the
/// change of their momentum m1·ẋ1 + m2·ẋ2 from a forward cruise through the
/// reversal into the return cruise equals the impulse of the drive's spring and
/// damper, −k1·u1 − c1·u̇1, and of the guideway friction −c_f·ẋ1, the only forces
/// from outside them. Without the inertial load of the drive's acceleration the
/// deviation from the drive would not carry the momentum; with the friction of the
/// wrong sign the impulse would be off by c_f·Δx.
#[test]
fn the_reversal_conserves_the_tables_momentum() {
    let (sc, samples) = idle(0.6);
    let t = &sc.table;
    let m2 = sc.oscillating_table.m2_kg;
    let momentum = |s: &Sample| t.m1_kg * s.v[dof::U1] + m2 * s.v[dof::U2];
    let force = |s: &Sample| {
        let u1 = s.q[dof::U1] - s.drive_m;
        let u1_rate = s.v[dof::U1] - s.drive_m_per_s;
        -t.k1_n_per_m * u1 - t.c1_ns_per_m * u1_rate - t.friction_ns_per_m * s.v[dof::U1]
    };
    let span: Vec<&Sample> = samples
        .iter()
        .filter(|s| (0.1..=0.5).contains(&s.t_s))
        .collect();
    let mut impulse = 0.0;
    for w in span.windows(2) {
        impulse += 0.5 * (w[1].t_s - w[0].t_s) * (force(w[0]) + force(w[1]));
    }
    let (first, last) = (span[0], span[span.len() - 1]);
    let change = momentum(last) - momentum(first);
    let v0 = sc.process.feed_m_per_min / 60.0;
    let reversal = 2.0 * (t.m1_kg + m2) * v0;
    assert!(
        (change + reversal).abs() < 0.05 * reversal,
        "momentum changed by {change} N·s, the reversal is {reversal}"
    );
    assert!(
        (impulse - change).abs() < 1e-5 * reversal,
        "impulse {impulse} N·s against a momentum change of {change} N·s"
    );
}

/// The friction turns with the table: cruising each way the drive's spring holds
/// the grinder table against it, u1 = −c_f·v_d/k1 (the mean over a cruise, where
/// the table's own vibration averages out), of opposite signs.
#[test]
fn the_friction_turns_with_the_table() {
    let (sc, samples) = idle(0.6);
    let t = &sc.table;
    let v0 = sc.process.feed_m_per_min / 60.0;
    let l = 25e-3;
    let mean_u1 = |direction: f64| {
        let cruise: Vec<f64> = samples
            .iter()
            .filter(|s| {
                s.cut_direction == direction && s.t_s > 0.05 && (0.0..=l).contains(&s.drive_m)
            })
            .map(|s| s.q[dof::U1] - s.drive_m)
            .collect();
        assert!(cruise.len() > 100);
        cruise.iter().sum::<f64>() / cruise.len() as f64
    };
    let expected = -t.friction_ns_per_m * v0 / t.k1_n_per_m;
    for direction in [1.0, -1.0] {
        let u1 = mean_u1(direction);
        assert!(
            (u1 - direction * expected).abs() < 0.02 * expected.abs(),
            "cruising {direction:+}: u1 = {u1:e} m, expected {:e}",
            direction * expected
        );
    }
}

/// The return stroke meets the surface the forward stroke left at the same place:
/// the set depth is raised from 5 to 40 µm when the wheel is at 30 % of the
/// workpiece in the forward pass; in the spark-out return pass the wheel meets the
/// extra stock left before that place, so its force steps up where it passes 30 % of
/// the length again (not at 70 %, the same time into the pass). The step is found
/// as the best two-level fit of the return pass's force over the position.
#[test]
fn the_return_stroke_meets_the_forward_strokes_surface_where_it_was_cut() {
    let mut sc = reciprocating("paper-conventional.toml");
    let (l, o) = (25e-3, OVERRUN_MM * 1e-3);
    let v0 = sc.process.feed_m_per_min / 60.0;
    let x_step = 0.3 * l;
    sc.t_end_s = (l + 2.0 * o) / v0 + (l + 3.0 * o) / v0;
    sc.events = vec![Event::from_control(
        (x_step + 0.5 * o) / v0,
        Control::DepthOfCutMm(0.040),
    )];
    vibrogrind::sim::validate(&sc).unwrap();
    let samples = common::samples(&sc, Mode::Conventional);
    let mut back: Vec<(f64, f64)> = samples
        .iter()
        .filter(|s| s.pass == 1 && (2e-3..=l - 2e-3).contains(&s.along_m))
        .map(|s| (s.along_m, s.f_n_n))
        .collect();
    back.sort_by(|a, b| a.0.total_cmp(&b.0));
    let n = back.len();
    assert!(n > 1000);
    // The split that leaves the least unexplained: maximise Σ²/n over both sides.
    let mut prefix = vec![0.0];
    for p in &back {
        prefix.push(prefix[prefix.len() - 1] + p.1);
    }
    let explained = |k: usize| {
        let (left, right) = (prefix[k], prefix[n] - prefix[k]);
        left * left / k as f64 + right * right / (n - k) as f64
    };
    let split = (20..n - 20)
        .max_by(|&a, &b| explained(a).total_cmp(&explained(b)))
        .unwrap();
    let mean = |p: &[(f64, f64)]| p.iter().map(|p| p.1).sum::<f64>() / p.len() as f64;
    let (before, after) = (mean(&back[..split]), mean(&back[split..]));
    assert!(
        before > 1.1 * after && after > 0.0,
        "return pass: F_n {before} N before the step, {after} N after it"
    );
    let at = back[split].0;
    assert!(
        (at - x_step).abs() < 0.5e-3,
        "the force steps at {:.2} mm, the step was cut at {:.2} mm",
        at * 1e3,
        x_step * 1e3
    );
}

/// Past the workpiece's ends the cut runs out over the contact length: the force
/// falls without a jump from step to step, and is zero more than 2 mm (the contact
/// length of a 20 µm cut with this wheel) past either end.
#[test]
fn the_cut_runs_out_past_the_ends() {
    let mut sc = reciprocating("paper-vibratory.toml");
    sc.t_end_s = 0.6;
    let samples = common::samples(&sc, sc.mode);
    let l = 25e-3;
    let plateau = samples
        .iter()
        .filter(|s| (0.3 * l..=0.7 * l).contains(&s.along_m))
        .map(|s| s.f_n_n)
        .fold(0.0, f64::max);
    for s in &samples {
        if s.along_m < -2e-3 || s.along_m > l + 2e-3 {
            assert_eq!(s.f_n_n, 0.0, "t = {} s at {} m", s.t_s, s.along_m);
        }
    }
    let mut exits = 0;
    for w in samples.windows(2) {
        let near_end = [w[0].along_m, w[1].along_m]
            .iter()
            .any(|x| x.abs() < 2e-3 || (x - l).abs() < 2e-3);
        if near_end {
            exits += 1;
            let jump = (w[1].f_n_n - w[0].f_n_n).abs();
            assert!(
                jump < 0.25 * plateau,
                "t = {} s: F_n jumps by {jump} N of {plateau} N at the end",
                w[1].t_s
            );
        }
    }
    assert!(exits > 100);
}

/// The profile keeps what was cut: over the infeed pass and a return stroke the
/// volume below the stock equals ∫ a·|v_w| dt over the time the wheel is over the
/// workpiece, the material the contact solves removed there, within 0.1 %. (The
/// run-out past the ends removes more, which the profile, ending at the ends, does
/// not hold: docs/model.md §9.5.)
#[test]
fn the_profile_holds_the_material_removed() {
    let mut sc = reciprocating("paper-vibratory.toml");
    sc.t_end_s = 0.6;
    let mut sim = Simulation::new(&sc, sc.mode).unwrap();
    let l = 25e-3;
    let mut removed = 0.0;
    let mut past_ends = 0.0;
    let mut last = sim.sample();
    while !sim.done() {
        sim.advance().unwrap();
        let s = sim.sample();
        let over = |s: &Sample| (0.0..=l).contains(&s.along_m);
        let sum = if over(&s) && over(&last) {
            &mut removed
        } else {
            &mut past_ends
        };
        *sum += 0.5
            * (s.t_s - last.t_s)
            * (s.depth_m * s.v_w_m_per_s.abs() + last.depth_m * last.v_w_m_per_s.abs());
        last = s;
    }
    let (cut, spacing) = sim.model().profile().unwrap().cut_m();
    let volume = cut.iter().sum::<f64>() * spacing;
    assert!(removed > 0.0);
    assert!(
        (volume - removed).abs() < 1e-3 * removed,
        "profile {volume:e} m², removed {removed:e} m² over the work ({past_ends:e} past its ends)"
    );
}

/// The linear analysis is for passes one constant delay apart; it refuses a
/// reciprocating table instead of analysing the continuous passes in its place.
#[test]
fn the_stability_analysis_refuses_a_reciprocating_table() {
    let sc = reciprocating("paper-vibratory.toml");
    let err = vibrogrind::analysis::stability::analyse(&sc, &Default::default()).unwrap_err();
    assert_eq!(
        err,
        vibrogrind::analysis::stability::StabilityError::Reciprocating
    );
}
