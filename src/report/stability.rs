//! The stability analysis as files: the gain spectrum and its Nyquist plot, the
//! chart over two parameters (CSV and SVG), and a short markdown summary.

use std::path::Path;

use super::svg::{Diverging, HeatMap, Line, Plot};
use super::write;
use crate::analysis::contour::Segment;
use crate::analysis::stability::Stability;
use crate::analysis::stability::chart::Chart;
use crate::analysis::stability::twin::TwinRun;
use crate::reproduce::{StabilityCase, StabilityStudy};

/// One point of the gain spectrum: the largest pass transfer |P(iω)| and P itself.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpectrumPoint {
    pub frequency_hz: f64,
    pub gain_per_pass: f64,
    pub re: f64,
    pub im: f64,
}

/// A chart's gain per pass over its two parameters, as both its SVG and the
/// recording draw it.
#[derive(Debug, Clone, PartialEq)]
pub struct ChartFigure {
    pub title: String,
    pub x_key: String,
    pub x_label: String,
    pub y_key: String,
    pub y_label: String,
    pub xs: Vec<f64>,
    pub ys: Vec<f64>,
    /// `[row of y][column of x]`, NaN where the point's analysis failed.
    pub gains: Vec<Vec<f64>>,
    /// Where the gain is 1, in the axes' units.
    pub boundary: Vec<Segment>,
    /// The scene's own point.
    pub scene: (f64, f64),
}

/// What the boundary line means, in the legends of both the SVG and the recording.
pub const BOUNDARY_LABEL: &str = "gain = 1, the stability boundary: red grows, blue decays";

impl ChartFigure {
    pub fn new(c: &Chart) -> Self {
        Self {
            title: format!("gain per pass ({} process)", c.mode),
            x_key: c.x.parameter.key().to_string(),
            x_label: c.x.parameter.label().to_string(),
            y_key: c.y.parameter.key().to_string(),
            y_label: c.y.parameter.label().to_string(),
            xs: c.x.values.clone(),
            ys: c.y.values.clone(),
            gains: c.gains(),
            boundary: c.boundary.clone(),
            scene: (c.scene_x, c.scene_y),
        }
    }

    /// The chart as a heat map diverging around a gain of 1.
    pub fn heat_map(&self) -> HeatMap<'_> {
        HeatMap {
            title: &self.title,
            x_label: &self.x_label,
            y_label: &self.y_label,
            xs: self.xs.clone(),
            ys: self.ys.clone(),
            values: self.gains.clone(),
            value_label: "gain per pass",
            marker: Some(self.scene),
            diverging: Some(Diverging::GAIN),
            contour: self.boundary.clone(),
            contour_label: BOUNDARY_LABEL,
        }
    }
}

/// What one analysis draws, made once for its SVG files and its recording: the gain
/// spectrum, the roots' gains per pass at their frequencies, and the chart.
#[derive(Debug, Clone, PartialEq)]
pub struct Figures {
    pub spectrum: Vec<SpectrumPoint>,
    /// Each root's frequency and its multiplier per pass `e^(Re s·τ_p)`.
    pub roots: Vec<(f64, f64)>,
    pub chart: Option<ChartFigure>,
}

impl Figures {
    pub fn new(r: &Stability, chart: Option<&Chart>) -> Self {
        Self {
            spectrum: r
                .spectrum
                .iter()
                .map(|p| SpectrumPoint {
                    frequency_hz: p.frequency_hz,
                    gain_per_pass: p.gain_per_pass,
                    re: p.re,
                    im: p.im,
                })
                .collect(),
            roots: r
                .roots
                .iter()
                .map(|root| (root.frequency_hz, (root.re * r.workpiece_delay_s).exp()))
                .collect(),
            chart: chart.map(ChartFigure::new),
        }
    }
}

/// The unit circle, for the Nyquist plot.
fn unit_circle() -> Vec<(f64, f64)> {
    (0..=360)
        .map(|k| {
            let a = f64::from(k).to_radians();
            (a.cos(), a.sin())
        })
        .collect()
}

/// P(iω) against the unit circle, with equal axes.
fn nyquist<'a>(title: &'a str, spectrum: &[SpectrumPoint]) -> Plot<'a> {
    Plot {
        title,
        x_label: "Re P",
        y_label: "Im P",
        lines: vec![
            Line {
                label: "P(iω), 1 Hz … top",
                color: "#1f78b4",
                points: spectrum.iter().map(|p| (p.re, p.im)).collect(),
                dashed: false,
            },
            Line {
                label: "unit circle",
                color: "#888",
                points: unit_circle(),
                dashed: true,
            },
        ],
        markers: Vec::new(),
        log_y: false,
        equal_aspect: true,
        legend_clear: false,
        log_x: false,
    }
}

