//! The "one grit" view (the paper's Fig. 5 from the run, docs/model.md §11): for each
//! run, the contact in the plane of the wheel with one grit's path, the paths of the
//! grits before it and the material they left, and under it that grit's chip drawn
//! along its path; and the plots of the chip's thickness, length and angle.

use super::paths;
use std::collections::VecDeque;

use rerun::{Arrows2D, LineStrips2D, Points2D, RecordingStream, RecordingStreamError, Scalars};
use rerun::{SeriesLines, TimeColumn};

use super::style::color;
use crate::scene::Mode;
use crate::session::chips::GRITS_BEFORE;
use crate::session::{ChipFrame, ChipScale, GritDrawing};

/// Points of a line in the drawing, at most.
const LINE_POINTS: usize = 40;

/// The plotted figures of a chip: entity name and legend.
pub const SERIES: [(&str, &str); 3] = [
    ("chip_h_max", "one grit's largest chip thickness (µm)"),
    ("chip_length", "one grit's contact length (mm)"),
    ("chip_angle", "chip's profile line against n (°)"),
];

/// How the drawing is scaled, from the session's [`ChipScale`]: for the depth the
/// first pass cuts, the textbook's contact length l and chip h, the depth drawn about
/// l high and the chip 0.35·l (factors rounded down to 1, 2 or 5 times a power of
/// ten). These are the largest factors: a drawing whose heights or chips would leave
/// their room is drawn smaller ([`Factors::fitting`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GritScale {
    /// Heights in the contact drawing, against lengths along the workpiece.
    pub heights: f64,
    /// Chip thicknesses in the chip's drawing.
    pub chip_thickness: f64,
    /// The textbook contact length (mm), which the view's bounds follow.
    pub length_mm: f64,
}

impl GritScale {
    pub fn new(chip: &ChipScale) -> Self {
        let l = chip.contact_length_m * 1e3;
        Self {
            heights: round_down_125(l / (chip.depth_m * 1e3)),
            chip_thickness: round_down_125(0.35 * l / (chip.max_chip_thickness_m * 1e3)),
            length_mm: l,
        }
    }

    /// The chip's base line under the grit's lowest point (mm, the view's y down).
    fn base_mm(&self) -> f32 {
        (0.6 * self.length_mm) as f32
    }

    /// The view's bounds: x and y ranges (mm).
    pub fn bounds_mm(&self) -> ([f32; 2], [f32; 2]) {
        let l = self.length_mm as f32;
        ([-0.5 * l, 1.5 * l], [-1.45 * l, 0.7 * l])
    }
}

/// The factors one drawing is drawn at: the scene's, lowered in 1–2–5 steps where
/// the run's heights or chips outgrow them (a vibration larger than the depth, chips
/// far thicker than the textbook's at a low work speed), so that the drawing stays
/// in its bounds. The drawing's text says them.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Factors {
    heights: f64,
    chip_thickness: f64,
    /// The height drawn at the middle of the heights' room (m, against the stock's
    /// top): the middle of what is drawn.
    centre_m: f64,
    /// Where the grit's lowest point is drawn (mm): the shown nodes centred in the
    /// view.
    lowest_x_mm: f32,
}

/// The middle of the heights' room, and its height, in units of the contact length
/// (the view's y runs down; the chip's room is below it, the figures above).
const HEIGHTS_CENTRE_L: f32 = -0.4;
const HEIGHTS_ROOM_L: f64 = 1.0;

impl Factors {
    /// At most `scale`'s factors, with the heights' range `[low_m, high_m]` drawn
    /// within [`HEIGHTS_ROOM_L`]·l and the thickest chip (m) within 0.35·l.
    fn fitting(
        scale: &GritScale,
        (low_m, high_m): (f64, f64),
        thickest_m: f64,
        lowest_x_mm: f32,
    ) -> Self {
        let l_mm = scale.length_mm;
        let fit = |largest: f64, room_mm: f64, size_m: f64| {
            if size_m > 0.0 && size_m.is_finite() {
                largest.min(round_down_125(room_mm / (size_m * 1e3)))
            } else {
                largest
            }
        };
        Self {
            heights: fit(scale.heights, HEIGHTS_ROOM_L * l_mm, high_m - low_m),
            chip_thickness: fit(scale.chip_thickness, 0.35 * l_mm, thickest_m),
            centre_m: 0.5 * (low_m + high_m),
            lowest_x_mm,
        }
    }
}

/// The largest of 1, 2, 5 × 10^k not above `x`.
fn round_down_125(x: f64) -> f64 {
    if !(x.is_finite() && x > 0.0) {
        return 1.0;
    }
    let p = 10f64.powf(x.log10().floor());
    [5.0, 2.0, 1.0]
        .into_iter()
        .map(|m| m * p)
        .find(|&v| v <= x)
        .unwrap_or(p)
}

