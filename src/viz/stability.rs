//! The stability analysis in the viewer: the gain per pass over frequency, the
//! Nyquist plot of P(iω) against the unit circle, and the chart over two
//! parameters with the scene's operating point marked.

use std::path::Path;

use rerun::blueprint::components::{PanelState, PlayState};
use rerun::blueprint::{
    Blueprint, BlueprintPanel, Horizontal, SelectionPanel, Spatial2DView, TextDocumentView,
    TimePanel, TimeSeriesView, Vertical,
};
use rerun::{
    Image, LineStrips2D, Points2D, RecordingStream, RecordingStreamBuilder, Scalars, SeriesLines,
    TextDocument, TimeColumn,
};

use super::{APP_ID, VizError, log_error};
use crate::analysis::stability::Stability;
use crate::analysis::stability::chart::Chart;
use crate::report::svg::diverging;

const BLUE: [u8; 3] = [31, 120, 180];
const GREY: [u8; 3] = [140, 140, 140];

/// All views at once: the chart (if any) and the Nyquist plot above, the gain
/// spectrum and the summary below.
fn blueprint(chart: bool) -> Blueprint {
    let mut top: Vec<rerun::blueprint::ContainerLike> = Vec::new();
    if chart {
        top.push(
            Spatial2DView::new("gain per pass chart")
                .with_origin("/stability/chart")
                .into(),
        );
        top.push(
            TextDocumentView::new("chart axes")
                .with_origin("/stability/chart_axes")
                .into(),
        );
    }
    top.push(
        Spatial2DView::new("P(iω) against the unit circle")
            .with_origin("/stability/nyquist")
            .into(),
    );
    Blueprint::new(Vertical::new([
        Horizontal::new(top).into(),
        Horizontal::new([
            TimeSeriesView::new("gain per pass over frequency (time axis: 1 ms = 1 Hz)")
                .with_origin("/stability/gain")
                .into(),
            TextDocumentView::new("stability")
                .with_origin("/stability/summary")
                .into(),
        ])
        .into(),
    ]))
    // The time cursor at the top of the spectrum, so that the plot shows all of it.
    .with_time_panel(
        TimePanel::new()
            .with_timeline("frequency")
            .with_play_state(PlayState::Following)
            .with_state(PanelState::Collapsed),
    )
    .with_blueprint_panel(BlueprintPanel::new().with_state(PanelState::Collapsed))
    .with_selection_panel(SelectionPanel::new().with_state(PanelState::Collapsed))
}

/// Writes the analysis (and the chart, if any) into one .rrd.
pub fn save_stability(
    r: &Stability,
    chart: Option<&Chart>,
    summary_md: &str,
    file: &Path,
) -> Result<(), VizError> {
    let rec = RecordingStreamBuilder::new(APP_ID)
        .with_blueprint(blueprint(chart.is_some()))
        .save(file)?;
    log_all(&rec, r, chart, summary_md).map_err(log_error)?;
    rec.flush_blocking().map_err(VizError::Flush)
}