/// The analysis in a few lines of markdown (`stability.md`, and the recording's text).
/// The margin k_lim/k_p as text ("∞" when no cutting coefficient destabilises).
pub fn margin_text(margin: Option<f64>) -> String {
    margin.map_or_else(
        || "∞ (no cutting coefficient makes the loop unstable)".into(),
        |m| format!("{m:.4}"),
    )
}

/// What the argument count found, in a few words.
pub fn check_text(c: &crate::analysis::stability::RootCheck) -> String {
    format!(
        "{}: {} root(s) with Re s in ({:+.4}, {:+.3}) 1/s, {:.0}–{:.0} Hz, of which {} wheel-regeneration root(s)",
        if c.confirmed {
            "confirmed"
        } else {
            "NOT confirmed"
        },
        c.roots_counted,
        c.from_per_s,
        c.to_per_s,
        c.from_hz,
        c.to_hz,
        c.wheel_roots_inside
    )
}

/// What the Floquet argument count found ([`crate::analysis::stability::harmonic::Floquet::check_roots`]).
pub fn floquet_check_text(c: &crate::analysis::stability::RootCheck) -> String {
    format!(
        "{}: {} Floquet root(s) with Re s in ({:+.4}, {:+.3}) 1/s over one exciter band (Im s from 0 to 2π·{:.2} Hz, which holds each Floquet root once), {} evaluations",
        if c.confirmed {
            "confirmed"
        } else {
            "NOT confirmed"
        },
        c.roots_counted,
        c.from_per_s,
        c.to_per_s,
        c.to_hz,
        c.evaluations
    )
}

pub fn summary_markdown(r: &Stability, chart: Option<&Chart>, twins: &[TwinRun]) -> String {
    let mut s = String::new();
    put!(
        s,
        "# Stability of the {} process
",
        r.mode
    );
    put!(
        s,
        "Linearised at the operating depth a0 = {:.4} µm (steady infeed at the set depth unless `--depth` gave it), F0 = {:.3} N, process stiffness k_p = {:.4e} N/m, speed coefficient c_v = {:.4e} N·s/m; τ_p = {:.4} s, τ_s = {:.5} s.\n",
        r.operating_depth_um,
        r.operating_force_n,
        r.process_stiffness_n_per_m,
        r.speed_coefficient_ns_per_m,
        r.workpiece_delay_s,
        r.wheel_delay_s
    );
    put!(s, "| quantity | value |\n|---|---|");
    put!(
        s,
        "| gain per pass (rightmost root{}) | ×{:.5} at {:.3} Hz |",
        if r.harmonic.is_some() {
            ", Floquet"
        } else {
            ""
        },
        r.gain_per_pass,
        r.chatter_frequency_hz
    );
    put!(
        s,
        "| growth rate (its real part) | {:+.4} 1/s, ×{:.3} per second |",
        r.growth_rate_per_s,
        r.growth_rate_per_s.exp()
    );
    put!(
        s,
        "| largest pass transfer max\\|P(iω)\\| | {:.5} at {:.2} Hz |",
        r.max_pass_transfer.value,
        r.max_pass_transfer.frequency_hz
    );
    put!(
        s,
        "| margin k_lim/k_p (above 1: stable at any delay) | {} |",
        margin_text(r.margin)
    );
    put!(
        s,
        "| no root missed (argument principle) | {} |",
        check_text(&r.root_check)
    );
    if let Some(c) = r.harmonic.as_ref().and_then(|h| h.root_check.as_ref()) {
        put!(
            s,
            "| no Floquet root missed (argument principle) | {} |",
            floquet_check_text(c)
        );
    }
    if let Some(h) = &r.harmonic {
        put!(
            s,
            "| exciter off, same machine: root ×/pass, max\\|P\\| | {:.5}, {:.5} |",
            h.exciter_off_gain_per_pass,
            h.exciter_off_max_pass_transfer
        );
        put!(
            s,
            "| largest spectral radius of the pass map | {:.5} at {:.2} Hz |",
            h.max_spectral_radius.value,
            h.max_spectral_radius.frequency_hz
        );
        put!(s, "| oscillation speed / feed | {:.3} |", h.speed_ratio);
        put!(
            s,
            "| contact over the exciter period | {:.1} % |",
            100.0 * h.contact_fraction
        );
        put!(
            s,
            "| forced waviness per pass / built up | {:.4} / {:.4} µm |",
            h.forced_waviness_um,
            h.built_up_waviness_um
        );
    }
    put!(
        s,
        "| exciter f·τ_p, build-up | {:.3}, {:.3} at {:.2} Hz |",
        r.exciter_cycles_per_pass,
        r.build_up,
        r.exciter_frequency_hz
    );
    if !twins.is_empty() {
        put!(s, "\n## Twin runs\n");
        put!(s, "At {}.\n", twins[0].solver.describe());
        put!(
            s,
            "| seeded at (Hz) | mode found (Hz) | measured gain per pass | analysis |\n|---|---|---|---|"
        );
        for t in twins {
            put!(
                s,
                "| {:.3} | {:.3} | {:.5} | {:.5} |",
                t.frequency_hz,
                t.mode_frequency_hz,
                t.gain_per_pass,
                t.analysis_gain_per_pass
            );
        }
    }
    if let Some(c) = chart {
        s.push_str(&chart_markdown(c));
    }
    s
}

