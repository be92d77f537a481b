//! The stability analysis (docs/model.md §8): its roots, margin and harmonic map
//! checked against their definitions, and its gain per pass against twin runs of the
//! full simulator.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use nalgebra::Complex;
use vibrogrind::analysis::stability::chart::{self, ChartAxis, Parameter};
use vibrogrind::analysis::stability::harmonic::{self, Resolution};
use vibrogrind::analysis::stability::{
    self, Options, Process, StabilityError, lti, root_near, twin,
};
use vibrogrind::scene::{Method, Mode, Scene, Solver};
use vibrogrind::sim;

use common::scene;

fn vibratory(name: &str) -> Scene {
    scene(name).with_mode(Mode::Vibratory)
}

/// Seeded at the rightmost root, the twin runs measure its multiplier e^{s·τ_p}
/// within 2 % and its frequency within 1 Hz (the tolerances); the analysis'
/// gain at that frequency agrees as well. Paper scene and what-if, both modes.
#[test]
fn twin_runs_measure_the_rightmost_root() {
    for (name, sc) in [
        ("paper, conventional", scene("paper-conventional.toml")),
        ("paper, vibratory", scene("paper-vibratory.toml")),
        (
            "what-if, conventional",
            scene("what-if-low-bearing-damping.toml"),
        ),
        (
            "what-if, vibratory",
            vibratory("what-if-low-bearing-damping.toml"),
        ),
    ] {
        let a = stability::analyse(&sc, &Options::default()).unwrap();
        let root = a.rightmost_root;
        let multiplier = (root.re * a.workpiece_delay_s).exp();
        assert_eq!(multiplier, a.gain_per_pass, "{name}");
        let runs = twin::measure(
            &sc,
            sc.mode,
            &[root.frequency_hz],
            &twin::TwinOptions::default(),
            None,
        )
        .unwrap();
        let t = &runs[0];
        assert!(
            t.linear_passes >= 10,
            "{name}: only {} linear passes",
            t.linear_passes
        );
        let gain_error = (t.gain_per_pass / multiplier - 1.0).abs();
        assert!(
            gain_error < 0.02,
            "{name}: measured {} against the root's {multiplier}",
            t.gain_per_pass
        );
        // The root the analysis finds from the seed's frequency (for the vibratory
        // process, the Floquet root of the harmonic map).
        assert!(
            (t.gain_per_pass / t.analysis_gain_per_pass - 1.0).abs() < 0.02,
            "{name}: measured {} against the analysis' {}",
            t.gain_per_pass,
            t.analysis_gain_per_pass
        );
        assert!((t.mode_frequency_hz - t.analysis_frequency_hz).abs() < 1.0);
        assert!(
            (t.mode_frequency_hz - root.frequency_hz).abs() < 1.0,
            "{name}: mode at {} Hz, root at {} Hz",
            t.mode_frequency_hz,
            root.frequency_hz
        );
        // Far better than the tolerance where the base run stays quiet.
        if name.starts_with("paper") {
            assert!(gain_error < 1e-3, "{name}: {gain_error}");
        }
    }
}

#[test]
fn the_twin_difference_is_linear_in_the_seed() {
    let sc = scene("paper-conventional.toml");
    let f = 179.695;
    let opts = |seed_m: f64| twin::TwinOptions {
        seed_m,
        passes: 20,
        skip: 6,
        ..twin::TwinOptions::default()
    };
    let gain = |seed: f64| twin::measure(&sc, sc.mode, &[f], &opts(seed), None).unwrap()[0].clone();
    let (small, large) = (gain(1e-9), gain(1e-8));
    assert!(
        (small.gain_per_pass / large.gain_per_pass - 1.0).abs() < 1e-4,
        "1 nm: {}, 10 nm: {}",
        small.gain_per_pass,
        large.gain_per_pass
    );
    // And the amplitudes scale by the seed.
    let ratio = large.amplitude_per_pass_m[10] / small.amplitude_per_pass_m[10];
    assert!((ratio - 10.0).abs() < 1e-3, "amplitude ratio {ratio}");
    // The measurement is converged in the step (docs/model.md §8.7).
    let half = twin::measure(
        &sc,
        sc.mode,
        &[f],
        &twin::TwinOptions {
            longest_step_s: 0.5 * small.solver.step_s,
            ..opts(1e-9)
        },
        None,
    )
    .unwrap()[0]
        .clone();
    assert!(
        (half.gain_per_pass / small.gain_per_pass - 1.0).abs() < 1e-5,
        "h: {}, h/2: {}",
        small.gain_per_pass,
        half.gain_per_pass
    );
}

