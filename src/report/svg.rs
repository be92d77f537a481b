//! Small, dependency-free SVG charts for the reproduction report: line plots with
//! axes, ticks, units and a legend, and heat maps.

use crate::analysis::contour::Segment;

/// One line of a plot.
#[derive(Debug)]
pub struct Line<'a> {
    pub label: &'a str,
    pub color: &'a str,
    pub points: Vec<(f64, f64)>,
    pub dashed: bool,
}

/// A line plot.
#[derive(Debug)]
pub struct Plot<'a> {
    pub title: &'a str,
    pub x_label: &'a str,
    pub y_label: &'a str,
    pub lines: Vec<Line<'a>>,
    /// Vertical markers (x, label), e.g. the paper's resonances.
    pub markers: Vec<(f64, String)>,
    pub log_y: bool,
    /// A log10 x axis (the work of a work-precision diagram).
    pub log_x: bool,
    /// One unit is as long on both axes (the Nyquist plot's circle stays round).
    pub equal_aspect: bool,
    /// The y axis reaches so high that the legend, at the top right, sits above every
    /// line (for lines that span the whole width).
    pub legend_clear: bool,
}

const W: f64 = 760.0;
const H: f64 = 400.0;
const LEFT: f64 = 80.0;
const RIGHT: f64 = 20.0;
const TOP: f64 = 40.0;
const BOTTOM: f64 = 55.0;

/// Round tick positions covering `[lo, hi]`.
fn ticks(lo: f64, hi: f64) -> Vec<f64> {
    let span = (hi - lo).abs().max(f64::MIN_POSITIVE);
    let raw = span / 6.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * mag);
    let mut t = (lo / step).ceil() * step;
    let mut out = Vec::new();
    while t <= hi + 1e-9 * span {
        out.push(if t.abs() < 1e-12 * span { 0.0 } else { t });
        t += step;
    }
    out
}

/// Tick positions (as log10) covering `[lo, hi]` (log10 too) at 1, 2 and 5 of each
/// decade, or at the decades alone over more than two of them.
fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let mantissas: &[f64] = if hi - lo > 2.0 {
        &[1.0]
    } else {
        &[1.0, 2.0, 5.0]
    };
    let mut out = Vec::new();
    for decade in lo.floor() as i32..=hi.ceil() as i32 {
        for m in mantissas {
            let t = (m * 10f64.powi(decade)).log10();
            if t >= lo - 1e-9 && t <= hi + 1e-9 {
                out.push(t);
            }
        }
    }
    out
}

