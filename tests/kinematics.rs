//! Grit kinematics (docs/model.md §11): one grit's chip against the textbook's
//! up-grinding formulas (Malkin & Guo, *Grinding Technology*, 2nd ed., 2008), the
//! conservation of the material a grit removes, and the modulation of the chip by
//! the vibration.

// Tests may unwrap: a failure is the test failing.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use vibrogrind::analysis::kinematics::{self, Grits, KinematicsError};
use vibrogrind::scene::{Mode, Scene};
use vibrogrind::sim::Simulation;

/// The paper's conventional scene without the wheel's unbalance, so that nothing
/// but the start's ringing (decayed by 0.14 s) moves the wheel against the work.
fn quiet() -> Scene {
    let mut sc = common::scene("paper-conventional.toml");
    sc.wheel.eccentricity_um = 0.0;
    sc
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// The textbook's approximations drop terms of order v_w/v_s (0.6 % here: the
/// trochoid), s_Δ/l_c (the feed per grit over the contact length, 1.7 %) and the
/// wheel's motion; 2.5 % holds them.
#[test]
fn a_steady_conventional_chip_is_the_textbooks() {
    let k = kinematics::at(&quiet(), Mode::Conventional, 0.14).expect("the run succeeds");
    let tb = k.textbook;
    assert!(
        rel(k.contact_length_mm, tb.contact_length_mm) < 0.025,
        "{k:?}"
    );
    assert!(
        rel(k.max_chip_thickness_um, tb.max_chip_thickness_um) < 0.025,
        "{k:?}"
    );
    assert!(
        rel(k.mean_chip_thickness_um, tb.mean_chip_thickness_um) < 0.025,
        "{k:?}"
    );
    // The chip is a wedge: its mean is half its largest thickness.
    assert!(
        rel(k.mean_chip_thickness_um, 0.5 * k.max_chip_thickness_um) < 0.01,
        "{k:?}"
    );
    // Nearly perpendicular to the vertical spindle mode: the contact angle √(a/d_s)
    // is 0.09° at this depth.
    let n_deg = k.main_mode_angle_deg;
    assert!(n_deg.abs() < 1.0, "n is {n_deg}° from vertical");
    let angle = k.profile_angle_deg.expect("a chip");
    let expected = 90.0
        - (k.depth_um * 1e-3 / k.wheel_diameter_mm)
            .sqrt()
            .to_degrees();
    assert!(
        (angle - expected).abs() < 0.01,
        "{angle} against {expected}"
    );
}

/// Each grit removes the wheel's advance since the last grit times the depth: the
/// chip's area is `v_w·(L/v_s)·a`, grit by grit (away from the groove the wheel's
/// plunge at t = 0 left, which the end of the first pass meets) (to the 2 % of the depth the ring's
/// surface by position and the model's by time may differ by, §11).
#[test]
fn each_grit_removes_its_share_of_the_material() {
    let sc = quiet();
    let mut sim = Simulation::new(&sc, Mode::Conventional).expect("the scene runs");
    let mut grits = Grits::new(&sc);
    let mut checked = 0;
    while !sim.done() && sim.t() < 0.135 {
        let s = sim.sample();
        grits.push(&s);
        let added: Vec<_> = grits.added().copied().collect();
        for g in added.iter().filter(|g| g.t_s > 0.12) {
            let chip = grits.chip(g);
            let advance_m =
                g.speed_along_m_per_s * sc.wheel.grit_spacing_mm * 1e-3 / g.wheel_speed_m_per_s;
            let expected = advance_m * g.depth_m;
            assert!(
                rel(chip.area_m2, expected) < 0.02,
                "at {} s: {} against {expected} m²",
                g.t_s,
                chip.area_m2
            );
            checked += 1;
        }
        sim.advance().expect("steps");
    }
    assert!(checked > 400, "{checked} grits checked");
}

/// Grit after grit over one exciter period at the paper's vibratory settings.
fn vibratory_chips() -> Vec<(kinematics::GritPath, kinematics::Chip)> {
    let sc = common::scene("paper-vibratory.toml");
    let period_s = 1.0 / sc.exciter.frequency_hz;
    let mut sim = Simulation::new(&sc, Mode::Vibratory).expect("the scene runs");
    let mut grits = Grits::new(&sc);
    let mut out = Vec::new();
    while !sim.done() && sim.t() < 0.07 + period_s {
        let s = sim.sample();
        grits.push(&s);
        let added: Vec<_> = grits.added().copied().collect();
        for g in added.into_iter().filter(|g| g.t_s > 0.07) {
            out.push((g, grits.chip(&g)));
        }
        sim.advance().expect("steps");
    }
    out
}

/// At the paper's vibratory settings the chip follows the work speed, the depth and
/// the wheel's vertical speed v_B grit by grit: `h_max = 2s_Δ√(a/d_s)/(1 + v_ξ/v_s)
/// − v_B·L/v_s`, the textbook's wedge on the trochoid less what the wheel rises
/// between two grits (§11), within 2 % (the ring's depth is the model's to a few nm); and the vibration modulates it
/// by more than ±4 % over the period.
#[test]
fn the_vibration_modulates_the_chip_with_the_work_speed() {
    let sc = common::scene("paper-vibratory.toml");
    let (d_s, spacing) = (sc.wheel.diameter_mm * 1e-3, sc.wheel.grit_spacing_mm * 1e-3);
    let chips = vibratory_chips();
    assert!(chips.len() > 200, "{} grits", chips.len());
    let mut thickness = Vec::new();
    for (g, chip) in &chips {
        let tb = kinematics::Textbook::new(
            g.depth_m,
            d_s,
            spacing,
            g.speed_along_m_per_s,
            g.wheel_speed_m_per_s,
        );
        let h_um = chip.max_thickness_m * 1e6;
        let stretch = 1.0 + g.speed_along_m_per_s / g.wheel_speed_m_per_s;
        let rise_um = g.tilt * stretch * spacing * 1e6;
        let expected_um = tb.max_chip_thickness_um / stretch - rise_um;
        assert!(
            rel(h_um, expected_um) < 0.02,
            "at {} s: {h_um} µm against {expected_um} µm ({tb:?})",
            g.t_s
        );
        thickness.push(h_um);
    }
    let (lo, hi) = thickness
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &h| (a.min(h), b.max(h)));
    assert!(hi / lo > 1.08, "{lo} … {hi} µm");
    // r = 2πfA/v0 = 0.05: the workpiece never runs backwards, and every grit cuts.
    let k = kinematics::at(&sc, Mode::Vibratory, 0.075).expect("the run succeeds");
    let shares = k.share_of_exciter_period.expect("shares");
    assert_eq!(shares.running_backwards, 0.0);
    assert_eq!(shares.without_chip, 0.0);
}