/// Each root satisfies e^{sτ_p} = P(s), the pass-map form of D(s) = 0, and the
/// fastest lies within one branch spacing of the gain's peak.
#[test]
fn the_roots_satisfy_the_pass_map() {
    let sc = scene("paper-conventional.toml");
    let a = stability::analyse(&sc, &Options::default()).unwrap();
    let p = Process::new(&sc, sc.mode, None).unwrap();
    assert!(a.roots.len() >= 5);
    for r in &a.roots {
        let s = Complex::new(r.re, r.im);
        let lhs = (s * a.workpiece_delay_s).exp();
        let rhs = p.pass_transfer(s);
        assert!((lhs - rhs).norm() < 1e-8, "root {r:?}: {lhs} vs {rhs}");
    }
    // The gain per pass, its frequency and growth are the rightmost root's; its
    // multiplier lies below the loop's envelope max|P(iω)|, within one branch
    // spacing of the envelope's peak in the paper scene.
    let fastest = a.rightmost_root;
    assert_eq!(fastest, a.roots[0]);
    assert_eq!(fastest.re, a.growth_rate_per_s);
    assert_eq!(fastest.frequency_hz, a.chatter_frequency_hz);
    assert!(a.gain_per_pass < a.max_pass_transfer.value);
    assert!(
        (fastest.frequency_hz - a.max_pass_transfer.frequency_hz).abs() < 1.0 / a.workpiece_delay_s
    );
    assert!(a.root_check.confirmed, "{:?}", a.root_check);
    // Wheel regeneration: one slow root per wheel harmonic below the spectrum's top.
    assert!(!a.wheel_roots.is_empty());
    for w in &a.wheel_roots {
        let n = (w.frequency_hz * a.wheel_delay_s).round();
        assert!((w.frequency_hz - n / a.wheel_delay_s).abs() < 0.01, "{w:?}");
        assert!(w.re.abs() < 0.01, "{w:?}");
    }
}

/// The margin k_lim/k_p reads as engineers read one: below 1 unstable, above 1
/// stable at any delay. Scaling the cutting coefficient by it (at a fixed operating
/// depth, so that k_p and c_v scale with it) makes the largest pass transfer 1, and
/// below that the rightmost root decays.
#[test]
fn the_margin_is_where_the_largest_pass_transfer_reaches_one() {
    let sc = scene("what-if-low-bearing-damping.toml");
    let depth = Options {
        depth_m: Some(5e-6),
    };
    let a = stability::analyse(&sc, &depth).unwrap();
    let margin = a.margin.unwrap();
    assert!(margin < 1.0 && a.gain_per_pass > 1.0);
    let mut neutral = sc.clone();
    neutral.process.force_coefficient_n_per_mm2 *= margin;
    let b = stability::analyse(&neutral, &depth).unwrap();
    assert!(
        (b.max_pass_transfer.value - 1.0).abs() < 1e-4,
        "max|P| {} at the limit",
        b.max_pass_transfer.value
    );
    assert!(
        (b.margin.unwrap() - 1.0).abs() < 1e-6,
        "margin {:?} at the limit",
        b.margin
    );
    let mut softer = sc;
    softer.process.force_coefficient_n_per_mm2 *= 0.5 * margin;
    let c = stability::analyse(&softer, &depth).unwrap();
    assert!(c.margin.unwrap() > 1.9, "{:?}", c.margin);
    assert!(
        c.max_pass_transfer.value <= 1.0 && c.gain_per_pass < 1.0,
        "max|P| {} and root ×{} below the limit",
        c.max_pass_transfer.value,
        c.gain_per_pass
    );
}

/// At zero amplitude every coefficient is constant, the harmonic map is diagonal
/// with entries P(s_n), and its gain is the LTI gain.
#[test]
fn the_harmonic_map_reduces_to_the_lti_result_at_zero_amplitude() {
    let mut sc = scene("paper-vibratory.toml");
    sc.exciter.displacement_amplitude_um = Some(0.0);
    let p = Process::new(&sc, Mode::Vibratory, None).unwrap();
    let grid = p.receptance_grid();
    let roots = stability::analyse(&sc, &Options::default()).unwrap().roots;
    let h =
        harmonic::analyse_with(&p, &grid, &roots[..5], Resolution::for_process(&p), false).unwrap();
    let l = lti(&p, &grid);
    assert!(
        (h.max_spectral_radius.value - l.value).abs() < 1e-7,
        "harmonic {:?} vs LTI {l:?}",
        h.max_spectral_radius
    );
    assert!((h.max_spectral_radius.frequency_hz - l.frequency_hz).abs() < 0.05);
    // The Floquet root is the LTI root.
    assert!(
        (h.rightmost_root.re - roots[0].re).abs() < 1e-8
            && (h.rightmost_root.frequency_hz - roots[0].frequency_hz).abs() < 1e-6,
        "{:?} vs {:?}",
        h.rightmost_root,
        roots[0]
    );
    assert!(
        h.orbit
            .force_n
            .iter()
            .all(|&f| (f - p.point().force_n).abs() < 1e-9 * f)
    );
}