fn fmt_tick(v: f64) -> String {
    if v != 0.0 && (v.abs() >= 1e4 || v.abs() < 1e-2) {
        format!("{v:.0e}")
    } else {
        let s = format!("{v:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// The opening of a chart: the SVG element, a white background and the title.
fn header(title: &str) -> String {
    format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{W}\" height=\"{H}\" viewBox=\"0 0 {W} {H}\" font-family=\"sans-serif\" font-size=\"12\">\n\
         <rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n\
         <text x=\"{}\" y=\"22\" text-anchor=\"middle\" font-size=\"15\">{}</text>\n",
        W / 2.0,
        escape(title)
    )
}

impl Plot<'_> {
    /// The axes' ranges: the data's, padded in y, and widened to the plot area's
    /// proportions for equal axes (y in log10 for a log scale).
    fn bounds(&self) -> (f64, f64, f64, f64) {
        let all: Vec<(f64, f64)> = self
            .lines
            .iter()
            .flat_map(|l| l.points.iter().copied())
            .filter(|&p| self.drawable(p))
            .collect();
        let (fx, fy) = (self.fx(), self.fy());
        let (mut x0, mut x1, mut y0, mut y1) = all.iter().fold(
            (f64::MAX, f64::MIN, f64::MAX, f64::MIN),
            |(a, b, c, d), &(x, y)| (a.min(fx(x)), b.max(fx(x)), c.min(fy(y)), d.max(fy(y))),
        );
        if all.is_empty() {
            (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
        }
        if x1 <= x0 {
            x1 = x0 + 1.0;
        }
        if y1 <= y0 {
            y1 = y0 + 1.0;
        }
        let pad = 0.05 * (y1 - y0);
        let (mut y0, mut y1) = (y0 - pad, y1 + pad);
        if self.legend_clear {
            let plot_height = H - TOP - BOTTOM;
            let below_legend = plot_height - self.legend_height() - 8.0;
            y1 = y0 + (y1 - y0) * plot_height / below_legend;
        }
        if self.equal_aspect {
            // Widen the shorter span about its middle to the plot area's proportions.
            let (pw, ph) = (W - LEFT - RIGHT, H - TOP - BOTTOM);
            let (sx, sy) = (x1 - x0, y1 - y0);
            if sx / pw > sy / ph {
                let (mid, half) = (0.5 * (y0 + y1), 0.5 * sx * ph / pw);
                (y0, y1) = (mid - half, mid + half);
            } else {
                let (mid, half) = (0.5 * (x0 + x1), 0.5 * sy * pw / ph);
                (x0, x1) = (mid - half, mid + half);
            }
        }
        (x0, x1, y0, y1)
    }

    /// The y axis' ticks over `[y0, y1]` (log10 on a log axis). A log axis over more
    /// than six decades is ticked at whole decades, one in every so many to keep eight
    /// or fewer, where round steps of the exponent would skip five at a time.
    fn y_ticks(&self, y0: f64, y1: f64) -> Vec<f64> {
        let span = y1 - y0;
        if !self.log_y || span <= 6.0 {
            return ticks(y0, y1);
        }
        let step = (span / 8.0).ceil();
        let mut t = (y0 / step).ceil() * step;
        let mut out = Vec::new();
        while t <= y1 + 1e-9 {
            out.push(t);
            t += step;
        }
        out
    }

    /// The legend's height from the plot area's top (px).
    fn legend_height(&self) -> f64 {
        16.0 * self.lines.len() as f64 + 12.0
    }

    /// The x axis' coordinate of a value: its log10 on a log axis.
    fn fx(&self) -> impl Fn(f64) -> f64 {
        let log = self.log_x;
        move |x| if log { x.log10() } else { x }
    }

    fn fy(&self) -> impl Fn(f64) -> f64 {
        let log = self.log_y;
        move |y| if log { y.log10() } else { y }
    }

    /// Finite, and positive on a log axis.
    fn drawable(&self, (x, y): (f64, f64)) -> bool {
        x.is_finite() && y.is_finite() && (!self.log_x || x > 0.0) && (!self.log_y || y > 0.0)
    }

    pub fn to_svg(&self) -> String {
        let (fx, fy) = (self.fx(), self.fy());
        let (x0, x1, y0, y1) = self.bounds();
        let px = |x: f64| LEFT + (fx(x) - x0) / (x1 - x0) * (W - LEFT - RIGHT);
        let py = |y: f64| H - BOTTOM - (fy(y) - y0) / (y1 - y0) * (H - TOP - BOTTOM);
        let mut s = header(self.title);
        // Axes, grid and ticks.
        put!(
            s,
            "<rect x=\"{LEFT}\" y=\"{TOP}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"#444\"/>",
            W - LEFT - RIGHT,
            H - TOP - BOTTOM
        );
        let x_ticks = if self.log_x {
            log_ticks(x0, x1)
        } else {
            ticks(x0, x1)
        };
        for t in x_ticks {
            let x = LEFT + (t - x0) / (x1 - x0) * (W - LEFT - RIGHT);
            let label = if self.log_x {
                fmt_tick(10f64.powf(t))
            } else {
                fmt_tick(t)
            };
            put!(
                s,
                "<line x1=\"{x:.1}\" y1=\"{TOP}\" x2=\"{x:.1}\" y2=\"{}\" stroke=\"#ddd\"/><text x=\"{x:.1}\" y=\"{}\" text-anchor=\"middle\">{label}</text>",
                H - BOTTOM,
                H - BOTTOM + 16.0,
            );
        }
        for t in self.y_ticks(y0, y1) {
            let y = H - BOTTOM - (t - y0) / (y1 - y0) * (H - TOP - BOTTOM);
            let label = if self.log_y {
                fmt_tick(10f64.powf(t))
            } else {
                fmt_tick(t)
            };
            put!(
                s,
                "<line x1=\"{LEFT}\" y1=\"{y:.1}\" x2=\"{}\" y2=\"{y:.1}\" stroke=\"#ddd\"/><text x=\"{}\" y=\"{:.1}\" text-anchor=\"end\">{label}</text>",
                W - RIGHT,
                LEFT - 6.0,
                y + 4.0
            );
        }
        put!(
            s,
            "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text>\n<text x=\"18\" y=\"{}\" text-anchor=\"middle\" transform=\"rotate(-90 18 {})\">{}</text>",
            (LEFT + W - RIGHT) / 2.0,
            H - 12.0,
            escape(self.x_label),
            (TOP + H - BOTTOM) / 2.0,
            (TOP + H - BOTTOM) / 2.0,
            escape(self.y_label)
        );
        let legend_bottom = TOP + 12.0 + 16.0 * self.lines.len() as f64;
        for (k, (x, label)) in self.markers.iter().enumerate() {
            // Staggered, so that labels of nearby markers do not overlap, and below
            // the legend where they would run under it (about 6 px per character).
            let under_legend =
                px(*x) + 3.0 + 6.0 * label.chars().count() as f64 > W - RIGHT - 236.0;
            let top = if under_legend { legend_bottom } else { TOP };
            let label_y = top + 14.0 + 14.0 * (k % 4) as f64;
            if fx(*x) >= x0 && fx(*x) <= x1 {
                put!(
                    s,
                    "<line x1=\"{0:.1}\" y1=\"{TOP}\" x2=\"{0:.1}\" y2=\"{1}\" stroke=\"#888\" stroke-dasharray=\"4 3\"/><text x=\"{2:.1}\" y=\"{3}\" font-size=\"11\" fill=\"#555\">{4}</text>",
                    px(*x),
                    H - BOTTOM,
                    px(*x) + 3.0,
                    label_y,
                    escape(label)
                );
            }
        }
        // Lines, then the legend on a white panel.
        put!(
            s,
            "<rect x=\"{}\" y=\"{}\" width=\"232\" height=\"{}\" fill=\"white\" fill-opacity=\"0.85\" stroke=\"#ccc\"/>",
            W - RIGHT - 236.0,
            TOP + 4.0,
            16.0 * self.lines.len() as f64 + 8.0
        );
        for (k, line) in self.lines.iter().enumerate() {
            let path: Vec<String> = line
                .points
                .iter()
                .filter(|&&p| self.drawable(p))
                .map(|&(x, y)| format!("{:.1},{:.1}", px(x), py(y)))
                .collect();
            let dash = if line.dashed {
                " stroke-dasharray=\"6 4\""
            } else {
                ""
            };
            put!(
                s,
                "<polyline fill=\"none\" stroke=\"{}\" stroke-width=\"1.4\"{dash} points=\"{}\"/>",
                line.color,
                path.join(" ")
            );
            let ly = TOP + 16.0 + 16.0 * k as f64;
            put!(
                s,
                "<line x1=\"{0}\" y1=\"{1:.1}\" x2=\"{2}\" y2=\"{1:.1}\" stroke=\"{3}\" stroke-width=\"2\"{dash}/><text x=\"{4}\" y=\"{5:.1}\">{6}</text>",
                W - RIGHT - 230.0,
                ly,
                W - RIGHT - 205.0,
                line.color,
                W - RIGHT - 200.0,
                ly + 4.0,
                escape(line.label)
            );
        }
        s.push_str("</svg>\n");
        s
    }
}

/// The colour of a cell without a value (a point whose analysis failed): a mid grey,
/// which the diverging scale, white at its middle, never gives.
pub const MISSING_RGB: [u8; 3] = [150, 150, 150];

/// A ratio's colour scale: white at `mid`, red above and blue below, by the logarithm
/// of the ratio, so that ×2 and ×0.5 are as strong; full at `mid·full` and
/// `mid/full` and beyond.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Diverging {
    pub mid: f64,
    pub full: f64,
}

impl Diverging {
    /// The gain per pass: white at 1 (the stability boundary), full red at ×1.25 per
    /// pass (a waviness growing ninefold in ten passes, chatter by any measure) and
    /// full blue at ×0.8. A fixed scale, so that a pale cell is always near the
    /// boundary, whatever else the map holds.
    pub const GAIN: Diverging = Diverging {
        mid: 1.0,
        full: 1.25,
    };

    /// A scale around `mid` that `values` just fill (at least ±1 %).
    pub fn around(mid: f64, values: &[Vec<f64>]) -> Diverging {
        let reach = values
            .iter()
            .flatten()
            .filter(|v| v.is_finite() && **v > 0.0)
            .map(|v| (v / mid).ln().abs())
            .fold(0.01f64, f64::max);
        Diverging {
            mid,
            full: reach.exp(),
        }
    }

    /// Where `v` lies: −1 (full blue) … 0 (white) … 1 (full red); `None` without a
    /// positive value.
    pub fn position(&self, v: f64) -> Option<f64> {
        let d = (v / self.mid).ln() / self.full.ln();
        d.is_finite().then(|| d.clamp(-1.0, 1.0))
    }

    pub fn rgb(&self, v: f64) -> [u8; 3] {
        let Some(d) = self.position(v) else {
            return MISSING_RGB;
        };
        let fade = |full: f64| (255.0 - (255.0 - full) * d.abs()) as u8;
        if d >= 0.0 {
            [fade(200.0), fade(30.0), fade(30.0)]
        } else {
            [fade(30.0), fade(80.0), fade(200.0)]
        }
    }

    /// The value at position `d` (−1 … 1).
    pub fn value_at(&self, d: f64) -> f64 {
        self.mid * self.full.powf(d)
    }
}

/// Where `v` lies along `axis`, in cells from its start: a map's cell centres sit at
/// the axis's values, i + ½ (the middle of the one cell for a one-value axis).
pub fn cell_position(v: f64, axis: &[f64]) -> f64 {
    match (axis.first(), axis.last()) {
        (Some(&a), Some(&b)) if axis.len() > 1 && a != b => {
            (v - a) / (b - a) * (axis.len() - 1) as f64 + 0.5
        }
        _ => 0.5,
    }
}

/// [`cell_position`], or `None` outside the cells.
fn cell_units(v: f64, axis: &[f64]) -> Option<f64> {
    let u = cell_position(v, axis);
    (!axis.is_empty() && u >= 0.0 && u <= axis.len() as f64).then_some(u)
}

/// A heat map of `values[row][col]` over `xs` (columns) and `ys` (rows).
#[derive(Debug)]
pub struct HeatMap<'a> {
    pub title: &'a str,
    pub x_label: &'a str,
    pub y_label: &'a str,
    pub xs: Vec<f64>,
    pub ys: Vec<f64>,
    pub values: Vec<Vec<f64>>,
    pub value_label: &'a str,
    /// A point to mark (the scene's operating point), in axis units.
    pub marker: Option<(f64, f64)>,
    /// Colour diverging around a value (blue below, red above), instead of the
    /// sequential scale: for a gain per pass, [`Diverging::GAIN`].
    pub diverging: Option<Diverging>,
    /// A level line drawn over the cells (the stability boundary), in axis units,
    /// and what it is.
    pub contour: Vec<Segment>,
    pub contour_label: &'a str,
}