/// In the grain-path lesson's last step the workpiece runs backwards under the
/// wheel for part of each cycle, and grits then find no material.
#[test]
fn grits_find_no_material_where_the_work_runs_backwards() {
    let sc = common::scene("lesson-grain-path.toml");
    let t_s = sc.t_end_s - 0.05;
    let k = kinematics::at(&sc, Mode::Vibratory, t_s).expect("the run succeeds");
    let shares = k.share_of_exciter_period.expect("shares");
    assert!(shares.running_backwards > 0.1, "{shares:?}");
    assert!(
        shares.without_chip >= shares.running_backwards,
        "{shares:?}"
    );
    assert!(shares.without_chip < 1.0, "{shares:?}");
}

/// On a reciprocating table the grits cut both ways over the same workpiece: away
/// from the ends each grit removes its share, `|v_w|·(L/v_s)·a`, on the forward
/// stroke (up-cut) and on the return stroke (down-cut, over the surface the forward
/// stroke left), to the same 2 % as on continuous passes; past the ends it cuts
/// nothing.
#[test]
fn a_reciprocating_table_cuts_chips_both_ways() {
    let mut sc = quiet();
    sc.process.passes = vibrogrind::scene::PassPattern::Reciprocating;
    sc.process.overrun_mm = Some(10.0);
    sc.process.surface = vibrogrind::scene::SurfaceIndex::Position;
    sc.t_end_s = 0.6;
    let length_m = sc.process.workpiece_length_mm * 1e-3;
    let mut sim = Simulation::new(&sc, Mode::Conventional).expect("the scene runs");
    let mut grits = Grits::new(&sc);
    let (mut forward, mut back, mut past_ends) = (0, 0, 0);
    while !sim.done() {
        let s = sim.sample();
        grits.push(&s);
        let added: Vec<_> = grits.added().copied().collect();
        for g in added.iter().filter(|g| g.t_s > 0.05) {
            let chip = grits.chip(g);
            let middle = (g.along_m - 0.5 * length_m).abs() < 0.3 * length_m;
            if g.along_m < -2e-3 || g.along_m > length_m + 2e-3 {
                assert_eq!(chip.area_m2, 0.0, "a chip past an end at {} s", g.t_s);
                past_ends += 1;
            }
            if !middle || g.depth_m <= 0.0 {
                continue;
            }
            let advance_m = g.speed_along_m_per_s.abs() * sc.wheel.grit_spacing_mm * 1e-3
                / g.wheel_speed_m_per_s;
            let expected = advance_m * g.depth_m;
            assert!(
                rel(chip.area_m2, expected) < 0.02,
                "at {} s ({} m/s along): {} against {expected} m²",
                g.t_s,
                g.speed_along_m_per_s,
                chip.area_m2
            );
            if g.speed_along_m_per_s > 0.0 {
                forward += 1;
            } else {
                back += 1;
            }
        }
        sim.advance().expect("steps");
    }
    assert!(
        forward > 400 && back > 400 && past_ends > 100,
        "{forward} forward, {back} back, {past_ends} past the ends"
    );
}

