//! `vibrogrind stability`: the gain per pass of the regenerative loop, its growth
//! rate, margin and roots; optionally measured by twin runs.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};

use vibrogrind::analysis::stability::chart::{self, ChartAxis};
use vibrogrind::analysis::stability::{self, Stability, twin};
use vibrogrind::report;

use super::{Bar, load};

pub(super) struct StabilityArgs<'a> {
    pub scene: &'a Path,
    pub json: bool,
    pub csv: Option<&'a Path>,
    pub depth_um: Option<f64>,
    pub twin: bool,
    pub charts: &'a [ChartAxis],
    pub out: Option<&'a Path>,
}

pub(super) fn stability(args: &StabilityArgs<'_>) -> Result<()> {
    let scene = load(args.scene)?;
    let opts = stability::Options {
        depth_m: args.depth_um.map(|d| d * 1e-6),
    };
    let result = stability::analyse(&scene, &opts)?;
    if let Some(path) = args.csv {
        let mut text = String::from("frequency_hz,gain_per_pass,re,im\n");
        for p in &result.spectrum {
            writeln!(
                text,
                "{},{},{},{}",
                p.frequency_hz, p.gain_per_pass, p.re, p.im
            )?;
        }
        std::fs::write(path, text).with_context(|| format!("cannot write {}", path.display()))?;
    }
    let twins = if args.twin {
        let freqs: Vec<f64> = result
            .roots
            .iter()
            .take(3)
            .map(|r| r.frequency_hz)
            .collect();
        twin::measure(
            &scene,
            scene.mode,
            &freqs,
            twin::SEED_M,
            twin::PASSES,
            twin::SKIP,
        )?
    } else {
        Vec::new()
    };
    let chart = match args.charts {
        [] => None,
        [x, y] => {
            let bar = Bar::new();
            let c = chart::chart(&scene, x, y, Some(&bar.progress()));
            bar.finish();
            Some(c?)
        }
        _ => bail!(
            "--chart: give two axes, as in --chart depth_um=1:20:50 --chart work_speed_m_per_min=1:20:50"
        ),
    };
    // Files go to --out, or with a chart to stability/<scene>.
    let out: Option<PathBuf> = args.out.map(Path::to_path_buf).or_else(|| {
        chart.as_ref().map(|_| {
            let stem = args
                .scene
                .file_stem()
                .map_or("scene".into(), |s| s.to_string_lossy());
            Path::new("stability").join(stem.as_ref())
        })
    });
    if let Some(dir) = &out {
        report::write_stability(&result, chart.as_ref(), &twins, dir)
            .with_context(|| format!("cannot write the stability files into {}", dir.display()))?;
        save_recording(&result, chart.as_ref(), &twins, dir)?;
    }
    if args.json {
        let mut v = serde_json::to_value(&result)?;
        if args.twin {
            v["twin_runs"] = serde_json::to_value(&twins)?;
        }
        if let Some(c) = &chart {
            v["chart"] = serde_json::to_value(c)?;
        }
        say!("{}", serde_json::to_string_pretty(&v)?)?;
        return Ok(());
    }
    print_text(args.scene, &result)?;
    for t in &twins {
        say!(
            "twin runs seeded at {:.3} Hz: mode at {:.3} Hz, gain per pass {:.5} (the analysis' root there: {:.5} at {:.3} Hz)",
            t.frequency_hz,
            t.mode_frequency_hz,
            t.gain_per_pass,
            t.analysis_gain_per_pass,
            t.analysis_frequency_hz
        )?;
    }
    if let Some(c) = &chart {
        let (lo, hi) = c.points.iter().fold((f64::MAX, f64::MIN), |(a, b), p| {
            (a.min(p.gain_per_pass), b.max(p.gain_per_pass))
        });
        say!(
            "chart {} × {}: {} points in {:.2} s, gain per pass {lo:.4} … {hi:.4}",
            c.x.parameter.key(),
            c.y.parameter.key(),
            c.points.len(),
            c.wall_s
        )?;
    }
    if let Some(dir) = &out {
        say!(
            "saved the spectrum, Nyquist plot{} and stability.rrd in {}",
            if chart.is_some() { ", chart" } else { "" },
            dir.display()
        )?;
    }
    Ok(())
}