impl HeatMap<'_> {
    /// The smallest and largest finite value.
    pub fn range(&self) -> (f64, f64) {
        self.values
            .iter()
            .flatten()
            .copied()
            .filter(|v| v.is_finite())
            .fold((f64::MAX, f64::MIN), |(a, b), v| (a.min(v), b.max(v)))
    }

    /// A cell's colour for the value `v` in the map's `range`, and whether text on
    /// it should be white.
    pub fn cell_rgb(&self, v: f64, (lo, hi): (f64, f64)) -> ([u8; 3], bool) {
        let span = if hi > lo { hi - lo } else { 1.0 };
        if !v.is_finite() {
            return (MISSING_RGB, false);
        }
        let u = (v - lo) / span;
        match self.diverging {
            Some(scale) => {
                let rgb = scale.rgb(v);
                (rgb, f64::from(rgb[0].min(rgb[1]).min(rgb[2])) < 110.0)
            }
            // Dark blue (low) to yellow (high).
            None => (
                [
                    (40.0 + 215.0 * u) as u8,
                    (40.0 + 190.0 * u) as u8,
                    (120.0 - 90.0 * u) as u8,
                ],
                u <= 0.6,
            ),
        }
    }

    /// The colour bar at `bx`, with the value's name above it and the values at its
    /// ends (and at the middle of a diverging scale).
    fn colour_bar(&self, s: &mut String, bx: f64, (lo, hi): (f64, f64)) {
        let bh = H - TOP - BOTTOM;
        let span = if hi > lo { hi - lo } else { 1.0 };
        put!(
            *s,
            "<text x=\"{bx}\" y=\"{}\" font-size=\"11\">{}</text>",
            TOP - 6.0,
            escape(self.value_label)
        );
        let steps = 40u32;
        // A diverging scale's bar runs over the colours, from full blue to full red.
        let (lo, hi) = self
            .diverging
            .map_or((lo, hi), |d| (d.value_at(-1.0), d.value_at(1.0)));
        let along = |u: f64| match self.diverging {
            Some(d) => d.value_at(2.0 * u - 1.0),
            None => lo + span * u,
        };
        for k in 0..steps {
            let v = along((f64::from(k) + 0.5) / f64::from(steps));
            let ([r, g, b], _) = self.cell_rgb(v, (lo, hi));
            put!(
                *s,
                "<rect x=\"{bx}\" y=\"{:.1}\" width=\"14\" height=\"{:.2}\" fill=\"rgb({r},{g},{b})\"/>",
                TOP + bh * (1.0 - f64::from(k + 1) / f64::from(steps)),
                bh / f64::from(steps) + 0.3
            );
        }
        let (top, bottom) = match self.diverging {
            Some(_) => (format!("≥ {}", fmt_tick(hi)), format!("≤ {}", fmt_tick(lo))),
            None => (fmt_tick(hi), fmt_tick(lo)),
        };
        for (text, y) in [(top, TOP + 4.0), (bottom, TOP + bh)] {
            put!(
                *s,
                "<text x=\"{}\" y=\"{y:.1}\" font-size=\"11\">{}</text>",
                bx + 18.0,
                escape(&text)
            );
        }
        if let Some(d) = self.diverging {
            put!(
                *s,
                "<text x=\"{}\" y=\"{:.1}\" font-size=\"11\">{}</text>",
                bx + 18.0,
                TOP + 0.5 * bh + 4.0,
                fmt_tick(d.mid)
            );
        }
    }

    /// The contour over the cells and the legend line above them (what the contour
    /// is, and how many cells have no value).
    fn overlay(&self, s: &mut String, cw: f64, ch: f64) {
        let place = cell_units;
        let mut path = String::new();
        for [p, q] in &self.contour {
            if let (Some(u0), Some(w0), Some(u1), Some(w1)) = (
                place(p.0, &self.xs),
                place(p.1, &self.ys),
                place(q.0, &self.xs),
                place(q.1, &self.ys),
            ) {
                put!(
                    path,
                    "M{:.1} {:.1}L{:.1} {:.1}",
                    LEFT + u0 * cw,
                    H - BOTTOM - w0 * ch,
                    LEFT + u1 * cw,
                    H - BOTTOM - w1 * ch
                );
            }
        }
        let mut legend = Vec::new();
        if !path.is_empty() {
            put!(
                *s,
                "<path d=\"{path}\" fill=\"none\" stroke=\"#000\" stroke-width=\"2.5\" stroke-linecap=\"round\"/>"
            );
            legend.push(format!("━ {}", self.contour_label));
        }
        let missing = self
            .values
            .iter()
            .flatten()
            .filter(|v| !v.is_finite())
            .count();
        if missing > 0 {
            legend.push(format!("grey ×: {missing} points failed"));
        }
        if !legend.is_empty() {
            put!(
                *s,
                "<text x=\"{LEFT}\" y=\"{}\" font-size=\"11\">{}</text>",
                TOP - 8.0,
                escape(&legend.join("; "))
            );
        }
    }

    pub fn to_svg(&self) -> String {
        let (lo, hi) = self.range();
        let (nx, ny) = (self.xs.len().max(1), self.ys.len().max(1));
        let cw = (W - LEFT - RIGHT - 90.0) / nx as f64;
        let ch = (H - TOP - BOTTOM) / ny as f64;
        let mut s = header(self.title);
        // Values in the cells only while they stay legible.
        let labelled = nx * ny <= 120;
        for (r, row) in self.values.iter().enumerate() {
            for (c, v) in row.iter().enumerate() {
                let ([red, green, blue], dark) = self.cell_rgb(*v, (lo, hi));
                let (x, y) = (LEFT + c as f64 * cw, H - BOTTOM - (r + 1) as f64 * ch);
                put!(
                    s,
                    "<rect x=\"{x:.1}\" y=\"{y:.1}\" width=\"{:.2}\" height=\"{:.2}\" fill=\"rgb({red},{green},{blue})\"/>",
                    cw + 0.3,
                    ch + 0.3
                );
                if labelled {
                    let text = if dark { "#fff" } else { "#000" };
                    put!(
                        s,
                        "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\" font-size=\"10\" fill=\"{text}\">{}</text>",
                        x + cw / 2.0,
                        y + ch / 2.0 + 4.0,
                        if v.is_finite() {
                            fmt_tick(*v)
                        } else {
                            "×".into()
                        }
                    );
                }
            }
        }
        self.overlay(&mut s, cw, ch);
        let place = cell_units;
        if let Some((mx, my)) = self.marker
            && let (Some(u), Some(w)) = (place(mx, &self.xs), place(my, &self.ys))
        {
            put!(
                s,
                "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"6\" fill=\"none\" stroke=\"#000\" stroke-width=\"2\"/><text x=\"{:.1}\" y=\"{:.1}\" font-size=\"11\" paint-order=\"stroke\" stroke=\"#fff\" stroke-width=\"3\">scene</text>",
                LEFT + u * cw,
                H - BOTTOM - w * ch,
                LEFT + u * cw + 8.0,
                H - BOTTOM - w * ch - 6.0
            );
        }
        // Axis labels: each cell's value when there are few, round ticks otherwise.
        let axis_ticks = |axis: &[f64]| -> Vec<(f64, f64)> {
            let n = axis.len();
            let (Some(&a), Some(&b)) = (axis.first(), axis.last()) else {
                return Vec::new();
            };
            if n <= 12 || a == b {
                return axis
                    .iter()
                    .enumerate()
                    .map(|(i, &v)| (i as f64 + 0.5, v))
                    .collect();
            }
            ticks(a.min(b), a.max(b))
                .into_iter()
                .map(|t| ((t - a) / (b - a) * (n - 1) as f64 + 0.5, t))
                .collect()
        };
        for (u, x) in axis_ticks(&self.xs) {
            put!(
                s,
                "<text x=\"{:.1}\" y=\"{}\" text-anchor=\"middle\">{}</text>",
                LEFT + u * cw,
                H - BOTTOM + 16.0,
                fmt_tick(x)
            );
        }
        for (u, y) in axis_ticks(&self.ys) {
            put!(
                s,
                "<text x=\"{}\" y=\"{:.1}\" text-anchor=\"end\">{}</text>",
                LEFT - 6.0,
                H - BOTTOM - u * ch + 4.0,
                fmt_tick(y)
            );
        }
        put!(
            s,
            "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text>\n<text x=\"18\" y=\"{}\" text-anchor=\"middle\" transform=\"rotate(-90 18 {})\">{}</text>",
            LEFT + nx as f64 * cw / 2.0,
            H - 12.0,
            escape(self.x_label),
            (TOP + H - BOTTOM) / 2.0,
            (TOP + H - BOTTOM) / 2.0,
            escape(self.y_label)
        );
        self.colour_bar(&mut s, LEFT + nx as f64 * cw + 30.0, (lo, hi));
        s.push_str("</svg>\n");
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_and_cover_the_range() {
        assert_eq!(ticks(0.0, 10.0), vec![0.0, 2.0, 4.0, 6.0, 8.0, 10.0]);
        let t = ticks(1.0, 500.0);
        assert!(t.first().is_some_and(|&v| v >= 1.0) && t.last().is_some_and(|&v| v <= 500.0));
        assert!(t.windows(2).all(|w| (w[1] - w[0] - 100.0).abs() < 1e-9));
    }

    #[test]
    fn log_ticks_fall_on_one_two_five_or_on_the_decades() {
        let values = |lo: f64, hi: f64| -> Vec<f64> {
            log_ticks(lo.log10(), hi.log10())
                .into_iter()
                .map(|t| (10f64.powf(t) * 1e6).round() / 1e6)
                .collect()
        };
        assert_eq!(values(3e-3, 0.1), vec![5e-3, 0.01, 0.02, 0.05, 0.1]);
        assert_eq!(values(2e3, 3e6), vec![1e4, 1e5, 1e6]);
    }

    /// Over many decades a log y axis is ticked at every second (or third…) decade,
    /// never at five at a time; over a few, as a linear axis of the exponent.
    #[test]
    fn a_log_y_axis_over_many_decades_is_ticked_at_whole_decades() {
        let plot = Plot {
            title: "t",
            x_label: "x",
            y_label: "y",
            lines: Vec::new(),
            markers: Vec::new(),
            log_y: true,
            log_x: false,
            equal_aspect: false,
            legend_clear: false,
        };
        assert_eq!(
            plot.y_ticks(-11.0, 1.5),
            vec![-10.0, -8.0, -6.0, -4.0, -2.0, 0.0]
        );
        assert_eq!(plot.y_ticks(-8.0, -2.0), ticks(-8.0, -2.0));
        for span in [6.5, 9.0, 13.5, 20.0] {
            let t = plot.y_ticks(-span, 0.0);
            assert!((4..=9).contains(&t.len()), "{span}: {t:?}");
            assert!(t.iter().all(|v| v.fract() == 0.0), "{span}: {t:?}");
        }
    }

    #[test]
    fn a_plot_names_its_axes_and_legend_and_draws_every_line() {
        let plot = Plot {
            title: "t",
            x_label: "frequency (Hz)",
            y_label: "amplitude (m/N)",
            lines: vec![
                Line {
                    label: "sweep",
                    color: "#d62",
                    points: vec![(1.0, 1.0), (2.0, 3.0)],
                    dashed: false,
                },
                Line {
                    label: "modal",
                    color: "#26d",
                    points: vec![(1.0, 2.0), (2.0, 1.0)],
                    dashed: true,
                },
            ],
            markers: vec![(1.5, "paper".into())],
            log_y: true,
            equal_aspect: false,
            legend_clear: false,
            log_x: false,
        };
        let svg = plot.to_svg();
        for text in [
            "frequency (Hz)",
            "amplitude (m/N)",
            "sweep",
            "modal",
            "paper",
        ] {
            assert!(svg.contains(text), "{text}");
        }
        assert_eq!(svg.matches("<polyline").count(), 2);
    }

    #[test]
    fn an_equal_aspect_plot_keeps_a_circle_round() {
        let circle: Vec<(f64, f64)> = (0..=360)
            .map(|k| {
                let a = f64::from(k).to_radians();
                (a.cos(), 0.5 + a.sin())
            })
            .collect();
        let plot = Plot {
            title: "t",
            x_label: "Re",
            y_label: "Im",
            lines: vec![Line {
                label: "circle",
                color: "#000",
                points: circle,
                dashed: false,
            }],
            markers: Vec::new(),
            log_y: false,
            equal_aspect: true,
            legend_clear: false,
            log_x: false,
        };
        let svg = plot.to_svg();
        let points = svg
            .split("points=\"")
            .nth(1)
            .and_then(|rest| rest.split('"').next())
            .unwrap();
        let xy: Vec<(f64, f64)> = points
            .split(' ')
            .map(|p| {
                let (x, y) = p.split_once(',').unwrap();
                (x.parse().unwrap(), y.parse().unwrap())
            })
            .collect();
        let span = |f: fn(&(f64, f64)) -> f64| {
            let v: Vec<f64> = xy.iter().map(f).collect();
            v.iter().copied().fold(f64::MIN, f64::max) - v.iter().copied().fold(f64::MAX, f64::min)
        };
        let (w, h) = (span(|p| p.0), span(|p| p.1));
        assert!((w / h - 1.0).abs() < 0.01, "{w} × {h}");
    }

    /// White at 1, full at ×2 and ×0.5 and beyond, as strong at ×k as at ×1/k, and
    /// grey where there is no value.
    #[test]
    fn the_diverging_scale_is_white_at_its_middle_and_saturates_at_the_ends() {
        let g = Diverging::GAIN;
        assert_eq!(g.rgb(1.0), [255, 255, 255]);
        assert_eq!(g.rgb(1.25), [200, 30, 30]);
        assert_eq!(g.rgb(8.0), [200, 30, 30]);
        assert_eq!(g.rgb(0.8), [30, 80, 200]);
        assert_eq!(g.rgb(f64::NAN), MISSING_RGB);
        let (up, down) = (g.position(1.1).unwrap(), g.position(1.0 / 1.1).unwrap());
        assert!((up + down).abs() < 1e-12 && up > 0.4, "{up} {down}");
        let map = HeatMap {
            title: "t",
            x_label: "x",
            y_label: "y",
            xs: (0..50).map(f64::from).collect(),
            ys: (0..40).map(f64::from).collect(),
            values: vec![vec![1.0; 50]; 40],
            value_label: "gain",
            marker: Some((10.0, 20.0)),
            diverging: Some(Diverging::GAIN),
            contour: vec![[(0.0, 0.0), (49.0, 39.0)]],
            contour_label: "gain = 1",
        };
        let svg = map.to_svg();
        assert_eq!(svg.matches("<circle").count(), 1);
        assert_eq!(svg.matches("<path").count(), 1);
        assert!(svg.contains("━ gain = 1"));
        // 2000 cells are too many to label.
        assert!(!svg.contains("font-size=\"10\""));
    }
}