/// The multipliers cluster near the unit circle (1.157 per pass is 1.007 per exciter
/// period), so the map must be converged far below 1e-3: more harmonics and a finer
/// orbit change the gain by less than 1e-6.
#[test]
fn the_harmonic_map_is_converged_in_harmonics_and_orbit_samples() {
    for sc in [scene("paper-vibratory.toml"), {
        // Low work speed: the oscillation speed reaches the feed, contact is lost.
        let mut s = scene("paper-vibratory.toml");
        s.process.feed_m_per_min = 2.0;
        s.exciter.displacement_amplitude_um = Some(20.0);
        s
    }] {
        let p = Process::new(&sc, Mode::Vibratory, None).unwrap();
        let grid = p.receptance_grid();
        let r = Resolution::for_process(&p);
        let roots = stability::analyse(&sc.with_mode(Mode::Conventional), &Options::default())
            .unwrap()
            .roots;
        let base = harmonic::analyse_with(&p, &grid, &roots[..5], r, false).unwrap();
        let finer = harmonic::analyse_with(
            &p,
            &grid,
            &roots[..5],
            Resolution {
                harmonics: r.harmonics + 4,
                orbit_samples: 2 * r.orbit_samples,
            },
            false,
        )
        .unwrap();
        let speed = base.summary().speed_ratio;
        for (what, a, b) in [
            ("root", base.gain_per_pass, finer.gain_per_pass),
            (
                "spectral radius",
                base.max_spectral_radius.value,
                finer.max_spectral_radius.value,
            ),
        ] {
            let change = (a - b).abs();
            assert!(
                change < 1e-6 * a.max(1.0) || (speed > 0.9 && change < 1e-4),
                "{what}: {a} vs {b} (speed ratio {speed})"
            );
        }
    }
}

/// f·τ_p = 21 puts each pass's forced waviness in phase with the last, 21.5 in
/// antiphase: the build-up factor says so, and so do the simulator's runs (the RMS
/// of relative z grows over the spark-out passes at 140 Hz and falls at 143.3 Hz).
#[test]
fn the_exciter_build_up_follows_the_periods_per_pass() {
    let in_phase = scene("paper-vibratory.toml");
    let antiphase = scene("what-if-exciter-half-period.toml");
    let a = stability::analyse(&in_phase, &Options::default()).unwrap();
    let b = stability::analyse(&antiphase, &Options::default()).unwrap();
    assert!((a.exciter_cycles_per_pass - 21.0).abs() < 1e-9);
    assert!((b.exciter_cycles_per_pass - 21.5).abs() < 1e-9);
    assert!(
        a.build_up > 5.0 && b.build_up < 1.0,
        "{} and {}",
        a.build_up,
        b.build_up
    );
    let trend = |sc: &Scene| {
        let m = sim::run(sc, Mode::Vibratory, usize::MAX, |_| {}).unwrap();
        m.passes[5].rms_z_rel_um / m.passes[1].rms_z_rel_um
    };
    assert!(trend(&in_phase) > 1.2 && trend(&antiphase) < 0.8);
}