#[cfg(feature = "viewer")]
fn save_recording(
    r: &Stability,
    chart: Option<&chart::Chart>,
    twins: &[twin::TwinRun],
    dir: &Path,
) -> Result<()> {
    let file = dir.join("stability.rrd");
    vibrogrind::viz::save_stability(r, chart, &report::summary_markdown(r, chart, twins), &file)
        .with_context(|| format!("cannot save {}", file.display()))
}

#[cfg(not(feature = "viewer"))]
fn save_recording(
    _: &Stability,
    _: Option<&chart::Chart>,
    _: &[twin::TwinRun],
    _: &Path,
) -> Result<()> {
    Ok(())
}

fn print_text(path: &Path, r: &Stability) -> Result<()> {
    say!("# {} ({} process)", path.display(), r.mode)?;
    say!(
        "operating point: depth a0 = {:.4} µm, F0 = {:.3} N, k_p = {:.4e} N/m, c_v = {:.4e} N·s/m",
        r.operating_depth_um,
        r.operating_force_n,
        r.process_stiffness_n_per_m,
        r.speed_coefficient_ns_per_m
    )?;
    say!(
        "delays: τ_p = {:.4} s (workpiece), τ_s = {:.5} s (wheel)",
        r.workpiece_delay_s,
        r.wheel_delay_s
    )?;
    let verdict = if r.gain_per_pass > 1.0 {
        "a waviness there grows"
    } else {
        "every waviness decays"
    };
    say!(
        "gain per pass: {:.5} at {:.2} Hz ({verdict}); growth rate {:+.4} 1/s (×{:.3} per second)",
        r.gain_per_pass,
        r.chatter_frequency_hz,
        r.growth_rate_per_s,
        r.growth_rate_per_s.exp()
    )?;
    match r.limit_stiffness_n_per_m {
        Some(k) => say!(
            "margin k_p/k_lim = {:.4} (k_lim = {k:.4e} N/m{})",
            r.margin,
            if r.margin > 1.0 {
                ", above it: unstable"
            } else {
                ""
            }
        ),
        None => say!("margin 0: no process stiffness makes the pass loop unstable"),
    }?;
    if let Some(h) = &r.harmonic {
        say!(
            "vibratory: harmonic pass map with ±{} harmonics of {:.2} Hz; LTI gain at the same point {:.5}; contact {:.1} % of the period; |v_w − v0|/v0 up to {:.3}",
            h.harmonics,
            r.exciter_frequency_hz,
            h.lti_gain_per_pass,
            100.0 * h.contact_fraction,
            h.speed_ratio
        )?;
        say!(
            "forced waviness: {:.4} µm per pass over a flat surface, {:.4} µm once built up",
            h.forced_waviness_um,
            h.built_up_waviness_um
        )?;
    }
    if let Some(l_c) = r.contact_length_mm {
        say!(
            "contact filter: the surface met is averaged over l_c = {l_c:.3} mm ahead of the contact point (§9.1)"
        )?;
    }
    say!(
        "exciter: f·τ_p = {:.3}, pass build-up 1/|1 − P·e^(−iωτ_p)| = {:.3} at {:.2} Hz",
        r.exciter_cycles_per_pass,
        r.build_up,
        r.exciter_frequency_hz
    )?;
    say!("rightmost roots (1/s, Hz):")?;
    for root in r.roots.iter().take(5) {
        say!("  {:+.5}  {:.3} Hz", root.re, root.frequency_hz)?;
    }
    if let Some(w) = r.wheel_roots.iter().max_by(|a, b| a.re.total_cmp(&b.re)) {
        say!(
            "wheel regeneration: {} roots near n/τ_s, fastest {:+.3e} 1/s at {:.3} Hz",
            r.wheel_roots.len(),
            w.re,
            w.frequency_hz
        )?;
    }
    Ok(())
}
