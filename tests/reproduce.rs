//! `vibrogrind reproduce --quick`: the report's structure, and the physics that must
//! hold whatever the parameters.

// Tests may unwrap: a failure is the test failing.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{root, scene};

use std::path::Path;
use std::process::Command;

use vibrogrind::analysis::relief;
use vibrogrind::reproduce::{self, Options, Verdict};
use vibrogrind::scene::Mode;
use vibrogrind::sim;

#[test]
fn quick_reproduction_writes_the_report_its_figures_and_data() {
    let out = std::env::temp_dir().join("vibrogrind-tests/reproduce");
    let _ = std::fs::remove_dir_all(&out);
    let status = Command::new(env!("CARGO_BIN_EXE_vibrogrind"))
        .args(["reproduce", "--quick", "--out"])
        .arg(&out)
        .current_dir(root())
        .output()
        .unwrap();
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("| claim | paper | model | verdict |"));
    // A quick report says so at its top, before any figure.
    let warning = report
        .find("**A quick report**")
        .expect("the quick warning");
    assert!(warning < report.find("| claim |").unwrap());
    // The model options' table: the contact filter brings the gain per pass below 1.
    let filter_row = report
        .lines()
        .find(|l| l.starts_with("| `contact.filter = \"uniform\"` | paper, conventional"))
        .expect("the model options' table");
    let gains: Vec<f64> = filter_row
        .split('|')
        .nth(3)
        .unwrap()
        .split('→')
        .map(|g| g.trim().parse().unwrap())
        .collect();
    assert!(gains[0] > 1.0 && gains[1] < 1.0, "{filter_row}");
    for claim in [
        "resonance of the idle spindle in x",
        "dynamic relief β",
        "G-ratio",
        "gyroscopic",
    ] {
        assert!(report.contains(claim), "report misses the claim on {claim}");
    }
    // Every figure the report shows exists, is an SVG and has a CSV of its data.
    let figures: Vec<&str> = report
        .split("](")
        .skip(1)
        .filter_map(|s| s.split(')').next())
        .collect();
    assert!(figures.len() >= 10, "{figures:?}");
    for f in &figures {
        let svg = std::fs::read_to_string(out.join(f)).unwrap_or_else(|_| panic!("{f} missing"));
        assert!(svg.starts_with("<svg") && svg.contains("</svg>"), "{f}");
    }
    for csv in [
        "frf.csv",
        "paper-runs.csv",
        "passes.csv",
        "depth-sweep.csv",
        "wheel-life.csv",
        "beta-map.csv",
    ] {
        let text = std::fs::read_to_string(out.join(csv)).unwrap();
        let header_columns = text.lines().next().unwrap().split(',').count();
        assert!(text.lines().count() > 2, "{csv} is empty");
        assert!(
            text.lines().all(|l| l.split(',').count() == header_columns),
            "{csv} is ragged"
        );
    }
    #[cfg(feature = "viewer")]
    recording_holds_every_case(&out.join("reproduce.rrd"));
}

/// The reproduction's recording decodes and holds each case's entities.
#[cfg(feature = "viewer")]
fn recording_holds_every_case(rrd: &Path) {
    let mut f = std::fs::File::open(rrd).unwrap();
    let stores =
        rerun::ChunkStore::from_rrd_reader(&rerun::ChunkStoreConfig::DEFAULT, &mut f).unwrap();
    let entities: Vec<String> = stores
        .values()
        .flat_map(|s| s.all_entities().into_iter().map(|e| e.to_string()))
        .collect();
    for e in [
        "/reproduce/frf/x/sweep",
        "/reproduce/paper/z_rel/vibratory",
        "/reproduce/beta_map/15um",
    ] {
        assert!(
            entities.iter().any(|x| x == e),
            "{e} missing from the recording"
        );
    }
}