#[test]
fn the_json_has_the_documented_keys() {
    let sc = scene("paper-conventional.toml");
    let v = serde_json::to_value(stability::analyse(&sc, &Options::default()).unwrap()).unwrap();
    for key in [
        "operating_depth_um",
        "operating_force_n",
        "process_stiffness_n_per_m",
        "gain_per_pass",
        "chatter_frequency_hz",
        "growth_rate_per_s",
        "rightmost_root",
        "max_pass_transfer",
        "margin",
        "roots",
        "wheel_roots",
        "root_check",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    assert!(v["roots"][0]["re"].is_f64() && v["roots"][0]["im"].is_f64());
}

#[test]
fn a_scene_without_a_pass_loop_or_depth_is_refused() {
    let mut sc = scene("paper-conventional.toml");
    sc.process.workpiece_regeneration = false;
    assert_eq!(
        Process::new(&sc, sc.mode, None).err(),
        Some(StabilityError::NoRegeneration)
    );
    let sc = scene("paper-conventional.toml");
    assert!(matches!(
        stability::analyse(&sc, &Options { depth_m: Some(0.0) }),
        Err(StabilityError::Depth { .. })
    ));
}

/// Twin runs step at the `accurate` preset whatever the scene's setting, shortened
/// where it does not divide the pass to the next step that does.
#[test]
fn twin_runs_choose_their_own_step() {
    let longest = Solver::ACCURATE.step_s;
    assert_eq!(twin::twin_solver(0.15, longest), Solver::ACCURATE);
    let tau = 0.1234;
    let h = twin::twin_solver(tau, longest).step_s;
    assert!(h < Solver::ACCURATE.step_s && h > 0.99 * Solver::ACCURATE.step_s);
    assert!(((tau / h) - (tau / h).round()).abs() < 1e-9);
    let mut odd = scene("paper-conventional.toml");
    odd.solver.method = Method::Adaptive;
    odd.solver.step_s = 0.7e-4;
    let runs = twin::measure(
        &odd,
        odd.mode,
        &[180.0],
        &twin::TwinOptions {
            passes: 12,
            skip: 3,
            ..twin::TwinOptions::default()
        },
        None,
    )
    .unwrap();
    assert_eq!(runs[0].solver, Solver::ACCURATE);
}

#[test]
fn a_chart_agrees_with_the_single_analysis_at_its_points() {
    let sc = scene("paper-conventional.toml");
    let x: ChartAxis = "depth_um=2:8:3".parse().unwrap();
    let y: ChartAxis = "bearing_damping_factor=0.5:1.5:3".parse().unwrap();
    let c = chart::chart(&sc, &x, &y, None).unwrap();
    assert_eq!(c.points.len(), 9);
    // The middle point is the scene at 5 µm and its own damping.
    let mid = &c.points[4];
    let mut at = sc.clone();
    at.process.depth_of_cut_mm = 0.005;
    let a = stability::analyse(&at, &Options::default()).unwrap();
    assert!((mid.gain_per_pass - a.gain_per_pass).abs() < 1e-12);
    assert!((mid.build_up - a.build_up).abs() < 1e-12);
    // Less bearing damping, more gain.
    assert!(c.points[1].gain_per_pass > mid.gain_per_pass);
    assert!(mid.gain_per_pass > c.points[7].gain_per_pass);
    assert_eq!((c.scene_x, c.scene_y), (5.0, 1.0));
    // The same on one thread: the chart does not depend on the pool.
    let one = vibrogrind::jobs::on_threads(1, || chart::chart(&sc, &x, &y, None))
        .unwrap()
        .unwrap();
    assert_eq!(one.points, c.points);
}

/// The chart's boundary is where the analysis gives a gain of 1: at the points where
/// it crosses a column of the chart (damping fixed, between two depths), the single
/// analysis there gives 1 to within what linear interpolation between depths 1.9 µm
/// apart leaves (0.2 %; the crossing edge's midpoint misses by 0.7 % at one of them).
#[test]
fn the_charts_boundary_is_where_the_gain_is_one() {
    let sc = scene("paper-conventional.toml");
    let x: ChartAxis = "bearing_damping_factor=0.5:4:8".parse().unwrap();
    let y: ChartAxis = "depth_um=0.5:10:6".parse().unwrap();
    let c = chart::chart(&sc, &x, &y, None).unwrap();
    assert_eq!(c.failures().count(), 0);
    let on_columns: Vec<(f64, f64)> = c
        .boundary
        .iter()
        .flatten()
        .copied()
        .filter(|p| x.values.iter().any(|v| (v - p.0).abs() < 1e-12))
        .collect();
    assert!(on_columns.len() >= 3, "{:?}", c.boundary);
    for (factor, depth_um) in on_columns {
        let mut at = sc.clone();
        let b = &sc.spindle;
        let s = &mut at.spindle;
        s.c4x_ns_per_m = factor * b.c4x_ns_per_m;
        s.c5x_ns_per_m = factor * b.c5x_ns_per_m;
        s.c4z_ns_per_m = factor * b.c4z_ns_per_m;
        s.c5z_ns_per_m = factor * b.c5z_ns_per_m;
        at.process.depth_of_cut_mm = depth_um * 1e-3;
        let g = stability::analyse(&at, &Options::default())
            .unwrap()
            .gain_per_pass;
        assert!(
            (g - 1.0).abs() < 0.002,
            "gain ×{g} on the boundary at factor {factor}, {depth_um} µm"
        );
    }
}

/// The README's lobe chart: on the paper's machine every feed and depth of the chart
/// chatters, so it has no boundary; with four times the bearing damping
/// (what-if-damped-bearings.toml) the boundary runs through it, deep cuts at low
/// feed stable and shallow ones chattering.
#[test]
fn the_lobe_chart_has_a_boundary_only_on_the_damped_machine() {
    let feed: ChartAxis = "work_speed_m_per_min=1:30:12".parse().unwrap();
    let depth: ChartAxis = "depth_um=0.25:20:10".parse().unwrap();
    let paper = chart::chart(&scene("paper-conventional.toml"), &feed, &depth, None).unwrap();
    assert!(paper.points.iter().all(|p| p.gain_per_pass > 1.0));
    assert!(paper.boundary.is_empty());
    let damped = chart::chart(&scene("what-if-damped-bearings.toml"), &feed, &depth, None).unwrap();
    assert!(!damped.boundary.is_empty());
    let at = |ix: usize, iy: usize| damped.points[iy * 12 + ix].gain_per_pass;
    assert!(at(0, 9) < 1.0 && at(11, 0) > 1.0, "{:?}", damped.points);
}

/// A chart goes on past the points it cannot analyse: each is kept with its reason
/// (here a set depth of 0 or below), and every other point has its gain, the same as
/// on a chart without them.
#[test]
fn a_chart_names_its_failed_points_and_keeps_the_rest() {
    let sc = scene("paper-conventional.toml");
    let speeds: ChartAxis = "work_speed_m_per_min=5:15:3".parse().unwrap();
    let with: ChartAxis = "depth_um=-2:4:4".parse().unwrap();
    let c = chart::chart(&sc, &with, &speeds, None).unwrap();
    let failed: Vec<_> = c.failures().collect();
    assert_eq!(failed.len(), 6, "{failed:?}");
    for p in &failed {
        assert!(p.x <= 0.0 && p.gain_per_pass.is_nan(), "{p:?}");
        assert!(
            p.failure
                .as_deref()
                .unwrap()
                .contains("operating depth must be positive"),
            "{p:?}"
        );
    }
    let without: ChartAxis = "depth_um=2:4:2".parse().unwrap();
    let clean = chart::chart(&sc, &without, &speeds, None).unwrap();
    let kept: Vec<f64> = c
        .points
        .iter()
        .filter(|p| p.failure.is_none())
        .map(|p| p.gain_per_pass)
        .collect();
    let wanted: Vec<f64> = clean.points.iter().map(|p| p.gain_per_pass).collect();
    assert_eq!(kept, wanted);
}

#[test]
fn chart_axes_are_parsed_strictly() {
    for (text, wanted) in [
        ("depth=1:2:3", "not a chart parameter"),
        ("depth_um=1:2", "write from:to:n"),
        ("depth_um=1:x:3", "not a finite number"),
        ("depth_um=1:2:0", "must be 1"),
        ("depth_um", "KEY=from:to:n"),
    ] {
        let e = text.parse::<ChartAxis>().unwrap_err();
        assert!(e.contains(wanted), "{text}: {e}");
    }
    let a: ChartAxis = "work_speed_m_per_min=1:20:20".parse().unwrap();
    assert_eq!(a.parameter, Parameter::WorkSpeedMPerMin);
    assert_eq!(a.values.len(), 20);
    assert_eq!((a.values[0], a.values[19]), (1.0, 20.0));
}

/// Any numeric scene key charts, alone or tied to others with `+` (both bearings'
/// stiffnesses at once), and so does a mode of a machine given by its modes, by its
/// own keys: each point is the single analysis of the scene with those values.
#[test]
fn charts_take_any_numeric_key_and_tied_keys() {
    let sc = scene("paper-conventional.toml");
    let tied: ChartAxis = "spindle.k4z_n_per_m+spindle.k5z_n_per_m=2e7:4e7:3"
        .parse()
        .unwrap();
    let depth: ChartAxis = "depth_um=2:5:2".parse().unwrap();
    let c = chart::chart(&sc, &tied, &depth, None).unwrap();
    assert!(c.failures().next().is_none());
    assert_eq!(c.scene_x, sc.spindle.k4z_n_per_m);
    let mut at = sc.clone();
    at.spindle.k4z_n_per_m = 4e7;
    at.spindle.k5z_n_per_m = 4e7;
    at.process.depth_of_cut_mm = 0.005;
    let a = stability::analyse(&at, &Options::default()).unwrap();
    let p = &c.points[3 + 2];
    assert!(
        (p.gain_per_pass - a.gain_per_pass).abs() < 1e-12,
        "{p:?} against {}",
        a.gain_per_pass
    );

    let modal = scene("what-if-modal-machine.toml");
    let f: ChartAxis = "structure_modes[0].frequency_hz=180:240:4".parse().unwrap();
    let c = chart::chart(&modal, &f, &depth, None).unwrap();
    assert!(c.failures().next().is_none());
    assert_eq!(c.scene_x, 210.0);
    let mut at = modal.clone();
    at.structure_modes[0].frequency_hz = 240.0;
    at.process.depth_of_cut_mm = 0.002;
    let a = stability::analyse(&at, &Options::default()).unwrap();
    assert!((c.points[3].gain_per_pass - a.gain_per_pass).abs() < 1e-12);
    // The key takes effect: the mode's frequency moves the gain.
    assert!((c.points[3].gain_per_pass - c.points[0].gain_per_pass).abs() > 1e-3);

    let bad: ChartAxis = "spindle.k9_n_per_m=1:2:2".parse().unwrap();
    let e = chart::chart(&sc, &bad, &depth, None)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("`spindle.k9_n_per_m` is not a numeric key"),
        "{e}"
    );
}

