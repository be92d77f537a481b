//! The stability analysis in the viewer: the largest pass transfer |P(iω)| over
//! frequency with the roots' multipliers on it, the Nyquist plot of P(iω) against
//! the unit circle, and the chart over two parameters with the scene's operating
//! point marked, each on axes of its own (in Hz, or the chart's parameters).

use std::path::Path;

use rerun::blueprint::components::PanelState;
use rerun::blueprint::{
    BarChartView, Blueprint, BlueprintPanel, Horizontal, SelectionPanel, Spatial2DView,
    TextDocumentView, TimePanel, Vertical,
};
use rerun::{
    BarChart, Image, LineStrips2D, Points2D, RecordingStream, RecordingStreamBuilder,
    RecordingStreamError, TextDocument,
};

use super::{APP_ID, VizError, log_error};
use crate::report::stability::{ChartFigure, Figures, SpectrumPoint};
use crate::report::svg::{Diverging, cell_position};

const BLUE: [u8; 3] = [31, 120, 180];
const GREY: [u8; 3] = [140, 140, 140];
const RED: [u8; 3] = [220, 30, 40];
const AXIS: [u8; 3] = [200, 200, 200];

/// Pixels of the chart image along its longer side, and of the margin its axes
/// and labels take.
const CHART_PX: f32 = 400.0;

/// All views at once: the chart (if any) and the Nyquist plot above, the gain
/// spectrum and the summary below.
fn blueprint(chart: bool) -> Blueprint {
    let mut top: Vec<rerun::blueprint::ContainerLike> = Vec::new();
    if chart {
        top.push(
            Spatial2DView::new("gain per pass over the chart's two parameters")
                .with_origin("/stability/chart")
                .into(),
        );
    }
    top.push(
        Spatial2DView::new("P(iω) against the unit circle (outside: the waviness grows)")
            .with_origin("/stability/nyquist")
            .into(),
    );
    Blueprint::new(Vertical::new([
        Horizontal::new(top).into(),
        Horizontal::new([
            BarChartView::new(
                "blue: max pass transfer |P(iω)| against Hz; red: the roots' gains per pass",
            )
            .with_origin("/stability/gain")
            .into(),
            TextDocumentView::new("stability")
                .with_origin("/stability/summary")
                .into(),
        ])
        .into(),
    ]))
    .with_time_panel(TimePanel::new().with_state(PanelState::Hidden))
    .with_blueprint_panel(BlueprintPanel::new().with_state(PanelState::Collapsed))
    .with_selection_panel(SelectionPanel::new().with_state(PanelState::Collapsed))
}

/// Writes the analysis's figures (the chart's too, if any) into one .rrd.
pub fn save_stability(figures: &Figures, summary_md: &str, file: &Path) -> Result<(), VizError> {
    let rec = RecordingStreamBuilder::new(APP_ID)
        .with_blueprint(blueprint(figures.chart.is_some()))
        .save(file)?;
    log_all(&rec, figures, summary_md).map_err(log_error)?;
    rec.flush_blocking().map_err(VizError::Flush)
}

/// Bars at `at` (Hz) of the given heights, `width` Hz wide and centred there.
fn bars(at: &[f64], heights: &[f64], width: f64, rgb: [u8; 3]) -> BarChart {
    BarChart::new(heights.iter().map(|&h| h as f32).collect::<Vec<f32>>())
        .with_abscissa(
            at.iter()
                .map(|&f| (f - 0.5 * width) as f32)
                .collect::<Vec<f32>>(),
        )
        .with_widths(std::iter::repeat_n(width as f32, at.len()))
        .with_color(rgb)
}

fn log_all(
    rec: &RecordingStream,
    figures: &Figures,
    summary_md: &str,
) -> Result<(), RecordingStreamError> {
    rec.log_static(
        "stability/summary",
        &TextDocument::from_markdown(summary_md),
    )?;
    let freqs: Vec<f64> = figures.spectrum.iter().map(|p| p.frequency_hz).collect();
    let step = freqs.get(1).zip(freqs.first()).map_or(1.0, |(b, a)| b - a);
    let gains: Vec<f64> = figures.spectrum.iter().map(|p| p.gain_per_pass).collect();
    rec.log_static(
        "stability/gain/max_pass_transfer",
        &bars(&freqs, &gains, step, BLUE),
    )?;
    let (root_f, root_g): (Vec<f64>, Vec<f64>) = figures.roots.iter().copied().unzip();
    rec.log_static("stability/gain/roots", &bars(&root_f, &root_g, 4.0, RED))?;
    log_nyquist(rec, &figures.spectrum)?;
    if let Some(c) = &figures.chart {
        log_chart(rec, c)?;
    }
    Ok(())
}

