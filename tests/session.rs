//! One computation for every figure: what a recording shows is computed once, in the
//! session, and `summary`, `kinematics` and the captions read the same numbers. A
//! caption's chip figures are those `kinematics --t` gives for the exciter period that
//! ends at the caption's time; a pass's report carries the parameters in force in it;
//! the exciter's imposed motion follows a live change; `summary --json` gives each
//! pass's verdict, analysis and chips.

// Tests may unwrap: a failure is the test failing.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::process::Command;

use common::{root, scene};
use vibrogrind::analysis::kinematics;
use vibrogrind::model::Model;
use vibrogrind::scene::{Control, Mode};
use vibrogrind::session::{self, PassAnalysis, Verdict};
use vibrogrind::sim::{Imposed, Simulation};

/// The caption of a headless session at `t_s`.
fn caption_at(captions: &[(f64, String)], t_s: f64) -> &str {
    &captions
        .iter()
        .find(|(t, _)| *t == t_s)
        .unwrap_or_else(|| panic!("no caption at {t_s} s in {captions:?}"))
        .1
}

/// lesson-grain-path's captions at 0.25, 0.55 and 1.15 s quote the largest chip and
/// the share of chipless grits over the exciter period that ends at their time:
/// exactly what `kinematics --t` gives for the period centred half a period before
/// (the viewer's own 1 ms chips said 75 % and 100 % where the grits give 69 % and
/// 88 %).
#[test]
fn a_captions_chips_are_kinematics_over_the_period_it_ends() {
    let sc = scene("lesson-grain-path.toml");
    let reports = session::reports(&sc, &[sc.mode], true, None, |_, _| {}).unwrap();
    let period_s = 1.0 / sc.exciter.frequency_hz;
    for t_c in [0.25, 0.55, 1.15] {
        let text = caption_at(&reports.captions, t_c);
        let k = kinematics::at(&sc, sc.mode, t_c - 0.5 * period_s).unwrap();
        let share = k.share_of_exciter_period.unwrap().without_chip;
        let largest = k.over_exciter_period.as_ref().unwrap()["max_chip_thickness_um"].max;
        for figure in [
            format!("{largest:.4} µm"),
            format!("{:.0} %", 100.0 * share),
        ] {
            assert!(
                text.contains(&figure),
                "{t_c} s: the caption does not say {figure} (kinematics): {text}"
            );
        }
    }
}

/// The figures-only chip (what the session computes for every grit) is the chip
/// `kinematics` draws, to the bit, for every grit of a vibratory run.
#[test]
fn every_grits_figures_are_its_drawn_chips_to_the_bit() {
    let mut sc = scene("paper-vibratory.toml");
    sc.t_end_s = 0.05;
    let mut sim = Simulation::new(&sc, Mode::Vibratory).unwrap();
    let mut grits = kinematics::Grits::new(&sc);
    let mut compared = 0;
    loop {
        grits.push(&sim.sample());
        let added: Vec<_> = grits.added().copied().collect();
        for g in added {
            let (full, fast) = (grits.chip(&g), grits.chip_figures(&g));
            assert_eq!(
                (
                    full.contact_length_m,
                    full.max_thickness_m,
                    full.mean_thickness_m,
                    full.area_m2,
                    full.entry_m.to_bits(),
                    full.exit_m.to_bits(),
                ),
                (
                    fast.contact_length_m,
                    fast.max_thickness_m,
                    fast.mean_thickness_m,
                    fast.area_m2,
                    fast.entry_m.to_bits(),
                    fast.exit_m.to_bits(),
                ),
                "grit at {} s",
                g.t_s
            );
            compared += 1;
        }
        if sim.done() {
            break;
        }
        sim.advance().unwrap();
    }
    assert!(compared > 1000, "{compared} grits");
}

/// A pass is reported with the parameters in force in it: lesson-wheel-speed speeds
/// the wheel up at 0.45 s, the start of pass 3, so pass 2 is analysed at 30 m/s and
/// pass 3 at 45 m/s, each as the analysis gives it for that wheel speed.
#[test]
fn a_pass_is_analysed_with_the_parameters_in_force_in_it() {
    let sc = scene("lesson-wheel-speed.toml");
    let reports = session::reports(&sc, &[sc.mode], false, None, |_, _| {}).unwrap();
    let run = &reports.runs[0];
    let speeds: Vec<f64> = run
        .passes
        .iter()
        .map(|r| r.controls.wheel_speed_m_per_s)
        .collect();
    assert_eq!(&speeds[..4], &[30.0, 30.0, 30.0, 45.0], "{speeds:?}");
    for (k, r) in run.passes.iter().enumerate().take(4) {
        let mut in_force = sc.clone();
        in_force.wheel.speed_m_per_s = speeds[k];
        let expected = PassAnalysis::of(&in_force, r.machine, r.metrics.mean_depth_um);
        assert_eq!(r.analysis, expected, "pass {k}");
        assert_eq!(r.verdict, Verdict::of(&r.metrics, &r.analysis));
    }
    // The control run keeps the scene's own wheel speed throughout.
    let control = reports.control.as_ref().unwrap();
    assert!(
        control
            .passes
            .iter()
            .all(|r| r.controls.wheel_speed_m_per_s == 30.0)
    );
}