/// The Floquet roots carry an argument count as the LTI roots do: on the paper's
/// vibratory scene it confirms that no Floquet root lies right of the reported one,
/// and started left of that root it counts the roots it then holds.
#[test]
fn the_floquet_count_confirms_the_rightmost_root_and_finds_those_left_out() {
    let sc = scene("paper-vibratory.toml");
    let a = stability::analyse(&sc, &Options::default()).unwrap();
    let h = a.harmonic.as_ref().unwrap();
    let check = h.root_check.unwrap();
    assert!(check.confirmed, "{check:?}");
    assert_eq!(check.roots_counted, 0);
    let p = Process::new(&sc, Mode::Vibratory, None).unwrap();
    let f = harmonic::Floquet::new(&p, Resolution::for_process(&p)).unwrap();
    let mut left = a.rightmost_root;
    left.re -= 0.3;
    let c = f.check_roots(&left, h.max_spectral_radius.value);
    assert!(c.roots_counted >= 1 && !c.confirmed, "{c:?}");
}

/// The root search from any frequency lands on a root of the listed set: the
/// branch nearest that frequency.
#[test]
fn a_root_near_a_frequency_is_one_of_the_roots() {
    let sc = scene("paper-conventional.toml");
    let a = stability::analyse(&sc, &Options::default()).unwrap();
    let p = Process::new(&sc, sc.mode, None).unwrap();
    for r in a.roots.iter().take(4) {
        let near = root_near(&p, r.frequency_hz + 1.0).unwrap();
        assert!(
            (near.re - r.re).abs() < 1e-9 && (near.im - r.im).abs() < 1e-7,
            "{near:?} vs {r:?}"
        );
    }
    // The vibratory Floquet root at zero amplitude is the LTI root.
    let mut still = scene("paper-vibratory.toml");
    still.exciter.displacement_amplitude_um = Some(1e-6);
    let pv = Process::new(&still, Mode::Vibratory, None).unwrap();
    let lti_root = {
        let mut zero = still.clone();
        zero.exciter.displacement_amplitude_um = Some(0.0);
        root_near(&Process::new(&zero, Mode::Vibratory, None).unwrap(), 180.0).unwrap()
    };
    let floquet = root_near(&pv, 180.0).unwrap();
    assert!(
        (floquet.re - lti_root.re).abs() < 1e-6,
        "{floquet:?} vs {lti_root:?}"
    );
    assert!((floquet.frequency_hz - lti_root.frequency_hz).abs() < 1e-6);
}

