//! `vibrogrind stability`: the gain per pass of the regenerative loop, its growth
//! rate, margin and roots; optionally measured by twin runs.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};

use vibrogrind::analysis::stability::chart::{self, ChartAxis};
use vibrogrind::analysis::stability::{self, Stability, twin};
use vibrogrind::report;
use vibrogrind::session::{self, PassReport, PassStability};

use super::{Bar, Unit, load};

#[derive(clap::Args)]
pub(super) struct StabilityArgs {
    scene: PathBuf,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
    /// Write the gain spectrum |P(iω)| to this CSV file.
    #[arg(long)]
    csv: Option<PathBuf>,
    /// Operating depth a0 in µm (default: steady infeed at the set depth).
    #[arg(long = "depth")]
    depth_um: Option<f64>,
    /// Also measure the gain with twin runs of the simulator, at the depth analysed.
    #[arg(long)]
    twin: bool,
    /// Seed the twin runs at this frequency in Hz instead of the fastest roots (give
    /// it again for more: a line a run or an impact test rang at); implies --twin.
    #[arg(long = "twin-at", value_name = "HZ")]
    twin_at_hz: Vec<f64>,
    /// A chart axis, KEY=from:to:n (give two): wheel_speed_m_per_s,
    /// work_speed_m_per_min, depth_um, exciter_frequency_hz, exciter_amplitude_um,
    /// bearing_damping_factor, or any numeric scene key (spindle.k4z_n_per_m,
    /// structure_modes[0].frequency_hz), several tied with + taking the same value.
    #[arg(long = "chart", value_name = "KEY=from:to:n")]
    charts: Vec<ChartAxis>,
    /// Folder for the CSV, SVG and .rrd files (default with a chart:
    /// stability/<scene>).
    #[arg(long)]
    out: Option<PathBuf>,
}

impl StabilityArgs {
    pub(super) fn run(&self) -> Result<()> {
        stability(self)
    }
}

