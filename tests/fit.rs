//! `fit`: modes recovered from receptances made from known modes (docs/model.md §2a,
//! "From a measured FRF"): exactly without noise, within stated bounds with noise, from
//! a Universal File's dataset 58 as from a CSV table, and in a round trip with
//! `frf --relative --csv`. Bad files fail with one line naming the line.
// Tests may unwrap: a failure is the test failing.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::f64::consts::PI;
use std::process::Command;

use nalgebra::Complex;
use vibrogrind::analysis::modal_fit::{self, FitError, FrfData, Term};

/// (frequency in Hz, damping ratio, stiffness in N/m): three modes in 1–500 Hz, two
/// of them 2.2 times apart and one near the band's top.
const TRUE_MODES: [(f64, f64, f64); 3] = [
    (95.0, 0.03, 5.0e7),
    (210.0, 0.03, 4.0e6),
    (330.0, 0.05, 1.5e7),
];

fn receptance(f_hz: f64) -> Complex<f64> {
    TRUE_MODES
        .iter()
        .map(|&(fr, zeta, k)| {
            let r = f_hz / fr;
            1.0 / (k * Complex::new(1.0 - r * r, 2.0 * zeta * r))
        })
        .sum()
}

/// A deterministic standard normal sequence (xorshift64*, Box–Muller).
struct Noise(u64);

impl Noise {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let (u, v) = (self.uniform().max(1e-300), self.uniform());
        (-2.0 * u.ln()).sqrt() * (2.0 * PI * v).cos()
    }
}

/// The three modes' receptance at 1–500 Hz in 0.5 Hz steps, with complex Gaussian
/// noise of `relative` times |H| at each point plus `floor` times the peak |H|.
fn synthetic(relative: f64, floor: f64) -> FrfData {
    let freq_hz: Vec<f64> = (2..=1000).map(|k| 0.5 * f64::from(k)).collect();
    let peak = freq_hz
        .iter()
        .map(|&f| receptance(f).norm())
        .fold(0.0, f64::max);
    let mut noise = Noise(0x9e37_79b9_7f4a_7c15);
    let h_m_per_n = freq_hz
        .iter()
        .map(|&f| {
            let h = receptance(f);
            let mut n = || Complex::new(noise.normal(), noise.normal());
            h + n() * (relative * h.norm()) + n() * (floor * peak)
        })
        .collect();
    FrfData { freq_hz, h_m_per_n }
}

#[test]
fn a_noiseless_receptance_gives_its_modes_back() {
    let fit = modal_fit::fit(&synthetic(0.0, 0.0), 3).unwrap();
    assert!(fit.misfit < 1e-9, "{}", fit.misfit);
    for (m, &(f, zeta, k)) in fit.modes.iter().zip(&TRUE_MODES) {
        assert!((m.frequency_hz / f - 1.0).abs() < 1e-9, "{m:?}");
        assert!((m.damping_ratio / zeta - 1.0).abs() < 1e-7, "{m:?}");
        assert!((m.stiffness_n_per_m / k - 1.0).abs() < 1e-7, "{m:?}");
        assert!(m.residue_phase_deg.abs() < 1e-5, "{m:?}");
    }
}

/// With 1 % noise on every point and 0.1 % of the peak besides, the frequencies come
/// back within 0.05 %, the damping ratios within 2 % and the stiffnesses within 1 %
/// (docs/model.md §2a gives the table, from the same data in
/// `tests/fixtures/fit/three-modes-noisy.csv`).
#[test]
fn a_noisy_receptance_gives_its_modes_back_within_bounds() {
    let fit = modal_fit::fit(&synthetic(0.01, 0.001), 3).unwrap();
    assert_eq!(fit.modes.len(), 3);
    for (m, &(f, zeta, k)) in fit.modes.iter().zip(&TRUE_MODES) {
        assert!((m.frequency_hz / f - 1.0).abs() < 5e-4, "{m:?}");
        assert!((m.damping_ratio / zeta - 1.0).abs() < 0.02, "{m:?}");
        assert!((m.stiffness_n_per_m / k - 1.0).abs() < 0.01, "{m:?}");
    }
    // The misfit is the noise's own size, not more.
    assert!(fit.misfit < 0.01, "{}", fit.misfit);
}

/// The noisy receptance as a CSV table, as `fit` reads it: the file the docs' table
/// comes from is this data (`VIBROGRIND_UPDATE_FIXTURES=1` rewrites it).
#[test]
fn the_noisy_table_in_the_fixtures_is_the_synthetic_receptance() {
    let data = synthetic(0.01, 0.001);
    let mut text = String::from("freq_hz,re_m_per_n,im_m_per_n\n");
    for (f, h) in data.freq_hz.iter().zip(&data.h_m_per_n) {
        text.push_str(&format!("{f},{:.9e},{:.9e}\n", h.re, h.im));
    }
    let file = common::root().join("tests/fixtures/fit/three-modes-noisy.csv");
    if std::env::var_os("VIBROGRIND_UPDATE_FIXTURES").is_some() {
        std::fs::create_dir_all(file.parent().unwrap()).unwrap();
        std::fs::write(&file, &text).unwrap();
    }
    assert_eq!(
        std::fs::read_to_string(&file).unwrap(),
        text,
        "{} is stale: VIBROGRIND_UPDATE_FIXTURES=1 rewrites it",
        file.display()
    );
}