/// The chart's line of the summary: its size, whether its boundary lies inside it,
/// and each point that failed (the first twenty).
fn chart_markdown(c: &Chart) -> String {
    let mut s = String::new();
    put!(
        s,
        "\nChart: {} × {} ({} points, {:.2} s); {}.",
        c.x.parameter.key(),
        c.y.parameter.key(),
        c.points.len(),
        c.wall_s,
        if c.boundary.is_empty() {
            "no boundary inside it (the gain stays on one side of 1)"
        } else {
            "the black line is the boundary, where the gain is 1"
        }
    );
    const NAMED: usize = 20;
    let failed = c.failures().count();
    for p in c.failures().take(NAMED) {
        put!(
            s,
            "* failed at {} = {}, {} = {}: {}",
            c.x.parameter.key(),
            p.x,
            c.y.parameter.key(),
            p.y,
            p.failure.as_deref().unwrap_or_default()
        );
    }
    if failed > NAMED {
        put!(s, "* and {} more (the CSV names each)", failed - NAMED);
    }
    s
}

/// `stability.md`, `spectrum.csv`, `gain.svg` and `nyquist.svg` of one analysis, and
/// `chart.csv`, `chart.svg` and `chart-build-up.svg` of a chart, into `out`.
pub fn write_stability(
    r: &Stability,
    chart: Option<&Chart>,
    twins: &[TwinRun],
    out: &Path,
) -> std::io::Result<()> {
    std::fs::create_dir_all(out)?;
    write(out, "stability.md", &summary_markdown(r, chart, twins))?;
    let figures = Figures::new(r, chart);
    let mut csv = String::from("frequency_hz,gain_per_pass,re,im\n");
    for p in &figures.spectrum {
        put!(
            csv,
            "{},{},{},{}",
            p.frequency_hz,
            p.gain_per_pass,
            p.re,
            p.im
        );
    }
    write(out, "spectrum.csv", &csv)?;
    let markers = figures
        .roots
        .iter()
        .take(3)
        .map(|&(f, gain)| (f, format!("root {f:.1} Hz, ×{gain:.3}/pass")))
        .collect();
    let (f0, f1) = (
        figures.spectrum.first().map_or(0.0, |p| p.frequency_hz),
        figures.spectrum.last().map_or(1.0, |p| p.frequency_hz),
    );
    let gain = Plot {
        title: "gain per pass |P(iω)| of the workpiece loop",
        x_label: "frequency (Hz)",
        y_label: "gain per pass",
        lines: vec![
            Line {
                label: "|P(iω)|",
                color: "#1f78b4",
                points: figures
                    .spectrum
                    .iter()
                    .map(|p| (p.frequency_hz, p.gain_per_pass))
                    .collect(),
                dashed: false,
            },
            Line {
                label: "neutral: 1",
                color: "#888",
                points: vec![(f0, 1.0), (f1, 1.0)],
                dashed: true,
            },
        ],
        markers,
        log_y: false,
        equal_aspect: false,
        legend_clear: false,
        log_x: false,
    };
    write(out, "gain.svg", &gain.to_svg())?;
    let nyquist = nyquist(
        "P(iω) against the unit circle (outside: the waviness grows)",
        &figures.spectrum,
    );
    write(out, "nyquist.svg", &nyquist.to_svg())?;
    if let (Some(c), Some(f)) = (chart, &figures.chart) {
        write_chart_files(c, f, out, "chart")?;
    }
    Ok(())
}

