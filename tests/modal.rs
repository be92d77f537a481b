//! A machine given by its modes (docs/model.md §2a): the modes come back from the
//! structure as entered, its receptance is the modes' sum, and a one-mode machine
//! reproduces the textbook regenerative stability boundary (Tlusty; Altintas,
//! *Manufacturing Automation*, 2nd ed., §4.3): with G(iω) the oriented receptance at
//! the contact, the process is marginally stable where k_p = −1/(2·Re G(ω_c)), and
//! the delay τ that puts the root there solves e^{−iω_cτ} = −Ḡ/G. Runs started in
//! the steady cut on each side of it decay and grow as the analysis predicts.
// Tests may unwrap: a failure is the test failing.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::f64::consts::PI;

use nalgebra::Complex;
use vibrogrind::analysis::stability::{self, Options, Process};
use vibrogrind::model::Structure;
use vibrogrind::scene::{Mode, Scene, Side, StructureMode};

const F_N_HZ: f64 = 210.0;
const ZETA: f64 = 0.03;
const K_N_PER_M: f64 = 4.0e6;

fn mode(side: Side, f: f64, zeta: f64, k: f64, shape: [f64; 2]) -> StructureMode {
    StructureMode {
        side,
        frequency_hz: f,
        damping_ratio: zeta,
        stiffness_n_per_m: Some(k),
        mass_kg: None,
        shape_x: shape[0],
        shape_z: shape[1],
    }
}

#[test]
fn the_modes_come_back_as_entered() {
    let mut sc = common::scene("paper-conventional.toml");
    sc.structure_modes = vec![
        mode(Side::Wheel, 210.0, 0.03, 4.0e6, [0.6, 0.8]),
        mode(Side::Workpiece, 95.0, 0.05, 5.0e7, [0.0, 2.0]),
    ];
    sc.validate().unwrap();
    let s = Structure::new(&sc, Mode::Conventional);
    let modes = s.modes();
    // The two modes and the table drive's two (u1 and u2 along the feed).
    assert_eq!(modes.len(), 4, "{modes:?}");
    let find = |f: f64| {
        modes
            .iter()
            .find(|m| (m.frequency_hz - f).abs() < 1e-9 * f)
            .unwrap_or_else(|| panic!("no mode at {f} Hz in {modes:?}"))
    };
    let wheel = find(210.0);
    assert!((wheel.damping_ratio - 0.03).abs() < 1e-12);
    // Stiffness along the shape 4e6 N/m: along x it is k/0.6², along z k/0.8².
    let [kx, kz] = wheel.contact_stiffness_n_per_m;
    assert!((kx / (4.0e6 / 0.36) - 1.0).abs() < 1e-12, "{kx}");
    assert!((kz / (4.0e6 / 0.64) - 1.0).abs() < 1e-12, "{kz}");
    let table = find(95.0);
    assert!((table.damping_ratio - 0.05).abs() < 1e-12);
    assert!((table.contact_stiffness_n_per_m[1] / 5.0e7 - 1.0).abs() < 1e-12);
    assert!(table.contact_stiffness_n_per_m[0].is_infinite());
    // The relative receptance in z is the two modes' sum (the feed coordinates do
    // not move the contact vertically).
    let f = 180.0;
    let h = |fhz: f64, zeta: f64, k: f64| {
        let r = f / fhz;
        1.0 / (k * Complex::new(1.0 - r * r, 2.0 * zeta * r))
    };
    let rel_z = s.wheel_z - s.work_z;
    let got = s.receptance(f, &rel_z, &rel_z);
    let want = h(210.0, 0.03, 4.0e6) * 0.64 + h(95.0, 0.05, 5.0e7);
    assert!(
        (got - want).norm() < 1e-9 * want.norm(),
        "{got} against {want}"
    );
    // The view moves the wheel head by the wheel mode's displacement, and the
    // oscillating table by the table mode's (no tilts).
    let mut q = nalgebra::SVector::<f64, 8>::zeros();
    q[vibrogrind::model::MODAL_SLOTS[0]] = 1e-6;
    q[vibrogrind::model::MODAL_SLOTS[1]] = 2e-6;
    let drawn = s.view * q;
    use vibrogrind::model::dof;
    assert!((drawn[dof::X4] - 0.6e-6).abs() < 1e-18);
    assert!((drawn[dof::Z4] - 0.8e-6).abs() < 1e-18);
    assert!((drawn[dof::Z2] - 2e-6).abs() < 1e-18);
    assert_eq!(drawn[dof::A4X], 0.0);
    assert_eq!(drawn[dof::A2Y], 0.0);
}

/// The textbook case: one vertical wheel mode, no tangential force (μ = 0), no wheel
/// regeneration or wear, no unbalance; a constant contact stiffness k3 in series.
fn one_mode_machine() -> Scene {
    let mut sc = common::scene("paper-conventional.toml");
    sc.structure_modes = vec![mode(Side::Wheel, F_N_HZ, ZETA, K_N_PER_M, [0.0, 1.0])];
    sc.process.force_ratio = 0.0;
    sc.process.wheel_regeneration = false;
    sc.wheel.wear_coefficient_mm3_per_n_m = 0.0;
    sc.wheel.eccentricity_um = 0.0;
    sc
}

