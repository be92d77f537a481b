//! Small, dependency-free SVG charts for the reproduction report: line plots with
//! axes, ticks, units and a legend, and heat maps.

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
    pub fn to_svg(&self) -> String {
        let all: Vec<(f64, f64)> = self
            .lines
            .iter()
            .flat_map(|l| l.points.iter().copied())
            .filter(|(x, y)| x.is_finite() && y.is_finite() && (!self.log_y || *y > 0.0))
            .collect();
        let fy = |y: f64| if self.log_y { y.log10() } else { y };
        let (mut x0, mut x1, mut y0, mut y1) = all.iter().fold(
            (f64::MAX, f64::MIN, f64::MAX, f64::MIN),
            |(a, b, c, d), &(x, y)| (a.min(x), b.max(x), c.min(fy(y)), d.max(fy(y))),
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
        let (y0, y1) = (y0 - pad, y1 + pad);
        let px = |x: f64| LEFT + (x - x0) / (x1 - x0) * (W - LEFT - RIGHT);
        let py = |y: f64| H - BOTTOM - (fy(y) - y0) / (y1 - y0) * (H - TOP - BOTTOM);
        let mut s = header(self.title);
        // Axes, grid and ticks.
        put!(
            s,
            "<rect x=\"{LEFT}\" y=\"{TOP}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"#444\"/>",
            W - LEFT - RIGHT,
            H - TOP - BOTTOM
        );
        for t in ticks(x0, x1) {
            let x = px(t);
            put!(
                s,
                "<line x1=\"{x:.1}\" y1=\"{TOP}\" x2=\"{x:.1}\" y2=\"{}\" stroke=\"#ddd\"/><text x=\"{x:.1}\" y=\"{}\" text-anchor=\"middle\">{}</text>",
                H - BOTTOM,
                H - BOTTOM + 16.0,
                fmt_tick(t)
            );
        }
        for t in ticks(y0, y1) {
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
        for (k, (x, label)) in self.markers.iter().enumerate() {
            // Staggered, so that labels of nearby markers do not overlap.
            let label_y = TOP + 14.0 + 14.0 * (k % 4) as f64;
            if *x >= x0 && *x <= x1 {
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
                .filter(|(x, y)| x.is_finite() && y.is_finite() && (!self.log_y || *y > 0.0))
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
}

impl HeatMap<'_> {
    pub fn to_svg(&self) -> String {
        let finite = self
            .values
            .iter()
            .flatten()
            .copied()
            .filter(|v| v.is_finite());
        let (lo, hi) = finite.fold((f64::MAX, f64::MIN), |(a, b), v| (a.min(v), b.max(v)));
        let span = if hi > lo { hi - lo } else { 1.0 };
        let (nx, ny) = (self.xs.len().max(1), self.ys.len().max(1));
        let cw = (W - LEFT - RIGHT - 90.0) / nx as f64;
        let ch = (H - TOP - BOTTOM) / ny as f64;
        let mut s = header(self.title);
        for (r, row) in self.values.iter().enumerate() {
            for (c, v) in row.iter().enumerate() {
                let u = if v.is_finite() { (v - lo) / span } else { 0.0 };
                // Dark blue (low) to yellow (high).
                let (red, green, blue) = (
                    (40.0 + 215.0 * u) as u8,
                    (40.0 + 190.0 * u) as u8,
                    (120.0 - 90.0 * u) as u8,
                );
                let (x, y) = (LEFT + c as f64 * cw, H - BOTTOM - (r + 1) as f64 * ch);
                let text = if u > 0.6 { "#000" } else { "#fff" };
                put!(
                    s,
                    "<rect x=\"{x:.1}\" y=\"{y:.1}\" width=\"{cw:.1}\" height=\"{ch:.1}\" fill=\"rgb({red},{green},{blue})\"/><text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\" font-size=\"10\" fill=\"{text}\">{}</text>",
                    x + cw / 2.0,
                    y + ch / 2.0 + 4.0,
                    fmt_tick(*v)
                );
            }
        }
        for (c, x) in self.xs.iter().enumerate() {
            put!(
                s,
                "<text x=\"{:.1}\" y=\"{}\" text-anchor=\"middle\">{}</text>",
                LEFT + (c as f64 + 0.5) * cw,
                H - BOTTOM + 16.0,
                fmt_tick(*x)
            );
        }
        for (r, y) in self.ys.iter().enumerate() {
            put!(
                s,
                "<text x=\"{}\" y=\"{:.1}\" text-anchor=\"end\">{}</text>",
                LEFT - 6.0,
                H - BOTTOM - (r as f64 + 0.5) * ch + 4.0,
                fmt_tick(*y)
            );
        }
        put!(
            s,
            "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text>\n<text x=\"18\" y=\"{}\" text-anchor=\"middle\" transform=\"rotate(-90 18 {})\">{}</text>\n<text x=\"{}\" y=\"{}\">{}: {} … {}</text>",
            LEFT + nx as f64 * cw / 2.0,
            H - 12.0,
            escape(self.x_label),
            (TOP + H - BOTTOM) / 2.0,
            (TOP + H - BOTTOM) / 2.0,
            escape(self.y_label),
            W - RIGHT - 85.0,
            TOP + 14.0,
            escape(self.value_label),
            fmt_tick(lo),
            fmt_tick(hi)
        );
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
}
