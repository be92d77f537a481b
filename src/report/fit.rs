//! The figures of `vibrogrind fit`: the fitted modes over the measured receptance,
//! as SVG, CSV and markdown (and, through `viz`, a recording).

use std::f64::consts::PI;
use std::path::Path;

use nalgebra::Complex;

use super::svg::{Line, Plot};
use super::write;
use crate::analysis::modal_fit::{Fit, FrfData};

const MEASURED: &str = "#555555";
const FITTED: &str = "#e31a1c";

/// What the figures show: the data, the fit at the same frequencies, the modes.
#[derive(Debug, Clone)]
pub struct FitFigure {
    pub title: String,
    pub freq_hz: Vec<f64>,
    pub measured_m_per_n: Vec<Complex<f64>>,
    pub fitted_m_per_n: Vec<Complex<f64>>,
    /// (frequency in Hz, label) of each fitted mode.
    pub modes: Vec<(f64, String)>,
    pub summary_md: String,
}

impl FitFigure {
    /// The figure of `fit` over `data`; `name` names the file and the term.
    pub fn new(data: &FrfData, fit: &Fit, name: &str) -> Self {
        let modes = fit
            .modes
            .iter()
            .map(|m| {
                (
                    m.frequency_hz,
                    format!("{:.1} Hz, ζ = {:.4}", m.frequency_hz, m.damping_ratio),
                )
            })
            .collect();
        Self {
            title: format!("{name}: the receptance and the fitted modes"),
            freq_hz: data.freq_hz.clone(),
            measured_m_per_n: data.h_m_per_n.clone(),
            fitted_m_per_n: fit.fitted_m_per_n.clone(),
            modes,
            summary_md: summary_markdown(fit, name),
        }
    }
}

/// The fit's modes as a markdown table.
pub fn summary_markdown(fit: &Fit, title: &str) -> String {
    let mut s = format!(
        "# Modes fitted to {title}\n\nLeast-squares rational fraction polynomials; misfit {:.3} % (RMS of |H_fit − H| over the largest |H|).\n\n| mode | frequency (Hz) | damping ratio | stiffness (N/m) | residue phase (°) |\n|---|---|---|---|---|\n",
        100.0 * fit.misfit
    );
    for (i, m) in fit.modes.iter().enumerate() {
        put!(
            s,
            "| {} | {:.4} | {:.5} | {:.5e} | {:+.1} |",
            i + 1,
            m.frequency_hz,
            m.damping_ratio,
            m.stiffness_n_per_m,
            m.residue_phase_deg
        );
    }
    s
}

/// |H| (m/N) over frequency.
fn magnitude(f: &[f64], h: &[Complex<f64>]) -> Vec<(f64, f64)> {
    f.iter().zip(h).map(|(&f, h)| (f, h.norm())).collect()
}

/// The phase of H (°) over frequency, unwrapped from the first point on, so that a
/// phase near ±180° does not jump by a turn from point to point.
fn phase(f: &[f64], h: &[Complex<f64>]) -> Vec<(f64, f64)> {
    let mut last: Option<f64> = None;
    f.iter()
        .zip(h)
        .map(|(&f, h)| {
            let mut p = h.arg() * 180.0 / PI;
            if let Some(prev) = last {
                p -= 360.0 * ((p - prev) / 360.0).round();
            }
            last = Some(p);
            (f, p)
        })
        .collect()
}

/// The magnitude (m/N, log scale) and phase (°) of the data and the fit.
pub fn plots(fig: &FitFigure) -> [Plot<'_>; 2] {
    type Part = fn(&[f64], &[Complex<f64>]) -> Vec<(f64, f64)>;
    let lines = |part: Part| {
        vec![
            Line {
                label: "measured",
                color: MEASURED,
                points: part(&fig.freq_hz, &fig.measured_m_per_n),
                dashed: false,
            },
            Line {
                label: "fitted modes",
                color: FITTED,
                points: part(&fig.freq_hz, &fig.fitted_m_per_n),
                dashed: true,
            },
        ]
    };
    [
        Plot {
            title: &fig.title,
            x_label: "frequency (Hz)",
            y_label: "|H| (m/N)",
            lines: lines(magnitude),
            markers: fig.modes.clone(),
            log_y: true,
            equal_aspect: false,
            legend_clear: false,
            log_x: false,
        },
        Plot {
            title: &fig.title,
            x_label: "frequency (Hz)",
            y_label: "phase of H (°)",
            lines: lines(phase),
            markers: fig.modes.clone(),
            log_y: false,
            equal_aspect: false,
            legend_clear: false,
            log_x: false,
        },
    ]
}

/// `fit.md`, `fit.csv`, `fit-magnitude.svg` and `fit-phase.svg` into `out`.
pub fn write_fit(fig: &FitFigure, out: &Path) -> std::io::Result<()> {
    std::fs::create_dir_all(out)?;
    write(out, "fit.md", &fig.summary_md)?;
    let mut csv = String::from(
        "freq_hz,measured_re_m_per_n,measured_im_m_per_n,fitted_re_m_per_n,fitted_im_m_per_n\n",
    );
    for ((f, m), h) in fig
        .freq_hz
        .iter()
        .zip(&fig.measured_m_per_n)
        .zip(&fig.fitted_m_per_n)
    {
        put!(
            csv,
            "{f},{:.9e},{:.9e},{:.9e},{:.9e}",
            m.re,
            m.im,
            h.re,
            h.im
        );
    }
    write(out, "fit.csv", &csv)?;
    let [magnitude, phase] = plots(fig);
    write(out, "fit-magnitude.svg", &magnitude.to_svg())?;
    write(out, "fit-phase.svg", &phase.to_svg())
}