/// The drawing's root for a run.
pub fn root(mode: Mode) -> String {
    format!("grit/{}", mode.name())
}

/// One run's plotted chips and their drawing.
pub struct GritLog {
    mode: Mode,
    scale: GritScale,
    /// The factors of the drawing being drawn.
    drawn: Factors,
    times: Vec<f64>,
    thickness_um: Vec<f64>,
    length_mm: Vec<f64>,
    angle_times: Vec<f64>,
    angle_deg: Vec<f64>,
    /// The plotted chips' thickness profiles over the last exciter period, with
    /// their times.
    cycle: VecDeque<(f64, Vec<[f64; 2]>)>,
}

impl GritLog {
    pub fn new(mode: Mode, scale: GritScale) -> Self {
        Self {
            mode,
            scale,
            drawn: Factors {
                heights: scale.heights,
                chip_thickness: scale.chip_thickness,
                centre_m: 0.0,
                lowest_x_mm: 0.0,
            },
            times: Vec::new(),
            thickness_um: Vec::new(),
            length_mm: Vec::new(),
            angle_times: Vec::new(),
            angle_deg: Vec::new(),
            cycle: VecDeque::new(),
        }
    }

    /// Buffers a chip for the plots, and its profile for the drawing's pale chips.
    pub fn chip(&mut self, c: &ChipFrame) {
        self.times.push(c.t_s);
        self.thickness_um.push(c.max_thickness_m * 1e6);
        self.length_mm.push(c.contact_length_m * 1e3);
        if let Some(a) = c.profile_angle_deg {
            self.angle_times.push(c.t_s);
            self.angle_deg.push(a);
        }
        if !c.outline_m.is_empty() {
            self.cycle.push_back((c.t_s, c.outline_m.clone()));
        }
    }

    /// Sends the plotted chips gathered so far.
    pub fn flush(&mut self, rec: &RecordingStream) -> Result<(), RecordingStreamError> {
        let mode = self.mode;
        if !self.times.is_empty() {
            let times = std::mem::take(&mut self.times);
            for (name, values) in [
                (SERIES[0].0, &mut self.thickness_um),
                (SERIES[1].0, &mut self.length_mm),
            ] {
                let time = TimeColumn::new_duration_secs(paths::TIMELINE, times.iter().copied());
                let column = Scalars::new(std::mem::take(values)).columns_of_unit_batches()?;
                rec.send_columns(super::plots::path(name, mode), [time], column)?;
            }
        }
        if !self.angle_times.is_empty() {
            let time = TimeColumn::new_duration_secs(
                paths::TIMELINE,
                std::mem::take(&mut self.angle_times),
            );
            let column =
                Scalars::new(std::mem::take(&mut self.angle_deg)).columns_of_unit_batches()?;
            rec.send_columns(super::plots::path(SERIES[2].0, mode), [time], column)?;
        }
        Ok(())
    }

    /// A thickness profile as drawn: lengths from its grit's lowest point, thickness
    /// up from the base line (mm, the view's y down).
    fn profile(&self, outline_m: &[[f64; 2]]) -> Vec<[f32; 2]> {
        let base = self.scale.base_mm();
        outline_m
            .iter()
            .map(|[s, h]| {
                [
                    self.drawn.lowest_x_mm + (s * 1e3) as f32,
                    base - (h * 1e3 * self.drawn.chip_thickness) as f32,
                ]
            })
            .collect()
    }

    /// Draws the session's drawing at `t_s` (the recording's time).
    pub fn draw(
        &mut self,
        rec: &RecordingStream,
        t_s: f64,
        d: &GritDrawing,
    ) -> Result<(), RecordingStreamError> {
        while self
            .cycle
            .front()
            .is_some_and(|(t, _)| *t < t_s - d.period_s)
        {
            self.cycle.pop_front();
        }
        rec.set_duration_secs(paths::TIMELINE, t_s);
        let thin = self.shown_nodes(d);
        self.drawn = self.factors(d, &thin);
        self.draw_paths(rec, d, &thin)?;
        self.draw_chip(rec, d, &thin)?;
        self.draw_profile_line(rec, d)
    }