#[test]
fn kinematics_refuses_a_time_outside_the_run() {
    let sc = common::scene("paper-vibratory.toml");
    for t in [0.0, -1.0, 1.5, f64::NAN] {
        assert!(
            matches!(
                kinematics::at(&sc, Mode::Vibratory, t),
                Err(KinematicsError::OutsideRun { .. })
            ),
            "t = {t}"
        );
    }
}

/// `vibrogrind kinematics --json` prints one object per mode with the keys the
/// issue names, and the vibratory one its range over the exciter period.
#[test]
fn the_command_reports_both_modes_in_json() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_vibrogrind"))
        .args(["kinematics", "scenes/paper-compare.toml", "--json"])
        .current_dir(common::root())
        .output()
        .expect("the binary runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).expect("UTF-8");
    let lines: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).expect("one JSON object per line"))
        .collect();
    assert_eq!(lines.len(), 2, "{text}");
    for (line, mode) in lines.iter().zip(["conventional", "vibratory"]) {
        assert_eq!(line["mode"], mode);
        // The middle of the first pass, τ_p/2 = 0.075 s, to within one grit.
        assert!(
            (line["t_s"].as_f64().unwrap() - 0.075).abs() < 1e-4,
            "{line}"
        );
        for key in [
            "depth_um",
            "wheel_speed_m_per_s",
            "wheel_diameter_mm",
            "grit_spacing_mm",
            "work_speed_m_per_min",
            "contact_length_mm",
            "max_chip_thickness_um",
            "mean_chip_thickness_um",
            "profile_angle_deg",
        ] {
            assert!(
                line[key].as_f64().is_some_and(f64::is_finite),
                "{key}: {line}"
            );
        }
    }
    let ranges = &lines[1]["over_exciter_period"]["max_chip_thickness_um"];
    assert!(ranges["min"].as_f64().unwrap() < ranges["max"].as_f64().unwrap());
    assert!(lines[0].get("over_exciter_period").is_none());
}
