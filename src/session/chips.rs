//! One run's grits, followed on the simulation's side (docs/model.md §11): every
//! grit's chip goes into the figures of its pass and of the last exciter periods,
//! with the same code as `vibrogrind kinematics`, and what the "one grit" view draws
//! is sent as it is due. The viewer computes no chip of its own.

use std::collections::VecDeque;

use crate::analysis::kinematics::{Chip, ChipRow, ChipStats, GritPath, Grits, main_mode};
use crate::scene::{Mode, Scene};
use crate::sim::Sample;

/// How often one grit's chip is sent for the plots: 7 times per period of the paper's
/// exciter (the recording's budget).
pub const CHIP_EVERY_S: f64 = 1e-3;
/// How often the drawing is sent (a few kB each time, and the recording's budget is
/// 10 MB for the 1 s compare run).
pub const DRAWING_EVERY_S: f64 = 0.05;
/// Points of a chip's thickness profile in a [`ChipFrame`].
const OUTLINE_POINTS: usize = 16;
/// A thickness profile reaches this far past the chip's ends (m), to its base line.
const OUTLINE_MARGIN_M: f64 = 4e-6;
/// The grits drawn before the current one.
pub const GRITS_BEFORE: usize = 3;

/// One grit's chip, as the plots of the "one grit" view take it.
#[derive(Debug, Clone, PartialEq)]
pub struct ChipFrame {
    /// The time of the sample it was taken at (s).
    pub t_s: f64,
    pub contact_length_m: f64,
    pub max_thickness_m: f64,
    /// Against the main mode's direction n; none where the grit found no material.
    pub profile_angle_deg: Option<f64>,
    /// Its thickness along its path: `[s − the lowest point, thickness]` (m), from a
    /// little before its entry to a little past its exit; empty without a chip.
    pub outline_m: Vec<[f64; 2]>,
}

/// What the "one grit" view draws at one time: the latest grit's chip with its nodes
/// (position, the material before it, its path), the grits before it, and the main
/// mode's direction n.
#[derive(Debug, Clone, PartialEq)]
pub struct GritDrawing {
    pub chip: Chip,
    /// The paths of the grits just before it, oldest first.
    pub before: Vec<GritPath>,
    pub profile_angle_deg: Option<f64>,
    pub n: [f64; 2],
    pub n_hz: f64,
    /// The exciter's period (or as long without one): the pale chips cover it.
    pub period_s: f64,
}

/// The size the "one grit" view is drawn for: the textbook's contact length and
/// chip at the depth the first pass cuts once the machine has deflected
/// (`kinematics::first_pass_depth_m`), the deepest of the runs shown.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChipScale {
    pub depth_m: f64,
    pub contact_length_m: f64,
    pub max_chip_thickness_m: f64,
}

impl ChipScale {
    pub fn new(scene: &Scene, modes: &[Mode]) -> Self {
        use crate::analysis::kinematics::{Textbook, first_pass_depth_m};
        let depth_m = modes
            .iter()
            .map(|&m| first_pass_depth_m(scene, m))
            .fold(0.0, f64::max)
            .max(1e-9);
        let tb = Textbook::new(
            depth_m,
            scene.wheel.diameter_mm * 1e-3,
            scene.wheel.grit_spacing_mm * 1e-3,
            scene.process.feed_m_per_min / 60.0,
            scene.wheel.speed_m_per_s.max(1e-9),
        );
        Self {
            depth_m,
            contact_length_m: tb.contact_length_mm * 1e-3,
            max_chip_thickness_m: tb.max_chip_thickness_um * 1e-6,
        }
    }
}

/// The exciter's period of `scene` (or a second's, without an exciter frequency).
pub fn period_s(scene: &Scene) -> f64 {
    1.0 / scene.exciter.frequency_hz.max(1.0)
}

/// What the session sends of a run's grits at a sample.
#[derive(Debug, Default)]
pub struct Due {
    pub chip: Option<ChipFrame>,
    pub drawing: Option<GritDrawing>,
}

/// One run's grits and their chips.
#[derive(Debug)]
pub struct ChipTracker {
    grits: Grits,
    /// The main mode's direction n and frequency on the machine in force.
    n: [f64; 2],
    n_hz: f64,
    period_s: f64,
    /// Every grit's figures over the last two exciter periods (a caption's window
    /// ends at its time, which the run has just passed).
    rows: VecDeque<ChipRow>,
    pass: ChipStats,
    next_chip_s: f64,
    next_drawing_s: f64,
}