/// The contact-length filter (docs/model.md §9.1): averaging the surface of the pass
/// before over the arc of contact weakens the regeneration at the chatter wavelength.
/// The analysis gives the what-if process (low bearing damping) a gain per pass below
/// 1 with it, and the simulator agrees: over 20 passes of steady infeed the per-pass
/// RMS grows without the filter and decays with it. The paper's scenes have it off.
#[test]
fn the_contact_filter_weakens_regeneration_in_the_analysis_and_the_simulator() {
    use vibrogrind::scene::ContactFilter;
    assert_eq!(
        scene("paper-conventional.toml").contact.filter,
        ContactFilter::None
    );
    let mut plain = scene("what-if-low-bearing-damping.toml").with_mode(Mode::Conventional);
    plain.compare = false;
    plain.process.grinding_passes = 20;
    plain.t_end_s = 20.0 * vibrogrind::model::workpiece_delay_s(&plain);
    let mut filtered = plain.clone();
    filtered.contact.filter = ContactFilter::Uniform;

    let gain = |sc: &Scene| {
        stability::analyse(sc, &Options::default())
            .unwrap()
            .gain_per_pass
    };
    let (g_plain, g_filtered) = (gain(&plain), gain(&filtered));
    assert!(
        g_plain > 1.4 && g_filtered < 0.9,
        "gain ×{g_plain} without, ×{g_filtered} with"
    );

    // The filter's transfer F(iω) = (e^{iωT} − 1)/(iωT): 1 at zero frequency, and
    // |F| = |sinc(ωT/2)| on the axis.
    let p = Process::new(&filtered, Mode::Conventional, None).unwrap();
    assert!((p.contact_filter(Complex::new(0.0, 0.0)) - 1.0).norm() < 1e-12);
    let at = |f_hz: f64| p.contact_filter(Complex::new(0.0, 2.0 * std::f64::consts::PI * f_hz));
    let off = Process::new(&plain, Mode::Conventional, None).unwrap();
    assert!((off.contact_filter(Complex::new(0.0, 1000.0)) - 1.0).norm() < 1e-12);
    assert!(
        at(187.7).norm() < 0.5,
        "|F| = {} at the chatter frequency",
        at(187.7).norm()
    );

    // The simulator: the RMS of z_rel over the last ten passes.
    let growth = |sc: &Scene| {
        let m = vibrogrind::jobs::Job::metrics(sc.clone(), Mode::Conventional)
            .run()
            .unwrap()
            .metrics;
        let rms: Vec<f64> = m.passes.iter().map(|p| p.rms_z_rel_um).collect();
        rms[19] / rms[9]
    };
    let (r_plain, r_filtered) = (growth(&plain), growth(&filtered));
    assert!(
        r_plain > 3.0,
        "without the filter the RMS grows ×{r_plain} over ten passes"
    );
    assert!(
        r_filtered < 0.95,
        "with it the RMS changes ×{r_filtered} over ten passes"
    );
}

/// One definition of the gain (issue "Chatter where it happens"): over 40 operating
/// depths from 0.05 to 5 µm, on both paper scenes and the low-damping what-if, the
/// gain per pass and the growth rate are those of the rightmost root, the argument
/// count confirms that no root lies right of it, and the gain varies smoothly with
/// the depth. The largest pass transfer, which the gain used to be, jumps onto the
/// wheel-regeneration spikes there (×6.7 to ×1.5 between neighbouring depths).
#[test]
fn the_depth_scan_follows_the_rightmost_root_smoothly() {
    use rayon::prelude::*;
    for sc in [
        scene("paper-conventional.toml"),
        scene("paper-vibratory.toml"),
        scene("what-if-low-bearing-damping.toml"),
    ] {
        let depths: Vec<f64> = (0..40)
            .map(|i| 0.05e-6 * 100f64.powf(f64::from(i) / 39.0))
            .collect();
        let scan: Vec<_> = depths
            .par_iter()
            .map(|&d| stability::analyse(&sc, &Options { depth_m: Some(d) }).unwrap())
            .collect();
        let name = format!("{:?}", sc.mode);
        for (d, a) in depths.iter().zip(&scan) {
            let tau = a.workpiece_delay_s;
            assert_eq!(a.gain_per_pass, (a.rightmost_root.re * tau).exp());
            assert_eq!(a.growth_rate_per_s, a.rightmost_root.re);
            assert!(
                a.rightmost_root.residual < 1e-6,
                "{name} at {d}: {:?}",
                a.rightmost_root
            );
            assert!(a.root_check.confirmed, "{name} at {d}: {:?}", a.root_check);
            // The LTI roots listed are all slower than the one reported (for the
            // vibratory process the Floquet root continues the fastest of them).
            assert!(a.roots.iter().all(|r| r.re <= a.roots[0].re));
            if let Some(h) = &a.harmonic {
                assert!(
                    (a.gain_per_pass - h.exciter_off_gain_per_pass).abs() < 1e-3,
                    "{name} at {d}: Floquet ×{} against ×{} with the exciter off",
                    a.gain_per_pass,
                    h.exciter_off_gain_per_pass
                );
            }
        }
        let largest_jump = scan
            .windows(2)
            .map(|w| (w[1].gain_per_pass / w[0].gain_per_pass).ln().abs())
            .fold(0.0, f64::max);
        // Neighbouring depths differ by 12.5 %; the rightmost root moves by a few
        // thousandths of its logarithm, also where it changes branch.
        assert!(largest_jump < 0.01, "{name}: largest jump {largest_jump}");
    }
}