fn log_all(
    rec: &RecordingStream,
    r: &Stability,
    chart: Option<&Chart>,
    summary_md: &str,
) -> Result<(), rerun::RecordingStreamError> {
    rec.log_static(
        "stability/summary",
        &TextDocument::from_markdown(summary_md),
    )?;
    // The viewer's time axis shows a window of about a minute around its cursor, so the
    // frequency goes on it in kHz: its milliseconds read as hertz.
    let freqs: Vec<f64> = r.spectrum.iter().map(|p| p.frequency_hz * 1e-3).collect();
    for (path, name, color, values) in [
        (
            "stability/gain/p",
            "|P(iω)|",
            BLUE,
            r.spectrum
                .iter()
                .map(|p| p.gain_per_pass)
                .collect::<Vec<_>>(),
        ),
        (
            "stability/gain/neutral",
            "neutral: 1",
            GREY,
            vec![1.0; freqs.len()],
        ),
    ] {
        rec.log_static(
            path,
            &SeriesLines::new().with_names([name]).with_colors([color]),
        )?;
        let time = TimeColumn::new_duration_secs("frequency", freqs.iter().copied());
        rec.send_columns(
            path,
            [time],
            Scalars::new(values).columns_of_unit_batches()?,
        )?;
    }
    // The 2D view's y axis points down: plot −Im so that the picture is the usual one.
    let curve: Vec<[f32; 2]> = r
        .spectrum
        .iter()
        .map(|p| [p.re as f32, -p.im as f32])
        .collect();
    rec.log_static(
        "stability/nyquist/p",
        &LineStrips2D::new([curve])
            .with_colors([BLUE])
            .with_labels(["P(iω)"]),
    )?;
    let circle: Vec<[f32; 2]> = (0..=360)
        .map(|k| {
            let a = f64::from(k).to_radians();
            [a.cos() as f32, a.sin() as f32]
        })
        .collect();
    rec.log_static(
        "stability/nyquist/unit_circle",
        &LineStrips2D::new([circle])
            .with_colors([GREY])
            .with_labels(["|P| = 1"]),
    )?;
    if let Some(c) = chart {
        log_chart(rec, c)?;
    }
    Ok(())
}

fn log_chart(rec: &RecordingStream, c: &Chart) -> Result<(), rerun::RecordingStreamError> {
    let (nx, ny) = (c.x.values.len(), c.y.values.len());
    let (lo, hi) = c
        .points
        .iter()
        .map(|p| p.gain_per_pass)
        .filter(|g| g.is_finite())
        .fold((f64::MAX, f64::MIN), |(a, b), g| (a.min(g), b.max(g)));
    // Row 0 of the image is the top: the largest y value. Each cell is a block of
    // `scale` pixels, so that the image is a few hundred pixels across.
    let scale = (400 / nx.max(ny)).max(1);
    let (w, h) = (nx * scale, ny * scale);
    let mut rgb = Vec::with_capacity(3 * w * h);
    for py in 0..h {
        let row = ny - 1 - py / scale;
        for px in 0..w {
            rgb.extend(diverging(
                c.points[row * nx + px / scale].gain_per_pass,
                lo,
                hi,
                1.0,
            ));
        }
    }
    rec.log_static(
        "stability/chart/gain",
        &Image::from_rgb24(rgb, [w as u32, h as u32]),
    )?;
    let pixel = |v: f64, axis: &[f64]| -> f32 {
        match (axis.first(), axis.last()) {
            (Some(&a), Some(&b)) if axis.len() > 1 && a != b => {
                ((v - a) / (b - a) * (axis.len() - 1) as f64 + 0.5) as f32
            }
            _ => 0.5,
        }
    };
    let (mx, my) = (pixel(c.scene_x, &c.x.values), pixel(c.scene_y, &c.y.values));
    let s = scale as f32;
    rec.log_static(
        "stability/chart/operating_point",
        &Points2D::new([[mx * s, (ny as f32 - my) * s]])
            .with_radii([0.3 * s])
            .with_colors([[0, 0, 0]]),
    )?;
    let (x0, x1) = (
        c.x.values.first().copied().unwrap_or(0.0),
        c.x.values.last().copied().unwrap_or(0.0),
    );
    let (y0, y1) = (
        c.y.values.first().copied().unwrap_or(0.0),
        c.y.values.last().copied().unwrap_or(0.0),
    );
    let md = format!(
        "# Gain per pass ({} process)\n\n\
         * across: **{}** from {x0} to {x1} ({nx} values)\n\
         * up: **{}** from {y0} to {y1} ({ny} values)\n\
         * colour: white at gain 1 (neutral), red where a waviness grows (up to {hi:.4}), blue where it decays (down to {lo:.4})\n\
         * the black dot: the scene ({} = {}, {} = {})\n",
        c.mode,
        c.x.parameter.label(),
        c.y.parameter.label(),
        c.x.parameter.key(),
        c.scene_x,
        c.y.parameter.key(),
        c.scene_y,
    );
    rec.log_static("stability/chart_axes", &TextDocument::from_markdown(md))
}
