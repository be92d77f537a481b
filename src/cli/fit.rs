//! `vibrogrind fit`: modes from a measured receptance, printed as scene keys, with
//! the fit over the data as SVG, CSV and a recording.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use vibrogrind::analysis::modal_fit::{self, Fit, FrfData, Term};
use vibrogrind::report::fit::{FitFigure, write_fit};

#[derive(Clone, Copy, clap::ValueEnum)]
enum DirectionArg {
    X,
    Z,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum SideArg {
    Wheel,
    Workpiece,
}

#[derive(clap::Args)]
pub(super) struct FitArgs {
    /// The receptance (m/N): a CSV table (`frf --relative --csv`, or three columns:
    /// frequency in Hz, real and imaginary part) or a Universal File with dataset 58.
    file: PathBuf,
    /// How many modes to fit in the band (1 to 8).
    #[arg(long)]
    modes: usize,
    /// The direct receptance to read from a `frf --relative` table, and the
    /// direction of the printed modes' shape.
    #[arg(long, value_enum, default_value = "z")]
    direction: DirectionArg,
    /// The side the modes are printed on: a relative receptance cannot tell which
    /// side moves.
    #[arg(long, value_enum, default_value = "wheel")]
    side: SideArg,
    /// Fit only the points from this frequency (Hz) on.
    #[arg(long)]
    from: Option<f64>,
    /// Fit only the points up to this frequency (Hz).
    #[arg(long)]
    to: Option<f64>,
    /// Folder for fit.md, fit.csv, the SVGs and fit.rrd (default: fit/<file stem>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print one JSON object (the modes and the misfit) instead of scene keys.
    #[arg(long)]
    json: bool,
}

impl FitArgs {
    pub(super) fn run(&self) -> Result<()> {
        let path = self.file.as_path();
        let term = match self.direction {
            DirectionArg::X => Term::Xx,
            DirectionArg::Z => Term::Zz,
        };
        let data = read(path, term)?;
        let data = band(data, self.from, self.to);
        let fit = modal_fit::fit(&data, self.modes)
            .with_context(|| format!("cannot fit {} mode(s) to {}", self.modes, path.display()))?;
        let out = self
            .out
            .clone()
            .unwrap_or_else(|| Path::new("fit").join(path.file_stem().unwrap_or_default()));
        let title = format!("{} ({})", path.display(), term.name());
        let figure = FitFigure::new(&data, &fit, &title);
        write_fit(&figure, &out).with_context(|| format!("cannot write into {}", out.display()))?;
        #[cfg(feature = "viewer")]
        {
            let file = out.join("fit.rrd");
            vibrogrind::viz::save_fit(&figure, &file)
                .with_context(|| format!("cannot save {}", file.display()))?;
        }
        if self.json {
            say!("{}", serde_json::to_string_pretty(&fit)?)?;
        } else {
            self.print(&data, &fit, term, &title)?;
        }
        if !self.json {
            say!(
                "# saved the fit over the data (fit.md, fit.csv, fit-magnitude.svg, fit-phase.svg, fit.rrd) in {}",
                out.display()
            )?;
        }
        Ok(())
    }

    fn print(&self, data: &FrfData, fit: &Fit, term: Term, title: &str) -> Result<()> {
        let (lo, hi) = (
            data.freq_hz.first().copied().unwrap_or_default(),
            data.freq_hz.last().copied().unwrap_or_default(),
        );
        say!(
            "# {title}: {} points from {lo} to {hi} Hz, {} mode(s) by least-squares rational fraction polynomials; misfit {:.3} % (RMS of |H_fit − H| over the largest |H|)",
            data.freq_hz.len(),
            fit.modes.len(),
            100.0 * fit.misfit
        )?;
        say!("# the modes as scene keys (docs/model.md §2a):")?;
        let (side, [sx, sz]) = (
            match self.side {
                SideArg::Wheel => "wheel",
                SideArg::Workpiece => "workpiece",
            },
            match term {
                Term::Xx => [1.0, 0.0],
                Term::Zz => [0.0, 1.0],
            },
        );
        for m in &fit.modes {
            say!()?;
            if m.residue_phase_deg.abs() > 20.0 {
                say!(
                    "# this mode's residue is {:+.0}° from a real mode's of positive stiffness: {}",
                    m.residue_phase_deg,
                    if m.residue_phase_deg.abs() > 90.0 {
                        "it is in anti-phase, which a direct receptance cannot have (noise, or a mode out of the band?)"
                    } else {
                        "a strongly complex mode, or one the band cuts"
                    }
                )?;
            }
            say!("[[structure_modes]]")?;
            say!("side = \"{side}\"")?;
            say!("frequency_hz = {:.6}", m.frequency_hz)?;
            say!("damping_ratio = {:.6}", m.damping_ratio)?;
            say!("stiffness_n_per_m = {:.6e}", m.stiffness_n_per_m)?;
            say!("shape_x = {sx:.1}")?;
            say!("shape_z = {sz:.1}")?;
        }
        Ok(())
    }
}

/// The receptance in `path`: dataset 58 of a Universal File if it holds one, else a
/// CSV table.
fn read(path: &Path, term: Term) -> Result<FrfData> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let is_uff = text
        .lines()
        .map(str::trim)
        .collect::<Vec<_>>()
        .windows(2)
        .any(|w| w == ["-1", "58"]);
    let data = if is_uff {
        modal_fit::parse_uff58(&text)
    } else {
        modal_fit::parse_csv(&text, term)
    };
    data.with_context(|| format!("{}: not a receptance the fit can read", path.display()))
}

/// The points of `data` within `[from, to]` Hz.
fn band(data: FrfData, from: Option<f64>, to: Option<f64>) -> FrfData {
    let keep = |f: f64| from.is_none_or(|lo| f >= lo) && to.is_none_or(|hi| f <= hi);
    let (freq_hz, h_m_per_n) = data
        .freq_hz
        .into_iter()
        .zip(data.h_m_per_n)
        .filter(|(f, _)| keep(*f))
        .unzip();
    FrfData { freq_hz, h_m_per_n }
}
