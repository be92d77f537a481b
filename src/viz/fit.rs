//! The fit of `vibrogrind fit` in the viewer: the same two plots as its SVGs (the
//! measured receptance and the fitted modes, magnitude on a log scale and phase),
//! each drawn in a 2D view of its own with its axes and ticks, and the table of
//! modes beside them.

use std::path::Path;

use rerun::blueprint::components::PanelState;
use rerun::blueprint::{
    Blueprint, BlueprintPanel, Horizontal, SelectionPanel, Spatial2DView, TextDocumentView,
    TimePanel, Vertical,
};
use rerun::{
    LineStrips2D, Points2D, RecordingStream, RecordingStreamBuilder, RecordingStreamError,
    TextDocument,
};

use super::stability::ticks;
use super::{APP_ID, VizError, log_error};
use crate::report::fit::{FitFigure, plots};
use crate::report::svg::Plot;

const AXIS: [u8; 3] = [200, 200, 200];
/// The plot box: x from 0 to this, y from 0 to 1 (the 2D view keeps the aspect).
const WIDTH: f64 = 1.8;

fn blueprint() -> Blueprint {
    Blueprint::new(Horizontal::new([
        Vertical::new([
            Spatial2DView::new(
                "|H| (m/N, log scale) over frequency (Hz); grey: measured, red: the fitted modes",
            )
            .with_origin("/fit/magnitude")
            .into(),
            Spatial2DView::new(
                "phase of H (°) over frequency (Hz); grey: measured, red: the fitted modes",
            )
            .with_origin("/fit/phase")
            .into(),
        ])
        .into(),
        TextDocumentView::new("fitted modes")
            .with_origin("/fit/summary")
            .into(),
    ]))
    .with_time_panel(TimePanel::new().with_state(PanelState::Hidden))
    .with_blueprint_panel(BlueprintPanel::new().with_state(PanelState::Collapsed))
    .with_selection_panel(SelectionPanel::new().with_state(PanelState::Collapsed))
}

/// Writes the fit's plots and table into one .rrd.
pub fn save_fit(fig: &FitFigure, file: &Path) -> Result<(), VizError> {
    let rec = RecordingStreamBuilder::new(APP_ID)
        .with_blueprint(blueprint())
        .save(file)?;
    let log = || -> Result<(), RecordingStreamError> {
        rec.log_static(
            "fit/summary",
            &TextDocument::from_markdown(fig.summary_md.as_str()),
        )?;
        let [magnitude, phase] = plots(fig);
        log_plot(&rec, "fit/magnitude", &magnitude)?;
        log_plot(&rec, "fit/phase", &phase)
    };
    log().map_err(log_error)?;
    rec.flush_blocking().map_err(VizError::Flush)
}

/// One plot in its box: its lines, its markers as vertical lines, and the axes with
/// round ticks labelled in the plot's units (powers of ten on a log scale). The 2D
/// view's y axis points down, so y is drawn as 1 − y.
fn log_plot(
    rec: &RecordingStream,
    path: &str,
    plot: &Plot<'_>,
) -> Result<(), RecordingStreamError> {
    let fy = |y: f64| if plot.log_y { y.log10() } else { y };
    let points = || {
        plot.lines
            .iter()
            .flat_map(|l| l.points.iter())
            .filter(|(x, y)| x.is_finite() && y.is_finite() && (!plot.log_y || *y > 0.0))
    };
    let (x0, x1) = points().fold((f64::MAX, f64::MIN), |(a, b), (x, _)| {
        (a.min(*x), b.max(*x))
    });
    let (y0, y1) = points().fold((f64::MAX, f64::MIN), |(a, b), (_, y)| {
        (a.min(fy(*y)), b.max(fy(*y)))
    });
    if !(x1 > x0 && y1 > y0) {
        return Ok(());
    }
    let at = |x: f64, y: f64| -> [f32; 2] {
        [
            (WIDTH * (x - x0) / (x1 - x0)) as f32,
            (1.0 - (y - y0) / (y1 - y0)) as f32,
        ]
    };
    for (i, line) in plot.lines.iter().enumerate() {
        let strip: Vec<[f32; 2]> = line
            .points
            .iter()
            .filter(|(x, y)| x.is_finite() && y.is_finite() && (!plot.log_y || *y > 0.0))
            .map(|&(x, y)| at(x, fy(y)))
            .collect();
        rec.log_static(
            format!("{path}/line{i}"),
            &LineStrips2D::new([strip])
                .with_colors([hex_rgb(line.color)])
                .with_radii([if line.dashed { 0.005 } else { 0.003 }]),
        )?;
    }
    let markers: Vec<Vec<[f32; 2]>> = plot
        .markers
        .iter()
        .map(|(x, _)| vec![at(*x, y0), at(*x, y1)])
        .collect();
    rec.log_static(
        format!("{path}/markers"),
        &LineStrips2D::new(markers)
            .with_colors([AXIS])
            .with_radii([0.002]),
    )?;
    // Each marker's label above the box, staggered so that neighbours do not overlap.
    let label_at: Vec<[f32; 2]> = plot
        .markers
        .iter()
        .enumerate()
        .map(|(k, (x, _))| {
            let [px, _] = at(*x, y1);
            [px, -0.05 - 0.07 * (k % 2) as f32]
        })
        .collect();
    rec.log_static(
        format!("{path}/marker_labels"),
        &Points2D::new(label_at)
            .with_radii([0.004])
            .with_colors([AXIS])
            .with_labels(plot.markers.iter().map(|(_, l)| l.clone())),
    )?;
    rec.log_static(
        format!("{path}/axes"),
        &LineStrips2D::new([vec![at(x0, y1), at(x0, y0), at(x1, y0)]])
            .with_colors([AXIS])
            .with_radii([0.003]),
    )?;
    let mut tick_at: Vec<[f32; 2]> = Vec::new();
    let mut labels: Vec<String> = Vec::new();
    for x in ticks(x0, x1) {
        tick_at.push(at(x, y0));
        labels.push(format!("{x}"));
    }
    let y_ticks: Vec<f64> = if plot.log_y {
        // Decades, and 2 and 5 between them where fewer than three decades show.
        let steps: &[f64] = if y1 - y0 < 3.0 {
            &[1.0, 2.0, 5.0]
        } else {
            &[1.0]
        };
        (y0.floor() as i64..=y1.ceil() as i64)
            .flat_map(|e| {
                steps
                    .iter()
                    .map(move |m| (m * 10f64.powi(e as i32)).log10())
            })
            .filter(|y| *y >= y0 && *y <= y1)
            .collect()
    } else {
        ticks(y0, y1)
    };
    for y in y_ticks {
        tick_at.push(at(x0, y));
        labels.push(if plot.log_y {
            format!("{:.0e}", 10f64.powf(y))
        } else {
            format!("{y}")
        });
    }
    rec.log_static(
        format!("{path}/ticks"),
        &Points2D::new(tick_at)
            .with_radii([0.008])
            .with_colors([AXIS])
            .with_labels(labels),
    )
}

/// `#rrggbb` as bytes (grey for anything else).
fn hex_rgb(color: &str) -> [u8; 3] {
    let byte = |i: usize| {
        color
            .get(i..i + 2)
            .and_then(|h| u8::from_str_radix(h, 16).ok())
            .unwrap_or(128)
    };
    [byte(1), byte(3), byte(5)]
}