/// `<stem>.csv`, `<stem>.svg` (gain per pass, `figure`) and `<stem>-build-up.svg`.
fn write_chart_files(
    c: &Chart,
    figure: &ChartFigure,
    out: &Path,
    stem: &str,
) -> std::io::Result<()> {
    let (xk, yk) = (c.x.parameter.key(), c.y.parameter.key());
    let mut csv = format!(
        "{xk},{yk},gain_per_pass,growth_rate_per_s,chatter_frequency_hz,build_up,failure\n"
    );
    for p in &c.points {
        // A reason is quoted, its own quotes doubled (RFC 4180).
        let failure = p
            .failure
            .as_deref()
            .map_or(String::new(), |f| format!("\"{}\"", f.replace('"', "\"\"")));
        put!(
            csv,
            "{},{},{},{},{},{},{failure}",
            p.x,
            p.y,
            p.gain_per_pass,
            p.growth_rate_per_s,
            p.chatter_frequency_hz,
            p.build_up
        );
    }
    write(out, &format!("{stem}.csv"), &csv)?;
    // The boundary, piece by piece: for a chart over a speed and the depth, the
    // stability lobes.
    let mut lobes = format!("piece,{xk},{yk}\n");
    for (k, [p, q]) in c.boundary.iter().enumerate() {
        put!(lobes, "{k},{},{}\n{k},{},{}", p.0, p.1, q.0, q.1);
    }
    write(out, &format!("{stem}-boundary.csv"), &lobes)?;
    let nx = c.x.values.len();
    let rows = |f: fn(&crate::analysis::stability::chart::ChartPoint) -> f64| -> Vec<Vec<f64>> {
        c.points
            .chunks(nx)
            .map(|row| row.iter().map(f).collect())
            .collect()
    };
    write(out, &format!("{stem}.svg"), &figure.heat_map().to_svg())?;
    let build = HeatMap {
        title: "pass build-up of the exciter's waviness 1/|1 − P·e^(−iω_eτ_p)|",
        x_label: c.x.parameter.label(),
        y_label: c.y.parameter.label(),
        xs: c.x.values.clone(),
        ys: c.y.values.clone(),
        values: rows(|p| p.build_up.log10()),
        value_label: "log10 build-up",
        marker: Some((c.scene_x, c.scene_y)),
        diverging: None,
        contour: Vec::new(),
        contour_label: "",
    };
    write(out, &format!("{stem}-build-up.svg"), &build.to_svg())
}

/// The report's stability section: a table of the processes with their twin runs,
/// the gain spectra, the Nyquist plot and the two charts (files written into `out`).
/// The table of what each model option changes (docs/model.md §9).
fn options_table(st: &StabilityStudy) -> String {
    let gain = |g: Option<f64>| g.map_or_else(|| "–".to_string(), |g| format!("{g:.5}"));
    let mut md = String::from(
        "\n### Model options (docs/model.md §9)\n\nEach option off (the paper's model) and on, at the paper's settings: the gain per pass of the analysis and the RMS of z_rel in the last complete pass of the 1 s run. The RMS of one grinding pass and its spark-out is not a stability measure; the gain per pass is. A reciprocating table meets the last pass after a delay that changes along the workpiece, which the analysis (one constant τ_p) does not cover (–); its RMS is over the time the wheel is over the work.\n\n| option | process | gain per pass off → on | final-pass RMS off → on (µm) |\n|---|---|---|---|\n",
    );
    for o in &st.options {
        put!(
            md,
            "| `{}` | {} | {} → {} | {:.4} → {:.4} |",
            o.option,
            o.process,
            gain(o.gain_per_pass[0]),
            gain(o.gain_per_pass[1]),
            o.final_rms_z_um[0],
            o.final_rms_z_um[1]
        );
    }
    md
}