/// P(iω) with the axes through the origin and the unit circle, in the usual
/// orientation (the 2D view's y axis points down: −Im is drawn).
fn log_nyquist(
    rec: &RecordingStream,
    spectrum: &[SpectrumPoint],
) -> Result<(), RecordingStreamError> {
    let curve: Vec<[f32; 2]> = spectrum
        .iter()
        .map(|p| [p.re as f32, -p.im as f32])
        .collect();
    rec.log_static(
        "stability/nyquist/p",
        &LineStrips2D::new([curve])
            .with_colors([BLUE])
            .with_radii([0.006])
            .with_labels(["P(iω), 1 Hz to the band's top"]),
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
            .with_radii([0.004])
            .with_labels(["|P| = 1"]),
    )?;
    let reach = spectrum
        .iter()
        .map(|p| p.re.abs().max(p.im.abs()))
        .fold(1.2, f64::max) as f32;
    rec.log_static(
        "stability/nyquist/axes",
        &LineStrips2D::new([
            vec![[-reach, 0.0], [reach, 0.0]],
            vec![[0.0, -reach], [0.0, reach]],
        ])
        .with_colors([AXIS])
        .with_radii([0.003]),
    )?;
    let ticks: Vec<f32> = [-1.0f32, -0.5, 0.5, 1.0]
        .into_iter()
        .filter(|t| t.abs() <= reach)
        .collect();
    let mut at: Vec<[f32; 2]> = Vec::new();
    let mut labels: Vec<String> = Vec::new();
    for &t in &ticks {
        at.push([t, 0.0]);
        labels.push(format!("{t}"));
        at.push([0.0, -t]);
        labels.push(format!("{t}i"));
    }
    at.push([reach, 0.0]);
    labels.push("Re P".into());
    at.push([0.0, -reach]);
    labels.push("Im P".into());
    rec.log_static(
        "stability/nyquist/ticks",
        &Points2D::new(at)
            .with_radii([0.008])
            .with_colors([AXIS])
            .with_labels(labels),
    )
}

/// Tick values for an axis from `a` to `b`: about five round numbers.
pub(super) fn ticks(a: f64, b: f64) -> Vec<f64> {
    let span = (b - a).abs();
    if span.is_nan() || span <= 0.0 {
        return vec![a];
    }
    let raw = span / 5.0;
    let magnitude = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * magnitude)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * magnitude);
    let first = (a.min(b) / step).ceil() as i64;
    let last = (a.max(b) / step).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

/// Where a chart's parameter values stand in the image, whose cells are `scale`
/// pixels wide and tall.
struct ChartPixels<'a> {
    c: &'a ChartFigure,
    scale: f32,
    w: f32,
    h: f32,
}

impl ChartPixels<'_> {
    /// Image pixels of a value along an axis: cell centres lie at (i + ½)·scale.
    fn place(&self, v: f64, axis: &[f64]) -> f32 {
        cell_position(v, axis) as f32 * self.scale
    }
    fn x(&self, v: f64) -> f32 {
        self.place(v, &self.c.xs)
    }
    fn y(&self, v: f64) -> f32 {
        self.h - self.place(v, &self.c.ys)
    }
    /// The length of a tick, which the labels keep their distances in.
    fn tick(&self) -> f32 {
        0.02 * self.w.max(self.h)
    }
}

/// The chart as an image on its own axes: each cell a block of pixels, a frame,
/// ticks with their values along both parameters, the axis titles, a colour key,
/// and the scene's operating point marked and labelled.
fn log_chart(rec: &RecordingStream, c: &ChartFigure) -> Result<(), RecordingStreamError> {
    let (nx, ny) = (c.xs.len(), c.ys.len());
    let scale_of = Diverging::GAIN;
    // Row 0 of the image is the top: the largest y value.
    let scale = ((CHART_PX as usize) / nx.max(ny).max(1)).max(1);
    let (w, h) = (nx * scale, ny * scale);
    let mut rgb = Vec::with_capacity(3 * w * h);
    for py in 0..h {
        let row = ny - 1 - py / scale;
        for px in 0..w {
            rgb.extend(scale_of.rgb(c.gains[row][px / scale]));
        }
    }
    rec.log_static(
        "stability/chart/gain",
        &Image::from_rgb24(rgb, [w as u32, h as u32]),
    )?;
    let pixels = ChartPixels {
        c,
        scale: scale as f32,
        w: w as f32,
        h: h as f32,
    };
    log_chart_axes(rec, &pixels)?;
    log_chart_key(rec, &pixels)?;
    let (w, h, s, tick) = (pixels.w, pixels.h, pixels.scale, pixels.tick());
    let boundary: Vec<Vec<[f32; 2]>> = c
        .boundary
        .iter()
        .map(|[p, q]| {
            vec![
                [pixels.x(p.0), pixels.y(p.1)],
                [pixels.x(q.0), pixels.y(q.1)],
            ]
        })
        .collect();
    rec.log_static(
        "stability/chart/boundary",
        &LineStrips2D::new(boundary)
            .with_colors([[0, 0, 0]])
            .with_radii([0.25 * tick]),
    )?;
    rec.log_static(
        "stability/chart/operating_point",
        &Points2D::new([[pixels.x(c.scene.0), pixels.y(c.scene.1)]])
            .with_radii([0.35 * s.max(6.0)])
            .with_colors([[0, 0, 0]]),
    )?;
    rec.log_static(
        "stability/chart/operating_point_label",
        &Points2D::new([[0.5 * w, h + 8.5 * tick]])
            .with_radii([0.01])
            .with_colors([AXIS])
            .with_labels([format!(
                "● the scene: {} = {}, {} = {}",
                c.x_key, c.scene.0, c.y_key, c.scene.1
            )]),
    )
}

