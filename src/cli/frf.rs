//! `vibrogrind frf`: the idle machine's frequency response at the contact (Fig. 7).

use std::io::Write;
use std::path::PathBuf;

use anyhow::{Context, Result};

use vibrogrind::analysis::frf;
use vibrogrind::model::Axis;

use super::{Bar, ModeArg, Unit, load};

#[derive(Clone, Copy, clap::ValueEnum)]
enum AxisArg {
    X,
    Z,
}

#[derive(clap::Args)]
pub(super) struct FrfArgs {
    scene: PathBuf,
    /// The spindle's response along this axis (Fig. 7), by a time-domain sweep of
    /// the idle machine and from its receptance.
    #[arg(long, value_enum, required_unless_present = "relative")]
    axis: Option<AxisArg>,
    /// Instead, the complex relative receptance between wheel and workpiece (x, z and
    /// the cross terms; real, imaginary, magnitude, phase) of the machine with its
    /// table blocked (`--mode conventional`, the default) or released.
    #[arg(long, conflicts_with = "axis")]
    relative: bool,
    #[arg(
        long,
        value_enum,
        default_value = "conventional",
        requires = "relative"
    )]
    mode: ModeArg,
    #[arg(long, default_value_t = 1.0)]
    from: f64,
    #[arg(long, default_value_t = 500.0)]
    to: f64,
    #[arg(long, default_value_t = 1.0)]
    step: f64,
    /// Write the table to this file instead of standard output.
    #[arg(long)]
    csv: Option<PathBuf>,
    /// Print one JSON object (both peaks and every point) instead of the table.
    #[arg(long, conflicts_with = "csv")]
    json: bool,
}

impl FrfArgs {
    pub(super) fn run(&self) -> Result<()> {
        frequency_response(self)
    }
}

fn frequency_response(args: &FrfArgs) -> Result<()> {
    let path = args.scene.as_path();
    let csv = args.csv.as_deref();
    let scene = load(path)?;
    let freqs = frf::frequency_grid(args.from, args.to, args.step)?;
    let Some(axis) = args.axis else {
        return relative(args, &scene, &freqs);
    };
    let axis = match axis {
        AxisArg::X => Axis::X,
        AxisArg::Z => Axis::Z,
    };
    let threads = std::thread::available_parallelism().map_or(1, std::num::NonZero::get);
    let bar = Bar::new(Unit::Items("frequencies"));
    let result = frf::frequency_response(&scene, axis, &freqs, threads, Some(&bar.progress()));
    bar.finish();
    let result = result.with_context(|| format!("frequency response of {}", path.display()))?;
    if args.json {
        say!("{}", serde_json::to_string_pretty(&result)?)?;
        return Ok(());
    }
    let mut table = String::from("freq_hz,amp_sweep_m_per_n,amp_modal_m_per_n\n");
    for p in &result.points {
        table.push_str(&format!(
            "{},{:.9e},{:.9e}\n",
            p.freq_hz, p.amp_sweep_m_per_n, p.amp_modal_m_per_n
        ));
    }
    let peaks = format!(
        "# peak_sweep_hz = {:.3}\n# peak_modal_hz = {:.3}\n",
        result.peak_sweep_hz, result.peak_modal_hz
    );
    match csv {
        Some(file) => {
            std::fs::write(file, &table)
                .with_context(|| format!("cannot write {}", file.display()))?;
            say_raw!("{peaks}")?;
        }
        None => {
            let mut out = std::io::stdout().lock();
            out.write_all(table.as_bytes())?;
            out.write_all(peaks.as_bytes())?;
        }
    }
    Ok(())
}

/// `frf --relative`: the relative receptance as CSV (to a file or standard output)
/// or JSON.
fn relative(args: &FrfArgs, scene: &vibrogrind::scene::Scene, freqs: &[f64]) -> Result<()> {
    let points = frf::relative_receptance(scene, args.mode.into(), freqs);
    if args.json {
        say!("{}", serde_json::to_string_pretty(&points)?)?;
        return Ok(());
    }
    let mut table = String::from("freq_hz");
    for term in ["xx", "zz", "xz", "zx"] {
        table.push_str(&format!(
            ",{term}_re_m_per_n,{term}_im_m_per_n,{term}_magnitude_m_per_n,{term}_phase_deg"
        ));
    }
    table.push('\n');
    for p in &points {
        table.push_str(&p.freq_hz.to_string());
        for h in [p.xx, p.zz, p.xz, p.zx] {
            table.push_str(&format!(
                ",{:.9e},{:.9e},{:.9e},{:.4}",
                h.re_m_per_n, h.im_m_per_n, h.magnitude_m_per_n, h.phase_deg
            ));
        }
        table.push('\n');
    }
    match args.csv.as_deref() {
        Some(file) => std::fs::write(file, &table)
            .with_context(|| format!("cannot write {}", file.display()))?,
        None => std::io::stdout().lock().write_all(table.as_bytes())?,
    }
    Ok(())
}