/// The oriented receptance G = H_zz + 1/k3 of the one-mode machine.
fn textbook_receptance(sc: &Scene, f_hz: f64) -> Complex<f64> {
    let r = f_hz / F_N_HZ;
    1.0 / (K_N_PER_M * Complex::new(1.0 - r * r, 2.0 * ZETA * r)) + 1.0 / sc.contact.k3_n_per_m
}

/// The one-mode machine on its textbook boundary at the frequency of the most
/// negative Re G, with the force coefficient scaled by `factor`; and that frequency.
fn on_the_boundary(factor: f64) -> (Scene, f64) {
    let mut sc = one_mode_machine();
    // Re H is most negative at ω = ω_n·√(1 + 2ζ).
    let f_c = F_N_HZ * (1.0 + 2.0 * ZETA).sqrt();
    let g = textbook_receptance(&sc, f_c);
    let k_lim = -1.0 / (2.0 * g.re);
    // e^{−iωτ} = −Ḡ/G: τ = (2·arg G − π + 2πN)/ω, the N that puts τ nearest 0.15 s.
    let w = 2.0 * PI * f_c;
    let base = 2.0 * g.arg() - PI;
    let n = ((0.15 * w - base) / (2.0 * PI)).round();
    let tau = (base + 2.0 * PI * n) / w;
    sc.process.feed_m_per_min = 60.0 * sc.process.workpiece_length_mm * 1e-3 / tau;
    // A whole number of steps per pass near the paper's step, so that a run's pass
    // starts fall on its steps (twin runs choose their own step).
    sc.solver.step_s = tau / (tau / sc.solver.step_s).round();
    // k_p = ε·F0/a0 is proportional to the force coefficient at a fixed depth.
    let k_p = Process::new(&sc, Mode::Conventional, None)
        .unwrap()
        .point()
        .process_stiffness_n_per_m;
    sc.process.force_coefficient_n_per_mm2 *= factor * k_lim / k_p;
    sc.validate().unwrap();
    (sc, f_c)
}

#[test]
fn one_mode_reproduces_the_textbook_stability_boundary() {
    let (sc, f_c) = on_the_boundary(1.0);
    let a = stability::analyse(&sc, &Options::default()).unwrap();
    assert!(
        (a.gain_per_pass - 1.0).abs() < 1e-6,
        "on the textbook boundary the gain per pass is ×{}",
        a.gain_per_pass
    );
    assert!(
        (a.chatter_frequency_hz - f_c).abs() < 1e-6 * f_c,
        "the root lies at {} Hz, the textbook's {f_c} Hz",
        a.chatter_frequency_hz
    );
    // The absolute limit, over every delay: k_lim = −1/(2·min Re G).
    let k_lim = -1.0 / (2.0 * textbook_receptance(&sc, f_c).re);
    let analysis = a.limit_stiffness_n_per_m.unwrap();
    assert!(
        (analysis / k_lim - 1.0).abs() < 1e-4,
        "limit stiffness {analysis:.6e} N/m against the textbook's {k_lim:.6e}"
    );
    assert!((a.margin.unwrap() - 1.0).abs() < 1e-4, "{:?}", a.margin);
    assert!(a.root_check.confirmed);
    for (factor, grows) in [(0.9, false), (1.1, true)] {
        let (sc, _) = on_the_boundary(factor);
        let a = stability::analyse(&sc, &Options::default()).unwrap();
        assert_eq!(
            a.gain_per_pass > 1.0,
            grows,
            "×{factor} the limit: gain ×{}",
            a.gain_per_pass
        );
    }
}

/// Twin runs of the full simulator (docs/model.md §8.6) started in the steady cut,
/// one seeded with a waviness at the textbook chatter frequency: at 0.8 and 1.25
/// times the limit the seed's response decays and grows pass by pass as the
/// analysis's root says (×0.831 and ×1.164 per pass, to 2e-4 here).
#[test]
fn one_mode_runs_decay_and_grow_as_predicted_on_each_side_of_the_boundary() {
    use vibrogrind::analysis::stability::twin;
    for (factor, grows) in [(0.8, false), (1.25, true)] {
        let (sc, f_c) = on_the_boundary(factor);
        let run = twin::measure(&sc, Mode::Conventional, &[f_c], &Default::default(), None)
            .unwrap()
            .remove(0);
        assert_eq!(
            run.gain_per_pass > 1.0,
            grows,
            "×{factor} the limit: the run's waviness changes ×{:.4} per pass",
            run.gain_per_pass
        );
        assert!(
            (run.gain_per_pass / run.analysis_gain_per_pass - 1.0).abs() < 1e-3,
            "×{factor} the limit: the run's waviness changes ×{:.4} per pass, the analysis says ×{:.4}",
            run.gain_per_pass,
            run.analysis_gain_per_pass
        );
    }
}
