//! The "one grit" view (the paper's Fig. 5 from the run, docs/model.md §11): for each
//! run, the contact in the plane of the wheel with one grit's path, the paths of the
//! grits before it and the material they left, and under it that grit's chip drawn
//! along its path; and the plots of the chip's thickness, length and angle.

use std::collections::VecDeque;

use rerun::{Arrows2D, LineStrips2D, Points2D, RecordingStream, RecordingStreamError, Scalars};
use rerun::{SeriesLines, TimeColumn};

use super::style::color;
use crate::analysis::kinematics::{Chip, Grits, main_mode};
use crate::scene::{Mode, Scene};
use crate::sim::Sample;

/// How often a chip is plotted: 7 times per period of the paper's exciter (the
/// recording's budget).
const CHIP_EVERY_S: f64 = 1e-3;
/// How often the drawing is sent (it is a few kB each time, and the recording's
/// budget is 10 MB for the 1 s compare run).
const DRAWING_EVERY_S: f64 = 0.05;
/// Points of a line in the drawing, at most.
const LINE_POINTS: usize = 40;
/// Points of an earlier chip's outline.
const OUTLINE_POINTS: usize = 16;
/// An earlier chip's outline reaches this far past its ends (m), to its base line.
const NODE_MARGIN_M: f64 = 4e-6;
/// The grits drawn before the current one.
const GRITS_BEFORE: usize = 3;

/// The plotted figures of a chip: entity name and legend.
pub const SERIES: [(&str, &str); 3] = [
    ("chip_h_max", "one grit's largest chip thickness (µm)"),
    ("chip_length", "one grit's contact length (mm)"),
    ("chip_angle", "chip's profile line against n (°)"),
];