    /// The factors that keep `d` in its bounds: its heights over the shown nodes
    /// (the material, the grit's path and those before it) and its chip and the
    /// pale chips of the period.
    fn factors(&self, d: &GritDrawing, thin: &[[f64; 3]]) -> Factors {
        let bottom = d.chip.grit.bottom_m;
        let range_m = thin
            .iter()
            .flat_map(|n| {
                let befores = d.before.iter().map(|p| p.height_m(n[0]));
                [n[1], n[2]].into_iter().chain(befores)
            })
            .filter(|z| z.is_finite())
            .fold((bottom, bottom), |(lo, hi), z| (lo.min(z), hi.max(z)));
        let thickest_m = self
            .cycle
            .iter()
            .flat_map(|(_, o)| o.iter().map(|p| p[1]))
            .fold(d.chip.max_thickness_m, f64::max);
        // The middle of the shown nodes and the period's chips (lengths from their
        // grit's lowest point) at the bounds' middle, 0.5·l.
        let along_m = d.chip.grit.along_m;
        let (first_m, last_m) = thin
            .iter()
            .map(|n| n[0] - along_m)
            .chain(self.cycle.iter().flat_map(|(_, o)| o.iter().map(|p| p[0])))
            .fold((f64::MAX, f64::MIN), |(lo, hi), s| (lo.min(s), hi.max(s)));
        let middle_mm = if first_m <= last_m {
            (0.5 * (first_m + last_m) * 1e3) as f32
        } else {
            0.0
        };
        let lowest_x_mm = 0.5 * self.scale.length_mm as f32 - middle_mm;
        Factors::fitting(&self.scale, range_m, thickest_m, lowest_x_mm)
    }

    /// Lengths in mm along the workpiece with the shown nodes centred, heights up
    /// from the middle of their room (the 2D view's y runs down).
    fn xy(&self, d: &GritDrawing) -> (impl Fn(f64) -> f32, impl Fn(f64) -> f32) {
        let g = d.chip.grit;
        let Factors {
            heights,
            centre_m,
            lowest_x_mm,
            ..
        } = self.drawn;
        let centre = HEIGHTS_CENTRE_L * self.scale.length_mm as f32;
        (
            move |s: f64| lowest_x_mm + ((s - g.along_m) * 1e3) as f32,
            move |z: f64| centre - ((z - centre_m) * 1e3 * heights) as f32,
        )
    }

    /// The nodes drawn: the chip with a quarter of its length either side (the lowest
    /// point's surroundings where there is none), at most [`LINE_POINTS`] of them.
    fn shown_nodes(&self, d: &GritDrawing) -> Vec<[f64; 3]> {
        let chip = &d.chip;
        let g = chip.grit;
        // The chip with a quarter of its length either side, or the lowest point's
        // surroundings where there is none.
        let (lo, hi) = if chip.exists() {
            let margin = 0.25 * (chip.exit_m - chip.entry_m);
            (chip.entry_m - margin, chip.exit_m + margin)
        } else {
            {
                let half_m = 0.5e-3 * self.scale.length_mm;
                (g.along_m - half_m, g.along_m + half_m)
            }
        };
        let shown: Vec<&[f64; 3]> = chip
            .nodes
            .iter()
            .filter(|n| n[0] >= lo && n[0] <= hi)
            .collect();
        let step = shown.len().div_ceil(LINE_POINTS).max(1);
        shown
            .iter()
            .copied()
            .step_by(step)
            .chain(shown.last().copied())
            .copied()
            .collect()
    }

    /// The material before the grit, the grits before it (faint) and its path.
    fn draw_paths(
        &self,
        rec: &RecordingStream,
        d: &GritDrawing,
        thin: &[[f64; 3]],
    ) -> Result<(), RecordingStreamError> {
        let root = root(self.mode);
        let (x, y) = self.xy(d);
        // Past a reciprocating table's ends there is no material to draw.
        let material: Vec<[f32; 2]> = thin
            .iter()
            .filter(|n| n[1].is_finite())
            .map(|n| [x(n[0]), y(n[1])])
            .collect();
        let path: Vec<[f32; 2]> = thin.iter().map(|n| [x(n[0]), y(n[2])]).collect();
        let befores: Vec<Vec<[f32; 2]>> = d
            .before
            .iter()
            .map(|p| {
                thin.iter()
                    .map(|n| [x(n[0]), y(p.height_m(n[0]))])
                    .collect()
            })
            .collect();
        let mode_color = color(self.mode);
        rec.log(
            format!("{root}/material"),
            &LineStrips2D::new([material])
                .with_colors([[225, 225, 225]])
                .with_radii([0.004]),
        )?;
        rec.log(
            format!("{root}/grits_before"),
            &LineStrips2D::new(befores)
                .with_colors([[mode_color[0], mode_color[1], mode_color[2], 120]])
                .with_radii([0.0025]),
        )?;
        rec.log(
            format!("{root}/path"),
            &LineStrips2D::new([path])
                .with_colors([mode_color])
                .with_radii([0.005]),
        )
    }