/// Dataset 58 as modal-test software writes it: the six header records, the
/// function's records 6–11, complex double values at even spacing.
fn uff58(data: &FrfData) -> String {
    let f0 = data.freq_hz[0];
    let df = data.freq_hz[1] - f0;
    let mut s =
        String::from("    -1\n    58\nsynthetic FRF\nNONE\n24-DEC-26 00:00:00\nNONE\nNONE\n");
    s.push_str("    4         1    1         0       NONE    1   3       NONE    1   3\n");
    s.push_str(&format!(
        "         6{:10}         1  {:.6e}  {:.6e}  0.00000e+00\n",
        data.freq_hz.len(),
        f0,
        df
    ));
    s.push_str("        18    0    0    0 Frequency            Hz\n");
    s.push_str("         8    1    0    0 Displacement         m\n");
    s.push_str("        13    0    1    0 Force                N\n");
    s.push_str("         0    0    0    0 NONE                 NONE\n");
    for pair in data.h_m_per_n.chunks(2) {
        for h in pair {
            s.push_str(&format!("{:20.12E}{:20.12E}", h.re, h.im));
        }
        s.push('\n');
    }
    s.push_str("    -1\n");
    s
}

#[test]
fn dataset_58_reads_as_the_table_does() {
    let data = synthetic(0.01, 0.001);
    let read = modal_fit::parse_uff58(&uff58(&data)).unwrap();
    assert_eq!(read.freq_hz.len(), data.freq_hz.len());
    for (a, b) in read.h_m_per_n.iter().zip(&data.h_m_per_n) {
        assert!((a - b).norm() <= 1e-11 * b.norm(), "{a} against {b}");
    }
    let (from_file, direct) = (
        modal_fit::fit(&read, 3).unwrap(),
        modal_fit::fit(&data, 3).unwrap(),
    );
    for (a, b) in from_file.modes.iter().zip(&direct.modes) {
        assert!((a.frequency_hz / b.frequency_hz - 1.0).abs() < 1e-9);
        assert!((a.stiffness_n_per_m / b.stiffness_n_per_m - 1.0).abs() < 1e-7);
    }
    // A mobility is refused: record 9 says velocity (11).
    let mobility = uff58(&data).replacen(
        "         8    1    0    0 Displacement",
        "        11    1    0    0 Velocity    ",
        1,
    );
    let err = modal_fit::parse_uff58(&mobility).unwrap_err();
    assert!(matches!(err, FitError::Data { line: 11, .. }), "{err}");
}

fn vibrogrind(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_vibrogrind"))
        .args(args)
        .current_dir(common::root())
        .output()
        .unwrap()
}

/// `frf --relative --csv` of the machine given by its modes, then `fit`: the
/// scene's modes come back (the table drive does not move the contact vertically).
#[test]
fn frf_out_and_fit_in_give_the_scene_s_modes_back() {
    let dir = std::env::temp_dir().join(format!("vibrogrind-fit-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("frf.csv");
    let out = vibrogrind(&[
        "frf",
        "scenes/what-if-modal-machine.toml",
        "--relative",
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = vibrogrind(&[
        "fit",
        csv.to_str().unwrap(),
        "--modes",
        "2",
        "--json",
        "--out",
        dir.join("fit").to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let fit: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let scene = common::scene("what-if-modal-machine.toml");
    let mut want: Vec<_> = scene.structure_modes.iter().collect();
    want.sort_by(|a, b| a.frequency_hz.total_cmp(&b.frequency_hz));
    for (got, m) in fit["modes"].as_array().unwrap().iter().zip(want) {
        let rel = |key: &str, v: f64| (got[key].as_f64().unwrap() / v - 1.0).abs();
        assert!(rel("frequency_hz", m.frequency_hz) < 1e-7, "{got}");
        assert!(rel("damping_ratio", m.damping_ratio) < 1e-6, "{got}");
        assert!(
            rel("stiffness_n_per_m", m.stiffness_n_per_m.unwrap()) < 1e-6,
            "{got}"
        );
    }
    for file in [
        "fit.md",
        "fit.csv",
        "fit-magnitude.svg",
        "fit-phase.svg",
        "fit.rrd",
    ] {
        assert!(dir.join("fit").join(file).is_file(), "{file} missing");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_bad_table_fails_with_one_line_naming_it() {
    let text = "freq_hz,re_m_per_n,im_m_per_n\n1,1e-7,-1e-9\n2,oops,-2e-9\n";
    let err = modal_fit::parse_csv(text, Term::Zz).unwrap_err();
    assert_eq!(err.to_string(), "line 3: «oops» is not a finite number");
    let falling = "freq_hz,re_m_per_n,im_m_per_n\n2,1e-7,-1e-9\n1,1e-7,-2e-9\n";
    let err = modal_fit::parse_csv(falling, Term::Zz).unwrap_err();
    assert!(
        err.to_string().starts_with("line 3: frequency 1 Hz"),
        "{err}"
    );
    let dir = std::env::temp_dir().join(format!("vibrogrind-badfit-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("bad.csv");
    std::fs::write(&file, text).unwrap();
    let out = vibrogrind(&["fit", file.to_str().unwrap(), "--modes", "1"]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
    assert!(
        stderr.contains("bad.csv") && stderr.contains("line 3"),
        "{stderr}"
    );
    // More modes than the band holds.
    let few = modal_fit::fit(&synthetic(0.0, 0.0), 0).unwrap_err();
    assert!(matches!(few, FitError::Modes { .. }));
    std::fs::remove_dir_all(&dir).unwrap();
}