#[test]
fn every_claim_has_a_computed_verdict_and_a_reason_when_it_disagrees() {
    let opts = Options {
        quick: true,
        threads: 2,
        progress: None,
    };
    let rep = reproduce::reproduce(&root().join("scenes"), &opts).unwrap();
    // The actual depth is judged per regime (contact kept, intermittent cutting):
    // the quick sweep's 140 Hz keeps contact, its 300 Hz does not.
    let depth_claims = rep
        .claims
        .iter()
        .filter(|c| c.claim.starts_with("vibration gives a higher actual depth"))
        .count();
    assert_eq!(depth_claims, 2);
    // Each regime is judged point by point, by one rule whatever the grid.
    let points = rep.depth_sweep.points();
    for c in rep
        .claims
        .iter()
        .filter(|c| c.claim.starts_with("vibration gives a higher actual depth"))
    {
        let intermittent = c.claim.ends_with("intermittently");
        let row: Vec<_> = points
            .iter()
            .filter(|p| (p.out_of_contact > reproduce::INTERMITTENT) == intermittent)
            .collect();
        let more = row.iter().filter(|p| p.removes_more()).count();
        assert_eq!(
            c.verdict,
            Verdict::by_points(more, row.len()),
            "{}",
            c.claim
        );
        let counted = format!("more at {more} of {} points", row.len());
        assert!(c.model.starts_with(&counted), "{}", c.model);
    }
    // What grows in the conventional run is shown: the 3 s run's line at the root
    // grows, pass by pass in contact, at the gain the pass before predicts.
    let judged: Vec<_> = rep
        .long_passes
        .iter()
        .filter(|p| p.pass >= 11 && p.out_of_contact_share == 0.0)
        .filter_map(|p| Some((p.pass, p.line_growth? / p.predicted_gain? - 1.0)))
        .collect();
    assert!(judged.len() >= 5, "{judged:?}");
    for (pass, off) in judged {
        assert!(
            off.abs() < 0.015,
            "pass {pass}: {:+.2} % off the gain",
            100.0 * off
        );
    }
    assert_eq!(rep.claims.len(), 9);
    // Both growth rows follow one rule: the rightmost root at the passes' own depths.
    let grows = |ps: &[vibrogrind::session::PassStability]| {
        ps.iter()
            .filter_map(|p| p.analysis)
            .any(|a| a.gain_per_pass > 1.0)
    };
    let verdict = |prefix: &str| {
        rep.claims
            .iter()
            .find(|c| c.claim.starts_with(prefix))
            .unwrap()
            .verdict
    };
    assert_eq!(
        verdict("conventional: the relative z vibration grows") == Verdict::Agrees,
        grows(&rep.pass_stability_conventional)
    );
    assert_eq!(
        verdict("vibratory: relative z vibration stays") == Verdict::Disagrees,
        grows(&rep.pass_stability_vibratory)
    );
    for c in &rep.claims {
        assert!(!c.model.is_empty());
        if c.verdict != Verdict::Agrees {
            assert!(c.reason.len() > 40, "{}: no reason", c.claim);
        }
    }
    // The sweep and the receptance of the same structure peak together.
    for frf in [&rep.frf_x, &rep.frf_z] {
        assert!((frf.peak_sweep_hz - frf.peak_modal_hz).abs() < 0.5);
    }
    // The what-if scene shows the growing conventional chatter the paper reports.
    let growth = rep.what_if_conventional.passes[5].rms_z_rel_um
        / rep.what_if_conventional.passes[1].rms_z_rel_um;
    assert!(growth > 1.2, "what-if growth {growth}");
}

#[test]
fn vibratory_mode_without_excitation_on_the_blocked_table_gives_beta_one() {
    let mut s = scene("paper-conventional.toml");
    let o = &mut s.oscillating_table;
    o.k2_unblocked_n_per_m = o.k2_blocked_n_per_m;
    o.c2_unblocked_ns_per_m = o.c2_blocked_ns_per_m;
    s.exciter.displacement_amplitude_um = Some(0.0);
    s.validate().unwrap();
    let c = relief::compare(&s, None).unwrap();
    assert!((c.beta - 1.0).abs() < 1e-9, "β = {}", c.beta);
}

/// No vibration, no regeneration, no unbalance: at the end of a pass the machine has
/// settled, and F_n against the actual depth follows a^ε (eq. 13) over the depths.
#[test]
fn quasi_static_force_follows_the_depth_exponent() {
    let mut base = scene("paper-conventional.toml");
    base.process.workpiece_regeneration = false;
    base.process.wheel_regeneration = false;
    base.wheel.eccentricity_um = 0.0;
    base.t_end_s = vibrogrind::model::workpiece_delay_s(&base);
    let points: Vec<(f64, f64)> = [5.0, 10.0, 20.0, 40.0]
        .iter()
        .map(|d_um| {
            let mut s = base.clone();
            s.process.depth_of_cut_mm = d_um * 1e-3;
            let mut last = None;
            sim::run(&s, Mode::Conventional, 1, |x| last = Some(*x)).unwrap();
            let x = last.unwrap();
            (x.depth_m.ln(), x.f_n_n.ln())
        })
        .collect();
    let n = points.len() as f64;
    let (mx, my) = (
        points.iter().map(|p| p.0).sum::<f64>() / n,
        points.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let slope = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>()
        / points.iter().map(|p| (p.0 - mx).powi(2)).sum::<f64>();
    assert!((slope - base.process.epsilon).abs() < 1e-3, "slope {slope}");
}

#[test]
fn material_removed_is_the_integral_of_depth_width_and_feed() {
    let s = scene("paper-vibratory.toml");
    let mut samples = Vec::new();
    let m = sim::run(&s, Mode::Vibratory, 1, |x| samples.push(*x)).unwrap();
    let width_m = s.wheel.width_mm * 1e-3;
    let integral_m3: f64 = samples
        .windows(2)
        .map(|w| {
            0.5 * (w[0].depth_m * w[0].v_w_m_per_s + w[1].depth_m * w[1].v_w_m_per_s)
                * (w[1].t_s - w[0].t_s)
        })
        .sum::<f64>()
        * width_m;
    let rel = (m.material_removed_mm3 - integral_m3 * 1e9).abs() / m.material_removed_mm3;
    assert!(
        rel < 1e-9,
        "{} mm³ vs {} mm³",
        m.material_removed_mm3,
        integral_m3 * 1e9
    );
    // And the actual depth is that volume over the ground area.
    let area_m2 = width_m * s.process.workpiece_length_mm * 1e-3;
    assert!((m.actual_depth_um - integral_m3 / area_m2 * 1e6).abs() < 1e-9 * m.actual_depth_um);
}
