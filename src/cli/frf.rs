//! `vibrogrind frf`: the idle machine's frequency response at the contact (Fig. 7).

use std::io::Write;
use std::path::PathBuf;

use anyhow::{Context, Result};

use vibrogrind::analysis::frf;
use vibrogrind::model::Axis;

use super::{Bar, Unit, load};

#[derive(Clone, Copy, clap::ValueEnum)]
enum AxisArg {
    X,
    Z,
}

#[derive(clap::Args)]
pub(super) struct FrfArgs {
    scene: PathBuf,
    #[arg(long, value_enum)]
    axis: AxisArg,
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
    let axis = match args.axis {
        AxisArg::X => Axis::X,
        AxisArg::Z => Axis::Z,
    };
    let freqs = frf::frequency_grid(args.from, args.to, args.step)?;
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