fn stability(args: &StabilityArgs) -> Result<()> {
    if let Some(f) = args
        .twin_at_hz
        .iter()
        .find(|f| !(f.is_finite() && **f > 0.0))
    {
        bail!("--twin-at {f}: a seed frequency must be a positive number of hertz");
    }
    let scene = load(&args.scene)?;
    let opts = stability::Options {
        depth_m: args.depth_um.map(|d| d * 1e-6),
    };
    let result = stability::analyse(&scene, &opts)?;
    // The scene's own passes, each analysed at its own mean depth with the
    // parameters in force in it, as the recording shows them: the spark-out passes
    // cut far less than the set depth, and ring at another frequency.
    let bar = Bar::new(Unit::SimulatedSeconds);
    let run = session::reports(
        &scene,
        &[scene.mode],
        false,
        Some(bar.progress()),
        |_, _| {},
    );
    bar.finish();
    let passes: Vec<PassStability> = run?
        .runs
        .iter()
        .flat_map(|r| r.passes.iter().map(PassReport::stability))
        .collect();
    if let Some(path) = args.csv.as_deref() {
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
    let twins = if args.twin || !args.twin_at_hz.is_empty() {
        twin_runs(&scene, &result, &opts, &args.twin_at_hz)?
    } else {
        Vec::new()
    };
    let chart = chart_of(args, &scene)?;
    // Files go to --out, or with a chart to stability/<scene>.
    let out: Option<PathBuf> = args.out.clone().or_else(|| {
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
        v["passes"] = serde_json::to_value(&passes)?;
        if args.twin || !args.twin_at_hz.is_empty() {
            v["twin_runs"] = serde_json::to_value(&twins)?;
        }
        if let Some(c) = &chart {
            v["chart"] = serde_json::to_value(c)?;
        }
        say!("{}", serde_json::to_string_pretty(&v)?)?;
        return Ok(());
    }
    print_text(&args.scene, &result)?;
    print_passes(&passes)?;
    print_studies(&result, &twins, chart.as_ref(), out.as_deref())
}

/// Twin runs of the simulator at the operating point analysed, seeded at `at_hz` or,
/// if none are given, at its fastest roots (the vibratory process's Floquet root
/// first).
fn twin_runs(
    scene: &vibrogrind::scene::Scene,
    result: &Stability,
    opts: &stability::Options,
    at_hz: &[f64],
) -> Result<Vec<twin::TwinRun>> {
    let mut freqs = vec![result.chatter_frequency_hz];
    freqs.extend(
        result
            .roots
            .iter()
            .map(|r| r.frequency_hz)
            .filter(|f| (f - result.chatter_frequency_hz).abs() > 0.5)
            .take(2),
    );
    if !at_hz.is_empty() {
        freqs = at_hz.to_vec();
    }
    let bar = Bar::new(Unit::Items("twin runs"));
    let runs = twin::measure(
        scene,
        scene.mode,
        &freqs,
        &twin::TwinOptions {
            depth_m: opts.depth_m,
            ..twin::TwinOptions::default()
        },
        Some(&bar.progress()),
    );
    bar.finish();
    Ok(runs?)
}

/// The chart the two `--chart` axes ask for, if any.
fn chart_of(
    args: &StabilityArgs,
    scene: &vibrogrind::scene::Scene,
) -> Result<Option<chart::Chart>> {
    match args.charts.as_slice() {
        [] => Ok(None),
        [x, y] => {
            let bar = Bar::new(Unit::Items("points"));
            let c = chart::chart(scene, x, y, Some(&bar.progress()));
            bar.finish();
            Ok(Some(c?))
        }
        _ => bail!(
            "--chart: give two axes, as in --chart depth_um=1:20:50 --chart work_speed_m_per_min=1:20:50"
        ),
    }
}

/// The twin runs, the chart and where the files went, in words.
fn print_studies(
    result: &Stability,
    twins: &[twin::TwinRun],
    chart: Option<&chart::Chart>,
    out: Option<&Path>,
) -> Result<()> {
    for t in twins {
        say!(
            "twin runs at a0 = {:.4} µm seeded at {:.3} Hz: mode at {:.3} Hz, gain per pass {:.5} (the analysis' root there: ×{:.5} at {:.3} Hz); {}",
            result.operating_depth_um,
            t.frequency_hz,
            t.mode_frequency_hz,
            t.gain_per_pass,
            t.analysis_gain_per_pass,
            t.analysis_frequency_hz,
            t.solver.describe()
        )?;
    }
    if let Some(c) = chart {
        let (lo, hi) = c
            .points
            .iter()
            .map(|p| p.gain_per_pass)
            .filter(|g| g.is_finite())
            .fold((f64::MAX, f64::MIN), |(a, b), g| (a.min(g), b.max(g)));
        let (xk, yk) = (c.x.parameter.key(), c.y.parameter.key());
        say!(
            "chart {xk} × {yk}: {} points in {:.2} s, gain per pass {lo:.4} … {hi:.4}; the boundary (gain 1) in {} pieces",
            c.points.len(),
            c.wall_s,
            c.boundary.len()
        )?;
        let failed: Vec<_> = c.failures().collect();
        if !failed.is_empty() {
            say!(
                "{} of {} points failed (grey in the chart, `failure` in its CSV and JSON):",
                failed.len(),
                c.points.len()
            )?;
            const NAMED: usize = 5;
            for p in failed.iter().take(NAMED) {
                say!(
                    "  {xk} = {}, {yk} = {}: {}",
                    p.x,
                    p.y,
                    p.failure.as_deref().unwrap_or_default()
                )?;
            }
            if failed.len() > NAMED {
                say!("  and {} more", failed.len() - NAMED)?;
            }
        }
    }
    if let Some(dir) = out {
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
    vibrogrind::viz::save_stability(
        &report::stability::Figures::new(r, chart),
        &report::summary_markdown(r, chart, twins),
        &file,
    )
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
        "operating point: depth a0 = {:.4} µm ({}), F0 = {:.3} N, k_p = {:.4e} N/m, c_v = {:.4e} N·s/m",
        r.operating_depth_um,
        "steady infeed at the set depth, or --depth",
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
        "gain per pass: ×{:.5} at {:.3} Hz, the rightmost {}root ({verdict}); growth rate {:+.4} 1/s (×{:.3} per second)",
        r.gain_per_pass,
        r.chatter_frequency_hz,
        if r.harmonic.is_some() { "Floquet " } else { "" },
        r.growth_rate_per_s,
        r.growth_rate_per_s.exp()
    )?;
    say!(
        "largest pass transfer: max|P(iω)| = {:.5} at {:.2} Hz (the loop's envelope; the roots' multipliers lie below it)",
        r.max_pass_transfer.value,
        r.max_pass_transfer.frequency_hz
    )?;
    match (r.margin, r.limit_stiffness_n_per_m) {
        (Some(m), Some(k)) => say!(
            "margin k_lim/k_p = {m:.4} (k_lim = {k:.4e} N/m: {})",
            if m >= 1.0 {
                "above 1, every waviness decays whatever the delay"
            } else {
                "below 1, the pass loop can be unstable"
            }
        ),
        _ => say!("margin ∞: no cutting coefficient makes the pass loop unstable"),
    }?;
    say!(
        "no root missed: {}",
        vibrogrind::report::check_text(&r.root_check)
    )?;
    if let Some(c) = r.harmonic.as_ref().and_then(|h| h.root_check.as_ref()) {
        say!(
            "no Floquet root missed: {}",
            vibrogrind::report::floquet_check_text(c)
        )?;
    }
    if let Some(h) = &r.harmonic {
        say!(
            "vibratory: harmonic pass map with ±{} harmonics of {:.2} Hz; contact {:.1} % of the period; |v_w − v0|/v0 up to {:.3}",
            h.harmonics,
            r.exciter_frequency_hz,
            100.0 * h.contact_fraction,
            h.speed_ratio
        )?;
        say!(
            "  against the same machine with the exciter off: root ×{:.5} (change {:+.2e}), largest spectral radius {:.5} at {:.2} Hz against max|P| {:.5} (change {:+.2e})",
            h.exciter_off_gain_per_pass,
            r.gain_per_pass - h.exciter_off_gain_per_pass,
            h.max_spectral_radius.value,
            h.max_spectral_radius.frequency_hz,
            h.exciter_off_max_pass_transfer,
            h.max_spectral_radius.value - h.exciter_off_max_pass_transfer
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
    say!("fastest workpiece-loop roots (1/s, Hz, ×/pass):")?;
    for root in r.roots.iter().take(5) {
        say!(
            "  {:+.5}  {:.3} Hz  ×{:.5}",
            root.re,
            root.frequency_hz,
            (root.re * r.workpiece_delay_s).exp()
        )?;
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

/// The scene's own passes beside the analysis at each one's depth, and their verdicts.
fn print_passes(passes: &[PassStability]) -> Result<()> {
    say!(
        "the scene's passes, each analysed at its own mean depth of cut (chatter_line_um: the run's z_rel at the predicted chatter frequency, apart from the forced lines):"
    )?;
    say!(
        "pass  depth_um  gain_per_pass  chatter_hz  growth_per_s  run_dominant_hz  chatter_line_um  out_of_contact  verdict"
    )?;
    for p in passes {
        let run = p
            .run_dominant_frequency_hz
            .map_or_else(|| "–".into(), |f| format!("{f:.2}"));
        let [depth, gain, chatter, growth] = match &p.analysis {
            Some(a) => [
                format!("{:.4}", a.depth_um),
                format!("{:.5}", a.gain_per_pass),
                format!("{:.3}", a.chatter_frequency_hz),
                format!("{:+.4}", a.growth_rate_per_s),
            ],
            None => ["–".to_string(), "–".into(), "–".into(), "–".into()],
        };
        let line = p
            .chatter_line_um
            .map_or_else(|| "–".into(), |a| format!("{a:.4}"));
        say!(
            "{:>4}  {depth:>8}  {gain:>13}  {chatter:>10}  {growth:>12}  {run:>15}  {line:>15}  {:>12.1} %  {}",
            p.pass,
            100.0 * p.run_out_of_contact_share,
            p.verdict
        )?;
        if let Some(why) = &p.refused {
            say!("      no analysis: {why}")?;
        }
        if let Some(remark) = &p.remark {
            say!("      note: {remark}")?;
        }
    }
    Ok(())
}