impl ChipTracker {
    pub fn new(scene: &Scene, machine: Mode) -> Self {
        let grits = Grits::new(scene);
        let (n_hz, n) = main_mode(scene, machine);
        Self {
            grits,
            n,
            n_hz,
            period_s: period_s(scene),
            rows: VecDeque::new(),
            pass: ChipStats::default(),
            next_chip_s: f64::NEG_INFINITY,
            next_drawing_s: f64::NEG_INFINITY,
        }
    }

    /// The parameters in force changed: the main mode and the exciter's period
    /// follow the machine.
    pub fn follow(&mut self, scene: &Scene, machine: Mode) {
        (self.n_hz, self.n) = main_mode(scene, machine);
        self.period_s = period_s(scene);
    }

    /// Takes the next sample: every grit that passed since the last one has its chip
    /// added to the pass and the period; returns what is due to be sent.
    pub fn sample(&mut self, s: &Sample) -> Due {
        self.grits.push(s);
        let added: Vec<GritPath> = self.grits.added().copied().collect();
        for grit in &added {
            let row = ChipRow::of(&self.grits.chip_figures(grit), self.n);
            self.pass.add(&row);
            self.rows.push_back(row);
        }
        let keep_from_s = s.t_s - 2.0 * self.period_s;
        while self.rows.front().is_some_and(|r| r.t_s < keep_from_s) {
            self.rows.pop_front();
        }
        let mut due = Due::default();
        let Some(grit) = self.grits.latest().copied() else {
            return due;
        };
        let (chip_due, drawing_due) = (s.t_s >= self.next_chip_s, s.t_s >= self.next_drawing_s);
        if !(chip_due || drawing_due) {
            return due;
        }
        let chip = self.grits.chip(&grit);
        let angle = chip.profile_angle_deg(self.n);
        if chip_due {
            self.next_chip_s = s.t_s + CHIP_EVERY_S;
            due.chip = Some(ChipFrame {
                t_s: s.t_s,
                contact_length_m: chip.contact_length_m,
                max_thickness_m: chip.max_thickness_m,
                profile_angle_deg: angle,
                outline_m: outline(&chip),
            });
        }
        if drawing_due {
            self.next_drawing_s = s.t_s + DRAWING_EVERY_S;
            let before = self
                .grits
                .last_paths(GRITS_BEFORE + 1)
                .filter(|p| p.t_s < grit.t_s)
                .copied()
                .collect();
            due.drawing = Some(GritDrawing {
                chip,
                before,
                profile_angle_deg: angle,
                n: self.n,
                n_hz: self.n_hz,
                period_s: self.period_s,
            });
        }
        due
    }

    /// The figures of the pass just finished (the next pass starts empty).
    pub fn take_pass(&mut self) -> ChipStats {
        std::mem::take(&mut self.pass)
    }

    /// The figures of the grits that passed from `from_s` to `to_s`.
    pub fn window(&self, from_s: f64, to_s: f64) -> ChipStats {
        let mut stats = ChipStats::default();
        for row in self
            .rows
            .iter()
            .filter(|r| r.t_s >= from_s && r.t_s <= to_s)
        {
            stats.add(row);
        }
        stats
    }

    /// The exciter's period now.
    pub fn period_s(&self) -> f64 {
        self.period_s
    }
}

/// A chip's thickness along its path at [`OUTLINE_POINTS`] of its nodes.
fn outline(chip: &Chip) -> Vec<[f64; 2]> {
    if !chip.exists() {
        return Vec::new();
    }
    let along = chip.grit.along_m;
    let inside: Vec<&[f64; 3]> = chip
        .nodes
        .iter()
        .filter(|n| {
            n[0] >= chip.entry_m - OUTLINE_MARGIN_M && n[0] <= chip.exit_m + OUTLINE_MARGIN_M
        })
        .collect();
    let step = inside.len().div_ceil(OUTLINE_POINTS).max(1);
    inside
        .iter()
        .step_by(step)
        .chain(inside.last())
        .map(|n| [n[0] - along, (n[1] - n[2]).max(0.0)])
        .collect()
}