/// The argument count can fail: started right of the third-fastest root instead of
/// the fastest, it counts the two roots it was not told about and refuses to
/// confirm. Where the process is stable, the wheel-regeneration roots (slow, but on
/// the right half-plane) are what it counts, and it names them.
#[test]
fn the_argument_count_finds_the_roots_right_of_a_slower_one() {
    let sc = scene("paper-conventional.toml");
    let a = stability::analyse(&sc, &Options::default()).unwrap();
    let p = Process::new(&sc, sc.mode, None).unwrap();
    let third = a.roots[2];
    let check = stability::check_roots(&p, third, a.max_pass_transfer.value, &a.wheel_roots);
    assert_eq!(check.roots_counted, 2, "{check:?}");
    assert!(!check.confirmed);
    let filtered = scene("what-if-contact-filter.toml").with_mode(Mode::Conventional);
    let f = stability::analyse(&filtered, &Options::default()).unwrap();
    assert!(f.gain_per_pass < 1.0 && f.root_check.confirmed);
    assert!(f.root_check.wheel_roots_inside > 0);
    assert_eq!(f.root_check.roots_counted, f.root_check.wheel_roots_inside);
}

/// The run rings where the analysis at its own depth says: in the late passes of a
/// conventional run (while the waviness still grows, before contact is lost), the
/// dominant frequency of z_rel is that of the rightmost root at the pass's mean
/// depth, within half the roots' spacing 1/(2τ_p) = 3.3 Hz, which is all a 0.15 s
/// pass can resolve. At the set depth the analysis says 179.7 Hz (paper) and
/// 272.7 Hz (what-if); the spark-out passes ring near 188 Hz and 286 Hz.
#[test]
fn a_run_rings_at_the_rightmost_root_of_its_passes_depths() {
    for (name, t_end_s, least) in [
        ("paper-conventional.toml", 3.0, 8),
        ("what-if-low-bearing-damping.toml", 2.0, 3),
    ] {
        let mut sc = scene(name).with_mode(Mode::Conventional);
        sc.compare = false;
        sc.t_end_s = t_end_s;
        let reports = vibrogrind::session::reports(&sc, &[sc.mode], false, None, |_, _| {})
            .unwrap()
            .runs
            .remove(0);
        let run = &reports.metrics;
        let per_pass: Vec<_> = reports
            .passes
            .iter()
            .map(vibrogrind::session::PassReport::stability)
            .collect();
        let half_spacing = 0.5 / vibrogrind::model::workpiece_delay_s(&sc);
        let mut checked = 0;
        for (k, (p, s)) in run.passes.iter().zip(&per_pass).enumerate().skip(1) {
            let grows = p.dominant_amplitude_um > run.passes[k - 1].dominant_amplitude_um;
            let chatter = p.dominant_frequency_hz.is_some_and(|f| f > 100.0);
            if !(grows && chatter && p.out_of_contact_share < 0.05) {
                continue;
            }
            let (run_hz, root_hz) = (
                p.dominant_frequency_hz.unwrap(),
                s.analysis.unwrap().chatter_frequency_hz,
            );
            assert!(
                (run_hz - root_hz).abs() < half_spacing,
                "{name}, pass {k}: the run rings at {run_hz:.2} Hz, the root at its depth {:.3} µm is at {root_hz:.2} Hz",
                p.mean_depth_um
            );
            checked += 1;
        }
        assert!(checked >= least, "{name}: only {checked} passes checked");
        let set = stability::analyse(&sc, &Options::default()).unwrap();
        assert!(
            (set.chatter_frequency_hz
                - per_pass[per_pass.len() - 2]
                    .analysis
                    .unwrap()
                    .chatter_frequency_hz)
                .abs()
                > 5.0,
            "{name}: the set depth's root lies elsewhere"
        );
    }
}

/// `--twin` honours `--depth`: at a spark-out depth the twin runs are made at that
/// depth (the set depth whose steady infeed cuts it) and measure the multiplier of
/// the rightmost root there, not at the scene's set depth.
#[test]
fn twin_runs_at_an_operating_depth_measure_the_root_there() {
    let sc = scene("what-if-low-bearing-damping.toml");
    let depth_m = 0.3052e-6;
    let a = stability::analyse(
        &sc,
        &Options {
            depth_m: Some(depth_m),
        },
    )
    .unwrap();
    let twin_scene = twin::twin_scene(
        &sc,
        sc.mode,
        &twin::TwinOptions {
            passes: 10,
            depth_m: Some(depth_m),
            ..twin::TwinOptions::default()
        },
    )
    .unwrap();
    let steady = Process::new(&twin_scene, sc.mode, None).unwrap();
    assert!(
        (steady.point().depth_m / depth_m - 1.0).abs() < 1e-9,
        "steady infeed of the twin scene cuts {} m",
        steady.point().depth_m
    );
    let runs = twin::measure(
        &sc,
        sc.mode,
        &[a.chatter_frequency_hz],
        &twin::TwinOptions {
            depth_m: Some(depth_m),
            ..twin::TwinOptions::default()
        },
        None,
    )
    .unwrap();
    let t = &runs[0];
    assert!(
        (t.analysis_gain_per_pass / a.gain_per_pass - 1.0).abs() < 1e-9,
        "the twins compare with ×{} against the analysis' ×{}",
        t.analysis_gain_per_pass,
        a.gain_per_pass
    );
    assert!(
        (t.gain_per_pass / a.gain_per_pass - 1.0).abs() < 0.02,
        "measured ×{} against the root's ×{} at {} Hz",
        t.gain_per_pass,
        a.gain_per_pass,
        a.chatter_frequency_hz
    );
}