/// The exciter's imposed motion in every sample is the rebuilt model's after a live
/// change: a new exciter frequency moves it, and a new wheel speed leaves it as the
/// rebuilt model has it (the table and the spindle are uncoupled in M, C, K and G, so
/// the gyroscopic term cannot reach the table's response).
#[test]
fn the_imposed_motion_follows_a_live_change() {
    let mut sc = scene("paper-vibratory.toml");
    sc.t_end_s = 0.1;
    let mut sim = Simulation::new(&sc, Mode::Vibratory).unwrap();
    let mut before = None;
    for (t_change, control) in [
        (0.03, Control::WheelSpeedMPerS(45.0)),
        (0.06, Control::ExciterFrequencyHz(200.0)),
    ] {
        while sim.t() < t_change || !sim.is_settled() {
            sim.advance().unwrap();
        }
        let old = sim.sample();
        sim.control(control).unwrap();
        sim.advance().unwrap();
        let s = sim.sample();
        let rebuilt = Imposed::new(
            &Model::new(sim.scene(), Mode::Vibratory),
            sim.scene().exciter.frequency_hz,
        );
        let expected = rebuilt.at(s.f_w2_n, s.f_w2_quadrature_n);
        for (a, b) in s.imposed_q.iter().zip(expected) {
            assert!(
                (a - b).abs() <= 1e-12 * b.abs().max(1e-9),
                "{control:?}: {a:e} vs {b:e}"
            );
        }
        // The response per newton before and after the change, at the same force.
        let stale = Imposed::new(&Model::new(&sc, Mode::Vibratory), sc.exciter.frequency_hz)
            .at(s.f_w2_n, s.f_w2_quadrature_n);
        let moved = s
            .imposed_q
            .iter()
            .zip(stale)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        match control {
            Control::ExciterFrequencyHz(_) => assert!(moved > 1e-7, "{moved:e}"),
            _ => assert!(moved < 1e-18, "{moved:e}"),
        }
        before = Some(old);
    }
    assert!(before.is_some());
}

/// `summary --json` gives each pass's verdict, its analysis at its own depth and its
/// chips, with the parameters in force; a lesson's captions come with their times.
#[test]
fn summary_json_carries_the_figures_the_recording_shows() {
    let out = Command::new(env!("CARGO_BIN_EXE_vibrogrind"))
        .current_dir(root())
        .args([
            "summary",
            "scenes/lesson-switch-on-vibration.toml",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let passes = v["passes"].as_array().unwrap();
    assert!(passes.len() >= 8);
    for p in passes {
        assert!(p["verdict"]["kind"].is_string(), "{p}");
        assert!(p["verdict_text"].is_string(), "{p}");
        assert!(p["analysis"]["status"].is_string(), "{p}");
        assert!(p["chips"]["grits"].as_u64().unwrap() > 1000, "{p}");
        assert!(p["chips"]["max_chip_thickness_um"]["max"].as_f64().unwrap() > 0.0);
        assert!(p["controls"]["wheel_speed_m_per_s"].as_f64().unwrap() > 0.0);
    }
    // The vibration goes on at 0.9 s: the passes from then run on the vibratory
    // machine and are analysed so.
    let machines: Vec<&str> = passes
        .iter()
        .map(|p| p["machine"].as_str().unwrap())
        .collect();
    assert_eq!(machines[0], "conventional");
    assert_eq!(*machines.last().unwrap(), "vibratory");
    assert!(v["control"]["passes"].as_array().unwrap().len() == passes.len());
    assert!(!v["captions"].as_array().unwrap().is_empty());
}

/// A caption's pass figures are those of the last pass finished by its time, one
/// ending exactly then included: lesson-wheel-speed at 0.6 s quotes pass 3 (the first
/// at 45 m/s) beside its control's pass 3, as the session's reports give them.
#[test]
fn a_captions_pass_figures_are_the_pass_ending_at_its_time() {
    let sc = scene("lesson-wheel-speed.toml");
    let reports = session::reports(&sc, &[sc.mode], false, None, |_, _| {}).unwrap();
    let text = caption_at(&reports.captions, 0.6);
    let pass = &reports.runs[0].passes[3].metrics;
    let control = &reports.control.as_ref().unwrap().passes[3].metrics;
    assert!((pass.end_s - 0.6).abs() < 1e-9);
    let quoted = format!(
        "{:.2} N here against {:.2} N there",
        pass.mean_fn_n, control.mean_fn_n
    );
    assert!(text.contains(&quoted), "{quoted} is not in: {text}");
}
