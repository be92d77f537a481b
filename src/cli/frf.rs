//! `vibrogrind frf`: the idle machine's frequency response at the contact (Fig. 7).

use std::io::Write;
use std::path::Path;

use anyhow::{Context, Result};

use vibrogrind::analysis::frf;
use vibrogrind::model::Axis;

use super::{AxisArg, load};

pub(super) fn frequency_response(
    path: &Path,
    axis: AxisArg,
    from: f64,
    to: f64,
    step: f64,
    csv: Option<&Path>,
) -> Result<()> {
    let scene = load(path)?;
    let axis = match axis {
        AxisArg::X => Axis::X,
        AxisArg::Z => Axis::Z,
    };
    let freqs = frf::frequency_grid(from, to, step)?;
    let threads = std::thread::available_parallelism().map_or(1, std::num::NonZero::get);
    let result = frf::frequency_response(&scene, axis, &freqs, threads)
        .with_context(|| format!("frequency response of {}", path.display()))?;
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