/// The chart's frame, ticks with their values, and axis titles.
fn log_chart_axes(rec: &RecordingStream, p: &ChartPixels) -> Result<(), RecordingStreamError> {
    let (w, h, tick) = (p.w, p.h, p.tick());
    let mut lines: Vec<Vec<[f32; 2]>> =
        vec![vec![[0.0, 0.0], [w, 0.0], [w, h], [0.0, h], [0.0, 0.0]]];
    let mut at: Vec<[f32; 2]> = Vec::new();
    let mut labels: Vec<String> = Vec::new();
    let first_last = |v: &[f64]| {
        (
            v.first().copied().unwrap_or(0.0),
            v.last().copied().unwrap_or(0.0),
        )
    };
    let (x0, x1) = first_last(&p.c.xs);
    let (y0, y1) = first_last(&p.c.ys);
    for v in ticks(x0, x1) {
        let x = p.x(v);
        lines.push(vec![[x, h], [x, h + tick]]);
        at.push([x, h + 2.5 * tick]);
        labels.push(format!("{v}"));
    }
    for v in ticks(y0, y1) {
        let y = p.y(v);
        lines.push(vec![[0.0, y], [-tick, y]]);
        at.push([-3.0 * tick, y]);
        labels.push(format!("{v}"));
    }
    at.push([0.5 * w, h + 5.5 * tick]);
    labels.push(p.c.x_label.to_string());
    at.push([-3.0 * tick, -2.5 * tick]);
    labels.push(format!("↑ {}", p.c.y_label));
    rec.log_static(
        "stability/chart/axes",
        &LineStrips2D::new(lines)
            .with_colors([AXIS])
            .with_radii([0.15 * tick]),
    )?;
    rec.log_static(
        "stability/chart/tick_labels",
        &Points2D::new(at)
            .with_radii([0.01])
            .with_colors([AXIS])
            .with_labels(labels),
    )
}

/// The colour key beside the chart: decaying (blue) to growing (red), white at 1,
/// on the fixed scale of [`Diverging::GAIN`]; and the boundary's and failed points'
/// meaning.
fn log_chart_key(rec: &RecordingStream, p: &ChartPixels) -> Result<(), RecordingStreamError> {
    let (w, h, tick) = (p.w, p.h, p.tick());
    let scale = Diverging::GAIN;
    let key_h = 33usize;
    let mut key = Vec::with_capacity(3 * 2 * key_h);
    for row in 0..key_h {
        let v = scale.value_at(1.0 - 2.0 * row as f64 / (key_h - 1) as f64);
        for _ in 0..2 {
            key.extend(scale.rgb(v));
        }
    }
    // The bar stands clear of the last x tick's label; its labels are centred on it
    // (Rerun centres a label on its point), short ones at its ends and middle, and
    // the words below the chart.
    let bar_x = w + 8.0 * tick;
    let bar_w = 2.0 * h / key_h as f32;
    rec.log_static(
        "stability/chart/key",
        &rerun::Transform3D::from_translation_scale(
            [bar_x, 0.0, 0.0],
            rerun::Scale3D::uniform(h / key_h as f32),
        ),
    )?;
    rec.log_static(
        "stability/chart/key/colours",
        &Image::from_rgb24(key, [2, key_h as u32]),
    )?;
    let mid = bar_x + 0.5 * bar_w;
    let (hi, lo) = (scale.value_at(1.0), scale.value_at(-1.0));
    let mut key_at = vec![
        [mid, -1.5 * tick],
        [mid, 0.5 * h],
        [mid, h + 1.5 * tick],
        [0.5 * w, h + 12.5 * tick],
    ];
    let mut key_labels = vec![
        format!("≥ ×{hi}"),
        "×1".to_string(),
        format!("≤ ×{lo}"),
        format!(
            "gain per pass: red grows, blue decays (full at ×{hi} and ×{lo}); black line: ×1, the stability boundary"
        ),
    ];
    let failed =
        p.c.gains
            .iter()
            .flatten()
            .filter(|g| !g.is_finite())
            .count();
    if failed > 0 {
        key_at.push([0.5 * w, h + 16.5 * tick]);
        key_labels.push(format!(
            "grey: {failed} points whose analysis failed (named in the CSV and by the command)"
        ));
    }
    rec.log_static(
        "stability/chart/key_labels",
        &Points2D::new(key_at)
            .with_radii([0.01])
            .with_colors([AXIS])
            .with_labels(key_labels),
    )
}