/// The gain spectra of the paper's and the what-if's conventional processes, and the
/// paper's Nyquist plot.
fn gain_figures(st: &StabilityStudy, out: &Path) -> std::io::Result<()> {
    let spectrum = |c: &StabilityCase| -> Vec<(f64, f64)> {
        c.analysis
            .spectrum
            .iter()
            .map(|p| (p.frequency_hz, p.gain_per_pass))
            .collect()
    };
    let mut lines: Vec<Line<'_>> = st
        .cases
        .iter()
        .filter(|c| c.analysis.mode == crate::scene::Mode::Conventional)
        .zip(["#d95f02", "#6a3d9a"])
        .map(|(c, color)| Line {
            label: c.name,
            color,
            points: spectrum(c),
            dashed: false,
        })
        .collect();
    let top = st
        .cases
        .first()
        .and_then(|c| c.analysis.spectrum.last())
        .map_or(1.0, |p| p.frequency_hz);
    lines.push(Line {
        label: "neutral: 1",
        color: "#888",
        points: vec![(0.0, 1.0), (top, 1.0)],
        dashed: true,
    });
    let gain = Plot {
        title: "gain per pass |P(iω)|: paper and what-if (conventional)",
        x_label: "frequency (Hz)",
        y_label: "gain per pass",
        lines,
        markers: Vec::new(),
        log_y: false,
        equal_aspect: false,
        legend_clear: false,
        log_x: false,
    };
    write(out, "stability-gain.svg", &gain.to_svg())?;
    if let Some(c) = st.cases.first() {
        let nyquist = nyquist(
            "P(iω) of the paper's conventional process against the unit circle",
            &Figures::new(&c.analysis, None).spectrum,
        );
        write(out, "stability-nyquist.svg", &nyquist.to_svg())?;
    }
    Ok(())
}

pub(super) fn study_section(st: &StabilityStudy, out: &Path) -> std::io::Result<String> {
    let mut md = String::new();
    put!(md, "## Stability: the gain per pass\n");
    put!(
        md,
        "Each process linearised at steady infeed at the set depth, a0 = {:.2} µm (docs/model.md §8; \
         the run's own passes are analysed at their depths in `vibrogrind stability`): the gain per \
         pass, the multiplier e^(σ·τ_p) of the rightmost characteristic root (for the vibratory \
         process the Floquet root of the harmonic map), twin runs of the simulator seeded with a \
         1 nm waviness at that root's frequency ({}), the largest pass transfer max|P(iω)| (a picture \
         of the loop, above the roots' multipliers), the margin k_lim/k_p (above 1: stable at \
         any delay) and the build-up of the exciter's waviness over the passes.\n",
        st.cases
            .first()
            .map_or(f64::NAN, |c| c.analysis.operating_depth_um),
        st.cases
            .first()
            .map_or_else(String::new, |c| c.twin.solver.describe())
    );
    put!(
        md,
        "| process | gain per pass: rightmost root ×/pass (Hz) | twin runs ×/pass (Hz) | max pass transfer (Hz) | margin k_lim/k_p | f·τ_p | build-up |\n|---|---|---|---|---|---|---|"
    );
    let mut csv = String::from(
        "process,gain_per_pass,chatter_frequency_hz,twin_gain_per_pass,twin_frequency_hz,max_pass_transfer,max_pass_transfer_frequency_hz,margin,exciter_cycles_per_pass,build_up\n",
    );
    for c in &st.cases {
        let (a, t) = (&c.analysis, &c.twin);
        let v = [
            a.gain_per_pass,
            a.chatter_frequency_hz,
            t.gain_per_pass,
            t.mode_frequency_hz,
            a.max_pass_transfer.value,
            a.max_pass_transfer.frequency_hz,
            a.margin.unwrap_or(f64::INFINITY),
            a.exciter_cycles_per_pass,
            a.build_up,
        ];
        put!(
            md,
            "| {} | {:.5} ({:.3}) | {:.5} ({:.3}) | {:.5} ({:.2}) | {:.4} | {:.2} | {:.3} |",
            c.name,
            v[0],
            v[1],
            v[2],
            v[3],
            v[4],
            v[5],
            v[6],
            v[7],
            v[8]
        );
        let fields: Vec<String> = v.iter().map(f64::to_string).collect();
        put!(csv, "{},{}", c.name, fields.join(","));
    }
    write(out, "stability.csv", &csv)?;
    gain_figures(st, out)?;
    put!(
        md,
        "\n![gain per pass](stability-gain.svg)\n\n![Nyquist](stability-nyquist.svg)\n"
    );
    for (c, name, what) in [
        (
            &st.exciter_chart,
            "stability-exciter-chart",
            "over exciter frequency × amplitude at the paper's settings (10 m/min)",
        ),
        (
            &st.work_speed_chart,
            "stability-work-speed-chart",
            "over work speed × exciter amplitude at 140 Hz",
        ),
    ] {
        write_chart_files(c, &ChartFigure::new(c), out, name)?;
        put!(
            md,
            "Gain per pass of the vibratory process {what}; the circle marks the paper's setting ({} points, {:.1} s):\n\n![{name}]({name}.svg)\n",
            c.points.len(),
            c.wall_s
        );
    }
    md.push_str(&options_table(st));
    Ok(md)
}
