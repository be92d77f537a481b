//! The surface by position (`process.surface = "position"`, docs/model.md §9.4): the
//! workpiece keeps a profile over its own length, cut where the wheel stands.

// Tests may unwrap: a failure is the test failing.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::scene;
use vibrogrind::scene::{Scene, SurfaceIndex};
use vibrogrind::sim::{Metrics, Simulation};

/// A run to its end: its metrics, the material its contact solves removed,
/// ∫ a·v_w dt (m², per unit width; trapezoids over the accepted steps), and the
/// final profile's volume below the stock, Σ cut·spacing (m², `None` by time).
fn run(sc: &Scene) -> (vibrogrind::sim::RunMetrics, f64, Option<f64>) {
    let mut sim = Simulation::new(sc, sc.mode).unwrap();
    let mut metrics = Metrics::new(sc, sc.mode);
    let mut removed = 0.0;
    let mut last = sim.sample();
    metrics.add(&last);
    while !sim.done() {
        sim.advance().unwrap();
        let s = sim.sample();
        metrics.add(&s);
        removed += 0.5
            * (s.t_s - last.t_s)
            * (s.depth_m * s.v_w_m_per_s + last.depth_m * last.v_w_m_per_s);
        last = s;
    }
    let profile = sim.model().profile().map(|p| {
        let (cut, spacing) = p.cut_m();
        cut.iter().sum::<f64>() * spacing
    });
    (metrics.finish(sim.stats(), 0.0), removed, profile)
}

fn by_position(mut sc: Scene) -> Scene {
    sc.process.surface = SurfaceIndex::Position;
    sc
}

/// Without motion along the feed (no tangential force, unbalance or gyroscopic
/// coupling) the surface is read where the time-indexed one is: both formulations
/// give the same depth of cut, sample by sample, through three passes, within the
/// profile's own error: the level a step cuts to is linear between its ends, which
/// errs by up to 15 nm where the steep entry into the cut comes back. (At the
/// instant a pass ends, the wheel at the workpiece's start meets, by position, the
/// cut the pass began with, spread over one node of the profile; by time, the
/// surface jumps there. Those samples are left out.)
#[test]
fn without_motion_along_the_feed_the_surface_by_position_cuts_as_by_time() {
    let mut time = scene("paper-conventional.toml");
    time.t_end_s = 0.44;
    time.process.force_ratio = 0.0;
    time.wheel.eccentricity_um = 0.0;
    time.spindle.gyroscopic = false;
    let position = by_position(time.clone());
    let a = common::samples(&time, time.mode);
    let b = common::samples(&position, position.mode);
    assert_eq!(a.len(), b.len());
    let tau_p = vibrogrind::model::workpiece_delay_s(&time);
    let mut compared = 0;
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.t_s, y.t_s);
        let from_pass_end = (x.t_s / tau_p - (x.t_s / tau_p).round()).abs() * tau_p;
        if from_pass_end < 1e-5 {
            continue;
        }
        compared += 1;
        // Where the entry into the cut comes back (the first 50 ms of a pass) and
        // where the pass meets the workpiece's start again, the surface is steep and
        // the profile's linear levels err most.
        let since_start = x.t_s - (x.t_s / tau_p).floor() * tau_p;
        let steady = since_start > 0.05 && since_start < tau_p - 2e-3;
        let tolerance = if steady { 1e-9 } else { 3e-8 };
        assert!(
            (x.depth_m - y.depth_m).abs() < tolerance,
            "t = {} s: depth {:e} by time, {:e} by position",
            x.t_s,
            x.depth_m,
            y.depth_m
        );
    }
    assert!(compared > 4000, "{compared} samples compared");
}

/// The profile keeps what was cut: the material the contact solves removed,
/// ∫ a·v_w dt, is the volume the profile holds below the stock, also when the
/// workpiece runs backwards under the wheel (r = 1.36) and the wheel meets surface
/// it has just cut. The two differ by the profile's discretisation (the level is
/// linear between step ends), which falls as the step is halved.
#[test]
fn the_profile_holds_the_material_the_cut_removed_when_the_work_runs_backwards() {
    let sc = scene("what-if-surface-by-position.toml");
    assert_eq!(sc.process.surface, SurfaceIndex::Position);
    let length = sc.process.workpiece_length_mm * 1e-3;
    let set = sc.process.depth_of_cut_mm * 1e-3 * f64::from(sc.process.grinding_passes);
    let mut mismatch = Vec::new();
    for halvings in 0..2 {
        let mut s = sc.clone();
        s.solver.step_s /= f64::from(1 << halvings);
        let (metrics, removed, profile) = run(&s);
        let profile = profile.expect("a profile by position");
        mismatch.push((profile - removed).abs() / removed);
        // Most of the set depth is gone by the end of the spark-out pass, and never
        // more than it.
        assert!(
            profile > 0.5 * set * length && profile < 1.001 * set * length,
            "{profile:.4e} of {:.4e} m²",
            set * length
        );
        // The wheel cuts in bursts: contact is lost and regained in every period.
        let periods = s.t_end_s * s.exciter.frequency_hz;
        assert!(
            metrics.contact_events as f64 > periods,
            "{} contact events in {periods} exciter periods",
            metrics.contact_events
        );
    }
    assert!(mismatch[0] < 0.02, "{mismatch:?}");
    assert!(mismatch[1] < 0.6 * mismatch[0], "{mismatch:?}");
}