    /// The chip along the path, its thickness at each node hatched, the pale chips of
    /// the last period and the figures in words.
    fn draw_chip(
        &self,
        rec: &RecordingStream,
        d: &GritDrawing,
        thin: &[[f64; 3]],
    ) -> Result<(), RecordingStreamError> {
        let root = root(self.mode);
        let (chip, g) = (&d.chip, d.chip.grit);
        let (x, _) = self.xy(d);
        let mode_color = color(self.mode);
        let base = self.scale.base_mm();
        let h = |n: &[f64; 3]| (n[1] - n[2]).max(0.0);
        let yc = |h: f64| base - (h * 1e3 * self.drawn.chip_thickness) as f32;
        let outline: Vec<[f32; 2]> = thin.iter().map(|n| [x(n[0]), yc(h(n))]).collect();
        let hatch: Vec<Vec<[f32; 2]>> = thin
            .iter()
            .step_by(2)
            .filter(|n| h(n) > 0.0)
            .map(|n| vec![[x(n[0]), base], [x(n[0]), yc(h(n))]])
            .collect();
        let angle = d.profile_angle_deg;
        let chip_line = match angle {
            Some(a) => format!(
                "chip: {:.3} mm long, {:.4} µm thick at most, {:.4} µm on average\nprofile line (green) at {a:.3}° to n, the yellow arrow ({:.0} Hz mode)\nthe drawing's angles are not true",
                chip.contact_length_m * 1e3,
                chip.max_thickness_m * 1e6,
                chip.mean_thickness_m * 1e6,
                d.n_hz
            ),
            None => "no chip: this grit finds no material".to_string(),
        };
        let label = format!(
            "{}, {:.2} m/min: grit path (bold), {GRITS_BEFORE} before (faint), work (white)\n{chip_line}\npale: the chips over the last {:.1} ms\nheights ×{}, chip thickness ×{}",
            self.mode.name(),
            g.speed_along_m_per_s * 60.0,
            d.period_s * 1e3,
            crate::session::shown_factor(self.drawn.heights),
            crate::session::shown_factor(self.drawn.chip_thickness),
        );
        rec.log(
            format!("{root}/chip/outline"),
            &LineStrips2D::new([outline.clone()])
                .with_colors([mode_color])
                .with_radii([0.004]),
        )?;
        // The figures over the drawing, where the view's bounds keep them in sight.
        let l = self.scale.length_mm as f32;
        rec.log(
            format!("{root}/figures"),
            &Points2D::new([[0.5 * l, -1.3 * l]])
                .with_radii([0.0])
                .with_colors([mode_color])
                .with_labels([label]),
        )?;
        rec.log(
            format!("{root}/chip/hatch"),
            &LineStrips2D::new(hatch)
                .with_colors([[mode_color[0], mode_color[1], mode_color[2], 150]])
                .with_radii([0.0015]),
        )?;
        rec.log(
            format!("{root}/chip/over_the_cycle"),
            &LineStrips2D::new(self.cycle.iter().map(|(_, o)| self.profile(o)))
                .with_colors([[235, 205, 130, 110]])
                .with_radii([0.0015]),
        )
    }

    /// The chip's profile line and n, where there is a chip.
    fn draw_profile_line(
        &self,
        rec: &RecordingStream,
        d: &GritDrawing,
    ) -> Result<(), RecordingStreamError> {
        let root = root(self.mode);
        let (chip, g) = (&d.chip, d.chip.grit);
        let (x, y) = self.xy(d);
        match d.profile_angle_deg {
            Some(_) => {
                let (a, b) = (chip.entry_m, chip.exit_m);
                rec.log(
                    format!("{root}/profile_line"),
                    &LineStrips2D::new([[[x(a), y(g.height_m(a))], [x(b), y(g.height_m(b))]]])
                        .with_colors([[120, 220, 120]])
                        .with_radii([0.0012]),
                )?;
                let length = 0.2 * self.scale.length_mm as f32;
                rec.log(
                    format!("{root}/n"),
                    &Arrows2D::from_vectors([[
                        -(d.n[0] as f32) * length,
                        -(d.n[1] as f32) * length,
                    ]])
                    .with_origins([[x(b), y(g.height_m(b))]])
                    .with_colors([[255, 210, 60]])
                    .with_radii([0.003]),
                )?;
            }
            None => {
                rec.log(format!("{root}/profile_line"), &rerun::Clear::flat())?;
                rec.log(format!("{root}/n"), &rerun::Clear::flat())?;
            }
        }
        Ok(())
    }
}

/// Names and colours of the chip's plotted series, logged once.
pub fn log_styles(rec: &RecordingStream) -> Result<(), RecordingStreamError> {
    for mode in [Mode::Conventional, Mode::Vibratory] {
        for (name, legend) in SERIES {
            rec.log_static(
                super::plots::path(name, mode),
                &SeriesLines::new()
                    .with_names([format!("{} – {legend}", mode.name())])
                    .with_colors([color(mode)])
                    .with_widths([1.5]),
            )?;
        }
    }
    Ok(())
}