/// The contact filter at a short wave (issue 33): on a spindle four times as stiff
/// and lightly damped, the plain contact chatters at 332 Hz, and the contact length
/// (1.64 mm at 10 m/min) holds about three of its waves (ωT ≈ 20), of which the
/// exact mean passes |F| = |sinc(ωT/2)| < 0.1. The simulator's mean, the difference
/// of two reads of the surface's running integral, is that mean: twin runs seeded
/// there decay as the analysis's root says, and 20 passes of infeed stay quiet where
/// the plain contact chatters. (The 4-point quadrature over the window it replaces
/// passed about 0.8 of this wave, and the run grew ×1.7 per pass.) Over the last l_c
/// of each pass the workpiece's end shortens the window, which passes the wave less
/// filtered; the analysis, which holds the full window all along, cannot see that,
/// so the twins decay somewhat more slowly than its root (docs/model.md §9.1).
#[test]
fn the_contact_filter_passes_a_short_wave_as_the_analysis_does() {
    use vibrogrind::scene::ContactFilter;
    let mut plain = scene("paper-conventional.toml");
    let sp = &mut plain.spindle;
    (sp.k4x_n_per_m, sp.k5x_n_per_m) = (34.88e6, 34.88e6);
    (sp.k4z_n_per_m, sp.k5z_n_per_m) = (28.8e6, 28.8e6);
    (sp.c4x_ns_per_m, sp.c5x_ns_per_m) = (400.0, 400.0);
    (sp.c4z_ns_per_m, sp.c5z_ns_per_m) = (400.0, 400.0);
    plain.process.grinding_passes = 20;
    plain.t_end_s = 20.0 * vibrogrind::model::workpiece_delay_s(&plain);
    let mut filtered = plain.clone();
    filtered.contact.filter = ContactFilter::Uniform;

    let a_plain = stability::analyse(&plain, &Options::default()).unwrap();
    let f_hz = a_plain.chatter_frequency_hz;
    assert!(a_plain.gain_per_pass > 1.5 && (f_hz - 332.0).abs() < 5.0);
    let p = Process::new(&filtered, Mode::Conventional, None).unwrap();
    let f_there = p.contact_filter(Complex::new(0.0, 2.0 * std::f64::consts::PI * f_hz));
    assert!(
        f_there.norm() < 0.1,
        "|F| = {} at {f_hz} Hz",
        f_there.norm()
    );

    // Twin runs seeded at the short wave, over the passes before the wheel's own
    // regeneration line at 7 × 47.7 Hz, which the seed also excites and which hardly
    // decays, takes over the Fourier coefficient.
    let opts = twin::TwinOptions {
        passes: 6,
        skip: 1,
        seed_m: 1e-8,
        ..twin::TwinOptions::default()
    };
    let t = &twin::measure(&filtered, Mode::Conventional, &[f_hz], &opts, None).unwrap()[0];
    let analysis = t.analysis_gain_per_pass;
    assert!(analysis < 0.5, "{t:?}");
    assert!(
        t.gain_per_pass > analysis && t.gain_per_pass < 1.3 * analysis,
        "measured ×{} per pass against the analysis's ×{analysis}",
        t.gain_per_pass
    );

    // The runs: the RMS of z_rel per pass. The plain contact chatters until the wheel
    // leaves the work; the filtered one keeps to the unbalance's level.
    let rms = |sc: &Scene| -> Vec<f64> {
        let m = vibrogrind::jobs::Job::metrics(sc.clone(), Mode::Conventional)
            .run()
            .unwrap()
            .metrics;
        m.passes.iter().map(|p| p.rms_z_rel_um).collect()
    };
    let (r_plain, r_filtered) = (rms(&plain), rms(&filtered));
    assert!(
        r_filtered[19] < 1.05 * r_filtered[9],
        "filtered: {r_filtered:?}"
    );
    assert!(r_plain[19] > 10.0 * r_filtered[19], "plain: {r_plain:?}");
}

/// A twin run's seed must be a frequency: `--twin-at 0` is refused in one line that
/// names the option, before any run.
#[test]
fn a_twin_seed_that_is_no_frequency_is_refused_in_one_line() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_vibrogrind"))
        .args(["stability", "--twin-at", "0"])
        .arg(common::root().join("scenes/paper-conventional.toml"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(err.contains("--twin-at 0"), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
}
