//! The reproduction in the viewer: each case is its own entity subtree under
//! `reproduce/`, with a layout that shows them one tab each.

use super::paths;
use std::path::Path;

use rerun::blueprint::{Blueprint, Tabs, TextDocumentView, TimeSeriesView, Vertical};
use rerun::{
    RecordingStream, RecordingStreamBuilder, Scalars, SeriesLines, TextDocument, TimeColumn,
};

use super::{APP_ID, VizError, log_error, style};
use crate::report;
use crate::reproduce::Reproduction;
use crate::scene::Mode;
use crate::sim::Sample;

fn view(title: &str, origin: &str) -> TimeSeriesView {
    TimeSeriesView::new(title).with_origin(origin)
}

fn blueprint() -> Blueprint {
    Blueprint::new(Tabs::new([
        TextDocumentView::new("claims")
            .with_origin("/reproduce/report")
            .into(),
        Vertical::new([
            view(
                "x: amplitude per force (m/N) over frequency",
                "/reproduce/frf/x",
            )
            .into(),
            view(
                "z: amplitude per force (m/N) over frequency",
                "/reproduce/frf/z",
            )
            .into(),
        ])
        .into(),
        Vertical::new([
            view("wheel z3 (µm)", "/reproduce/paper/wheel_z").into(),
            view("workpiece z (µm)", "/reproduce/paper/workpiece_z").into(),
            view("relative z (µm)", "/reproduce/paper/z_rel").into(),
        ])
        .into(),
        Vertical::new([
            view(
                "specific normal force (N/mm) over set depth",
                "/reproduce/depth_sweep/specific_fn",
            )
            .into(),
            view("β over set depth", "/reproduce/depth_sweep/beta").into(),
            view(
                "actual depth (µm) over set depth",
                "/reproduce/depth_sweep/actual_depth",
            )
            .into(),
        ])
        .into(),
        view(
            "β over vibration frequency, one line per amplitude",
            "/reproduce/beta_map",
        )
        .into(),
    ]))
}

fn send(
    rec: &RecordingStream,
    path: &str,
    timeline: &'static str,
    points: impl IntoIterator<Item = (f64, f64)>,
    name: &str,
    color: [u8; 3],
) -> Result<(), rerun::RecordingStreamError> {
    let (xs, ys): (Vec<f64>, Vec<f64>) = points.into_iter().unzip();
    rec.log_static(
        path,
        &SeriesLines::new().with_names([name]).with_colors([color]),
    )?;
    let time = TimeColumn::new_duration_secs(timeline, xs);
    rec.send_columns(path, [time], Scalars::new(ys).columns_of_unit_batches()?)
}

/// Writes all cases into one .rrd. Frequency, set depth and time each have their own
/// timeline (`frequency_hz`, `depth_um`, `sim_time`), shown as seconds by the viewer.
pub fn save_reproduction(rep: &Reproduction, file: &Path) -> Result<(), VizError> {
    let rec = RecordingStreamBuilder::new(APP_ID)
        .with_blueprint(blueprint())
        .save(file)?;
    log_all(&rec, rep).map_err(log_error)?;
    rec.flush_blocking().map_err(VizError::Flush)
}

fn log_all(rec: &RecordingStream, rep: &Reproduction) -> Result<(), rerun::RecordingStreamError> {
    let conv = style::color(Mode::Conventional);
    let vib = style::color(Mode::Vibratory);
    let md = format!(
        "# vibrogrind against the paper\n\n{}",
        report::claims_table(&rep.claims)
    );
    rec.log_static("reproduce/report", &TextDocument::from_markdown(md))?;
    for (axis, frf) in [("x", &rep.frf_x), ("z", &rep.frf_z)] {
        let sweep = frf.points.iter().map(|p| (p.freq_hz, p.amp_sweep_m_per_n));
        let modal = frf.points.iter().map(|p| (p.freq_hz, p.amp_modal_m_per_n));
        send(
            rec,
            &format!("reproduce/frf/{axis}/sweep"),
            "frequency_hz",
            sweep,
            "time-domain sweep",
            conv,
        )?;
        send(
            rec,
            &format!("reproduce/frf/{axis}/modal"),
            "frequency_hz",
            modal,
            "receptance",
            vib,
        )?;
    }
    type Quantity = (&'static str, fn(&Sample) -> f64);
    let quantities: [Quantity; 3] = [
        ("wheel_z", |s| s.z3_m * 1e6),
        ("workpiece_z", |s| s.z_work_m * 1e6),
        ("z_rel", |s| s.z_rel_m * 1e6),
    ];
    for (name, f) in quantities {
        for (run, mode, color) in [
            (&rep.conventional, Mode::Conventional, conv),
            (&rep.vibratory, Mode::Vibratory, vib),
        ] {
            let pts = run.samples.iter().map(|s| (s.t_s, f(s)));
            send(
                rec,
                &format!("reproduce/paper/{name}/{}", mode.name()),
                paths::TIMELINE,
                pts,
                mode.name(),
                color,
            )?;
        }
    }
    let sw = &rep.depth_sweep;
    let depth_line = |f: &dyn Fn(usize) -> f64| -> Vec<(f64, f64)> {
        sw.depths_um
            .iter()
            .enumerate()
            .map(|(i, d)| (*d, f(i)))
            .collect()
    };
    send(
        rec,
        "reproduce/depth_sweep/specific_fn/conventional",
        "depth_um",
        depth_line(&|i| sw.conventional[i].mean_fn_n / rep.width_mm),
        "conventional",
        conv,
    )?;
    send(
        rec,
        "reproduce/depth_sweep/actual_depth/conventional",
        "depth_um",
        depth_line(&|i| sw.conventional[i].actual_depth_um),
        "conventional",
        conv,
    )?;
    for (k, (freq, row)) in sw.frequencies_hz.iter().zip(&sw.vibratory).enumerate() {
        let shade = [vib[0], vib[1].saturating_add(25 * k as u8), vib[2]];
        let name = format!("vibratory {freq:.0} Hz");
        let tag = format!("{freq:.0}hz");
        send(
            rec,
            &format!("reproduce/depth_sweep/specific_fn/{tag}"),
            "depth_um",
            depth_line(&|i| row[i].mean_fn_n / rep.width_mm),
            &name,
            shade,
        )?;
        send(
            rec,
            &format!("reproduce/depth_sweep/beta/{tag}"),
            "depth_um",
            depth_line(&|i| row[i].beta_against(&sw.conventional[i])),
            &name,
            shade,
        )?;
        send(
            rec,
            &format!("reproduce/depth_sweep/actual_depth/{tag}"),
            "depth_um",
            depth_line(&|i| row[i].actual_depth_um),
            &name,
            shade,
        )?;
    }
    let bm = &rep.beta_map;
    for (k, (amp, row)) in bm.amplitudes_um.iter().zip(&bm.beta).enumerate() {
        let pts = bm.frequencies_hz.iter().copied().zip(row.iter().copied());
        let shade = [40, (60 + 30 * k).min(255) as u8, 200];
        send(
            rec,
            &format!("reproduce/beta_map/{amp:.0}um"),
            "frequency_hz",
            pts,
            &format!("{amp:.0} µm"),
            shade,
        )?;
    }
    Ok(())
}