/// How the drawing is scaled, from the scene: for the depth its first pass cuts
/// (`kinematics::first_pass_depth_m`), the textbook's contact length l and chip h,
/// the depth drawn about l high and the chip 0.35·l (factors rounded down to 1,
/// 2 or 5 times a power of ten).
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
    pub fn for_scene(scene: &Scene, modes: &[Mode]) -> Self {
        let depth_m = modes
            .iter()
            .map(|&m| crate::analysis::kinematics::first_pass_depth_m(scene, m))
            .fold(0.0, f64::max)
            .max(1e-9);
        let d_s = scene.wheel.diameter_mm * 1e-3;
        let v_w = scene.process.feed_m_per_min / 60.0;
        let tb = crate::analysis::kinematics::Textbook::new(
            depth_m,
            d_s,
            scene.wheel.grit_spacing_mm * 1e-3,
            v_w,
            scene.wheel.speed_m_per_s.max(1e-9),
        );
        let l = tb.contact_length_mm;
        Self {
            heights: round_down_125(l / (depth_m * 1e3)),
            chip_thickness: round_down_125(0.35 * l / (tb.max_chip_thickness_um * 1e-3)),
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
        ([-0.3 * l, 1.3 * l], [-1.45 * l, 0.7 * l])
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

/// One run's grits, their plotted chips and their drawing.
pub struct GritLog {
    mode: Mode,
    scale: GritScale,
    grits: Grits,
    /// The main mode's direction n and frequency.
    n: [f64; 2],
    n_hz: f64,
    next_chip_s: f64,
    next_drawing_s: f64,
    times: Vec<f64>,
    thickness_um: Vec<f64>,
    length_mm: Vec<f64>,
    angle_times: Vec<f64>,
    angle_deg: Vec<f64>,
    /// The plotted chips' outlines over the last exciter period (or as long without
    /// one), each in its own grit's frame (mm), with their times.
    cycle: VecDeque<(f64, Vec<[f32; 2]>, f64)>,
    cycle_s: f64,
}

impl GritLog {
    /// None where the grit kinematics do not apply (a reciprocating table).
    pub fn new(scene: &Scene, mode: Mode, scale: GritScale) -> Option<Self> {
        let grits = Grits::new(scene).ok()?;
        let (n_hz, n) = main_mode(scene, mode);
        Some(Self {
            mode,
            scale,
            grits,
            n,
            n_hz,
            next_chip_s: f64::NEG_INFINITY,
            next_drawing_s: f64::NEG_INFINITY,
            times: Vec::new(),
            thickness_um: Vec::new(),
            length_mm: Vec::new(),
            angle_times: Vec::new(),
            angle_deg: Vec::new(),
            cycle: VecDeque::new(),
            cycle_s: 1.0 / scene.exciter.frequency_hz.max(1.0),
        })
    }

    /// Takes the next sample (the recording's time in `s.t_s`).
    pub fn sample(
        &mut self,
        rec: &RecordingStream,
        s: &Sample,
    ) -> Result<(), RecordingStreamError> {
        self.grits.push(s);
        let Some(grit) = self.grits.latest().copied() else {
            return Ok(());
        };
        let draw = s.t_s >= self.next_drawing_s;
        if s.t_s < self.next_chip_s && !draw {
            return Ok(());
        }
        let chip = self.grits.chip(&grit);
        if s.t_s >= self.next_chip_s {
            self.next_chip_s = s.t_s + CHIP_EVERY_S;
            self.times.push(s.t_s);
            self.thickness_um.push(chip.max_thickness_m * 1e6);
            self.length_mm.push(chip.contact_length_m * 1e3);
            if let Some(a) = chip.profile_angle_deg(self.n) {
                self.angle_times.push(s.t_s);
                self.angle_deg.push(a);
            }
            let outline = self.outline(&chip, OUTLINE_POINTS);
            self.cycle
                .push_back((s.t_s, outline, chip.max_thickness_m * 1e6));
            while self
                .cycle
                .front()
                .is_some_and(|(t, _, _)| *t < s.t_s - self.cycle_s)
            {
                self.cycle.pop_front();
            }
        }
        if draw {
            self.next_drawing_s = s.t_s + DRAWING_EVERY_S;
            rec.set_duration_secs("sim_time", s.t_s);
            self.draw(rec, &chip)?;
        }
        Ok(())
    }

    /// The plotted chips over the last exciter period: the largest thickness (µm)
    /// and the share without a chip (%).
    pub fn cycle_figures(&self) -> Option<(f64, f64)> {
        if self.cycle.is_empty() {
            return None;
        }
        let max = self.cycle.iter().map(|c| c.2).fold(0.0, f64::max);
        let without = self.cycle.iter().filter(|c| c.2 <= 0.0).count();
        Some((max, 100.0 * without as f64 / self.cycle.len() as f64))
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
                let time = TimeColumn::new_duration_secs("sim_time", times.iter().copied());
                let column = Scalars::new(std::mem::take(values)).columns_of_unit_batches()?;
                rec.send_columns(super::plots::path(name, mode), [time], column)?;
            }
        }
        if !self.angle_times.is_empty() {
            let time =
                TimeColumn::new_duration_secs("sim_time", std::mem::take(&mut self.angle_times));
            let column =
                Scalars::new(std::mem::take(&mut self.angle_deg)).columns_of_unit_batches()?;
            rec.send_columns(super::plots::path(SERIES[2].0, mode), [time], column)?;
        }
        Ok(())
    }

    /// A chip's thickness along its path as drawn: lengths from its grit's lowest
    /// point, thickness up from the base line (mm, the view's y down).
    fn outline(&self, chip: &Chip, points: usize) -> Vec<[f32; 2]> {
        let g = &chip.grit;
        let inside: Vec<&[f64; 3]> = chip
            .nodes
            .iter()
            .filter(|n| {
                chip.exists()
                    && n[0] >= chip.entry_m - NODE_MARGIN_M
                    && n[0] <= chip.exit_m + NODE_MARGIN_M
            })
            .collect();
        let step = inside.len().div_ceil(points).max(1);
        let base = self.scale.base_mm();
        inside
            .iter()
            .step_by(step)
            .chain(inside.last())
            .map(|n| {
                [
                    ((n[0] - g.along_m) * 1e3) as f32,
                    base - ((n[1] - n[2]).max(0.0) * 1e3 * self.scale.chip_thickness) as f32,
                ]
            })
            .collect()
    }

    fn draw(&mut self, rec: &RecordingStream, chip: &Chip) -> Result<(), RecordingStreamError> {
        let root = root(self.mode);
        let g = chip.grit;
        // Lengths in mm from the grit's lowest point; heights up (the 2D view's y
        // runs down).
        let x = |s: f64| ((s - g.along_m) * 1e3) as f32;
        let y = |z: f64| (-(z - g.bottom_m) * 1e3 * self.scale.heights) as f32;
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
        let thin: Vec<&[f64; 3]> = shown
            .iter()
            .copied()
            .step_by(step)
            .chain(shown.last().copied())
            .collect();
        let material: Vec<[f32; 2]> = thin.iter().map(|n| [x(n[0]), y(n[1])]).collect();
        let path: Vec<[f32; 2]> = thin.iter().map(|n| [x(n[0]), y(n[2])]).collect();
        let befores: Vec<Vec<[f32; 2]>> = self
            .grits
            .last_paths(GRITS_BEFORE + 1)
            .filter(|p| p.t_s < g.t_s)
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
                .with_colors([[mode_color[0], mode_color[1], mode_color[2], 60]])
                .with_radii([0.001]),
        )?;
        rec.log(
            format!("{root}/path"),
            &LineStrips2D::new([path])
                .with_colors([mode_color])
                .with_radii([0.005]),
        )?;
        // The chip along the path: its thickness at each node, hatched.
        let base = self.scale.base_mm();
        let h = |n: &[f64; 3]| (n[1] - n[2]).max(0.0);
        let yc = |h: f64| base - (h * 1e3 * self.scale.chip_thickness) as f32;
        let outline: Vec<[f32; 2]> = thin.iter().map(|n| [x(n[0]), yc(h(n))]).collect();
        let hatch: Vec<Vec<[f32; 2]>> = thin
            .iter()
            .step_by(2)
            .filter(|n| h(n) > 0.0)
            .map(|n| vec![[x(n[0]), base], [x(n[0]), yc(h(n))]])
            .collect();
        let angle = chip.profile_angle_deg(self.n);
        let chip_line = match angle {
            Some(a) => format!(
                "chip: {:.3} mm long, {:.4} µm thick at most, {:.4} µm on average\nprofile line (green) at {a:.3}° to n (the drawing's angles are not true)",
                chip.contact_length_m * 1e3,
                chip.max_thickness_m * 1e6,
                chip.mean_thickness_m * 1e6
            ),
            None => "no chip: this grit finds no material".to_string(),
        };
        let label = format!(
            "{}, {:.2} m/min: grit path (bold), {GRITS_BEFORE} before (faint), work (white)\n{chip_line}\npale: the chips over the last {:.1} ms",
            self.mode.name(),
            g.speed_along_m_per_s * 60.0,
            self.cycle_s * 1e3,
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
            &LineStrips2D::new(
                self.cycle
                    .iter()
                    .filter(|c| c.2 > 0.0)
                    .map(|(_, o, _)| o.clone()),
            )
            .with_colors([[235, 205, 130, 110]])
            .with_radii([0.0015]),
        )?;
        // The profile line and n, where there is a chip.
        match angle {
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
                        -(self.n[0] as f32) * length,
                        -(self.n[1] as f32) * length,
                    ]])
                    .with_origins([[x(b), y(g.height_m(b))]])
                    .with_colors([[255, 210, 60]])
                    .with_radii([0.003])
                    .with_labels([format!("n ({:.0} Hz mode)", self.n_hz)]),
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
