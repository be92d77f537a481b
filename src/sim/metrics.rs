//! Per-pass and whole-run figures of merit, accumulated sample by sample with the
//! trapezoidal rule, so that memory does not grow with the run.

use serde::{Deserialize, Serialize};

use super::Sample;
use super::spectrum::{Peak, Record, Spectra};
use crate::scene::{Mode, Scene};
use crate::solver::Stats;

/// The dynamic relief β: the mean normal force of the vibratory run over that of the
/// conventional one (the paper's measure of what vibration saves). `None` when the
/// conventional run has no force to compare with.
pub fn dynamic_relief(vibratory_mean_fn_n: f64, conventional_mean_fn_n: f64) -> Option<f64> {
    (conventional_mean_fn_n > 0.0).then(|| vibratory_mean_fn_n / conventional_mean_fn_n)
}

/// Figures of one pass over the workpiece.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct PassMetrics {
    pub pass: u32,
    /// When the pass's first and last samples were taken.
    pub start_s: f64,
    pub end_s: f64,
    /// Time over the work (all of it for continuous passes).
    pub duration_s: f64,
    pub set_depth_um: f64,
    /// RMS about the pass mean of the wheel–workpiece relative displacement in z.
    pub rms_z_rel_um: f64,
    pub p2p_z_rel_um: f64,
    pub mean_fn_n: f64,
    pub mean_ft_n: f64,
    /// Depth actually removed in the pass: ∫a·v_w dt / workpiece length.
    pub actual_depth_um: f64,
    /// The time mean of the depth of cut a(t) over the pass: the operating depth the
    /// stability analysis of the pass is taken at (`stability`'s `passes`).
    pub mean_depth_um: f64,
    pub material_removed_mm3: f64,
    /// The frequency of the largest line of the relative z motion's spectrum above
    /// 5 Hz over the pass (Hann window, interpolated peak; `sim::spectrum`), and that
    /// line's amplitude. `None` for a pass too short to analyse.
    pub dominant_frequency_hz: Option<f64>,
    pub dominant_amplitude_um: Option<f64>,
    /// How often the wheel lost contact with the workpiece in the pass, and the share
    /// of the pass it spent out of contact.
    pub contact_losses: u32,
    pub out_of_contact_share: f64,
}

/// Figures of a whole run.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct RunMetrics {
    pub mode: Mode,
    pub passes: Vec<PassMetrics>,
    pub mean_fn_n: f64,
    pub mean_ft_n: f64,
    pub set_depth_um: f64,
    pub actual_depth_um: f64,
    pub material_removed_mm3: f64,
    /// Archard-type wear volume of the wheel, k_w·v_s·∫F_n dt.
    pub wheel_wear_mm3: f64,
    /// Material removed / wheel wear; `None` when the wheel did not wear.
    pub g_ratio: Option<f64>,
    pub sim_time_s: f64,
    pub steps: u64,
    pub rejected_steps: u64,
    pub rhs_evaluations: u64,
    /// Breaking points stepped onto, and those dropped as too weak or too many.
    pub breaking_points: u64,
    pub dropped_breaking_points: u64,
    /// Events located and stepped onto: losses and regains of contact, and the kinks
    /// a reciprocating table's ends and the contact filter's window add.
    pub contact_events: u64,
    pub wall_s: f64,
}

impl RunMetrics {
    /// RMS of the relative z motion in the last complete pass (NaN without one).
    pub fn final_rms_z_um(&self) -> f64 {
        self.final_pass().map_or(f64::NAN, |p| p.rms_z_rel_um)
    }

    /// The last complete pass (as long as the longest).
    pub fn final_pass(&self) -> Option<&PassMetrics> {
        let full = self.passes.iter().map(|p| p.duration_s).fold(0.0, f64::max);
        self.passes
            .iter()
            .rev()
            .find(|p| p.duration_s >= 0.99 * full)
    }

    /// β of this (vibratory) run against a conventional one ([`dynamic_relief`]);
    /// NaN when the conventional run has no force.
    pub fn beta_against(&self, conventional: &RunMetrics) -> f64 {
        dynamic_relief(self.mean_fn_n, conventional.mean_fn_n).unwrap_or(f64::NAN)
    }
}

#[derive(Debug, Clone)]
struct Accumulator {
    pass: u32,
    start_s: f64,
    end_s: f64,
    duration_s: f64,
    set_depth_time_m_s: f64,
    z: f64,
    z2: f64,
    z_min: f64,
    z_max: f64,
    f_n: f64,
    f_t: f64,
    depth_time_m_s: f64,
    removed_m2: f64,
    out_of_contact_s: f64,
    contact_losses: u32,
    /// The pass's relative z motion and normal force on an even grid, for its
    /// spectrum; dropped when the pass is complete, keeping the spectrum's peak.
    record: Option<Record>,
    dominant: Option<Peak>,
}

impl Accumulator {
    fn new(pass: u32) -> Self {
        Self {
            pass,
            start_s: f64::NAN,
            end_s: f64::NAN,
            duration_s: 0.0,
            set_depth_time_m_s: 0.0,
            z: 0.0,
            z2: 0.0,
            z_min: f64::INFINITY,
            z_max: f64::NEG_INFINITY,
            f_n: 0.0,
            f_t: 0.0,
            depth_time_m_s: 0.0,
            removed_m2: 0.0,
            out_of_contact_s: 0.0,
            contact_losses: 0,
            record: Some(Record::new(super::spectrum::MAX_RECORD)),
            dominant: None,
        }
    }

    /// Ends the pass: its record gives way to its spectra, whose dominant line it
    /// keeps.
    fn complete(&mut self) -> Option<Spectra> {
        let spectra = self.record.take()?.spectra();
        self.dominant = spectra.as_ref().and_then(Spectra::dominant);
        spectra
    }

    /// Adds the interval from `a` to `b`, of which the fraction `over_work` has a
    /// reciprocating table's wheel over the workpiece: only the material removed
    /// counts for the rest.
    fn add(&mut self, a: &Sample, b: &Sample, over_work: f64) {
        if self.start_s.is_nan() {
            self.start_s = a.t_s;
        }
        self.end_s = b.t_s;
        let dt = b.t_s - a.t_s;
        // The cut's run-out past an end still removes material.
        self.removed_m2 +=
            0.5 * (a.depth_m * a.v_w_m_per_s.abs() + b.depth_m * b.v_w_m_per_s.abs()) * dt;
        if over_work == 0.0 {
            return;
        }
        let dt = dt * over_work;
        let mid = |f: fn(&Sample) -> f64| 0.5 * (f(a) + f(b)) * dt;
        self.duration_s += dt;
        self.set_depth_time_m_s += mid(|s| s.set_depth_m);
        self.z += mid(|s| s.z_rel_m);
        self.z2 += mid(|s| s.z_rel_m * s.z_rel_m);
        // The interval's start counts unless it is the other side of a pass start
        // (no time between them), which belongs to the pass before.
        for z in [a.z_rel_m, b.z_rel_m]
            .into_iter()
            .skip(usize::from(dt == 0.0))
        {
            self.z_min = self.z_min.min(z);
            self.z_max = self.z_max.max(z);
        }
        self.f_n += mid(|s| s.f_n_n);
        self.f_t += mid(|s| s.f_t_n);
        self.depth_time_m_s += mid(|s| s.depth_m);
        let off = |s: &Sample| if s.f_n_n > 0.0 { 0.0 } else { 1.0 };
        self.out_of_contact_s += 0.5 * (off(a) + off(b)) * dt;
        if a.f_n_n > 0.0 && b.f_n_n <= 0.0 {
            self.contact_losses += 1;
        }
        if let Some(record) = &mut self.record {
            let signals = |s: &Sample| [s.z_rel_m * 1e6, s.f_n_n];
            if !record.is_started() {
                record.push(a.t_s, signals(a));
            }
            record.push(b.t_s, signals(b));
        }
    }
}

/// The fraction of the way from `a` to `b` that lies within `[0, length]`, the
/// wheel's nominal place moving linearly between samples; so that where an interval
/// is cut by a workpiece's end does not depend on where the steps fall.
fn fraction_within(a: f64, b: f64, length: f64) -> f64 {
    let (lo, hi) = (a.min(b), a.max(b));
    if hi == lo {
        return if (0.0..=length).contains(&lo) {
            1.0
        } else {
            0.0
        };
    }
    ((hi.min(length) - lo.max(0.0)) / (hi - lo)).clamp(0.0, 1.0)
}

/// Accumulates [`RunMetrics`] from the samples of one run.
#[derive(Debug, Clone)]
pub struct Metrics {
    mode: Mode,
    width_m: f64,
    length_m: f64,
    /// A reciprocating table: figures other than the material removed count only
    /// while the wheel is over the workpiece.
    reciprocating: bool,
    wear_m3_per_n_m: f64,
    wheel_speed_m_per_s: f64,
    last: Option<Sample>,
    current: Option<Accumulator>,
    done: Vec<Accumulator>,
    completed: Option<(PassMetrics, Spectra)>,
}

impl Metrics {
    pub fn new(scene: &Scene, mode: Mode) -> Self {
        Self {
            mode,
            width_m: scene.wheel.width_mm * 1e-3,
            length_m: scene.process.workpiece_length_mm * 1e-3,
            reciprocating: scene.process.passes == crate::scene::PassPattern::Reciprocating,
            wear_m3_per_n_m: scene.wheel.wear_coefficient_mm3_per_n_m * 1e-9,
            wheel_speed_m_per_s: scene.wheel.speed_m_per_s,
            last: None,
            current: None,
            done: Vec::new(),
            completed: None,
        }
    }

    /// Adds the next sample. Each interval between samples belongs to the pass of its
    /// later sample; a pass start, sampled on both sides, adds an empty interval.
    pub fn add(&mut self, s: &Sample) {
        if self.current.as_ref().is_none_or(|c| c.pass != s.pass) {
            if let Some(mut done) = self.current.take() {
                let spectra = done.complete();
                self.completed = self.pass_metrics(&done).zip(spectra);
                self.done.push(done);
            }
            self.current = Some(Accumulator::new(s.pass));
        }
        if let (Some(last), Some(c)) = (self.last, self.current.as_mut()) {
            let over_work = if self.reciprocating {
                fraction_within(last.along_m, s.along_m, self.length_m)
            } else {
                1.0
            };
            c.add(&last, s, over_work);
        }
        self.last = Some(*s);
    }

    /// The figures and spectra of the pass completed by the last sample added (once:
    /// the next call gives `None`), for a consumer that follows the run pass by pass.
    pub fn take_completed(&mut self) -> Option<(PassMetrics, Spectra)> {
        self.completed.take()
    }

    /// Ends the current pass where the run ends (or is stopped), so that
    /// [`Metrics::take_completed`] gives it too.
    pub fn complete_current(&mut self) {
        let Some(mut current) = self.current.take() else {
            return;
        };
        let spectra = current.complete();
        self.completed = self.pass_metrics(&current).zip(spectra);
        self.done.push(current);
    }

    /// The figures of a pass; `None` for one that took no time over the work.
    fn pass_metrics(&self, a: &Accumulator) -> Option<PassMetrics> {
        let d = a.duration_s;
        if d.is_nan() || d <= 0.0 {
            return None;
        }
        let mean_z = a.z / d;
        let dominant = a.dominant;
        Some(PassMetrics {
            pass: a.pass,
            start_s: a.start_s,
            end_s: a.end_s,
            duration_s: d,
            set_depth_um: a.set_depth_time_m_s / d * 1e6,
            rms_z_rel_um: (a.z2 / d - mean_z * mean_z).max(0.0).sqrt() * 1e6,
            p2p_z_rel_um: (a.z_max - a.z_min) * 1e6,
            mean_fn_n: a.f_n / d,
            mean_ft_n: a.f_t / d,
            actual_depth_um: a.removed_m2 / self.length_m * 1e6,
            mean_depth_um: a.depth_time_m_s / d * 1e6,
            material_removed_mm3: a.removed_m2 * self.width_m * 1e9,
            dominant_frequency_hz: dominant.map(|p| p.frequency_hz),
            dominant_amplitude_um: dominant.map(|p| p.amplitude),
            contact_losses: a.contact_losses,
            out_of_contact_share: (a.out_of_contact_s / d).clamp(0.0, 1.0),
        })
    }

    pub fn finish(mut self, stats: Stats, wall_s: f64) -> RunMetrics {
        if let Some(mut last) = self.current.take() {
            last.complete();
            self.done.push(last);
        }
        let passes: Vec<PassMetrics> = self
            .done
            .iter()
            .filter_map(|a| self.pass_metrics(a))
            .collect();
        let total: f64 = self.done.iter().map(|a| a.duration_s).sum();
        let per_time = |f: fn(&Accumulator) -> f64| {
            if total > 0.0 {
                self.done.iter().map(f).sum::<f64>() / total
            } else {
                0.0
            }
        };
        let f_n_time: f64 = self.done.iter().map(|a| a.f_n).sum();
        let material_removed_mm3 = passes.iter().map(|p| p.material_removed_mm3).sum();
        let wheel_wear_mm3 = self.wear_m3_per_n_m * self.wheel_speed_m_per_s * f_n_time * 1e9;
        RunMetrics {
            mode: self.mode,
            mean_fn_n: per_time(|a| a.f_n),
            mean_ft_n: per_time(|a| a.f_t),
            set_depth_um: passes.iter().map(|p| p.set_depth_um).sum(),
            actual_depth_um: passes.iter().map(|p| p.actual_depth_um).sum(),
            material_removed_mm3,
            wheel_wear_mm3,
            g_ratio: (wheel_wear_mm3 > 0.0).then(|| material_removed_mm3 / wheel_wear_mm3),
            sim_time_s: self.last.map_or(0.0, |s| s.t_s),
            steps: stats.accepted_steps,
            rejected_steps: stats.rejected_steps,
            rhs_evaluations: stats.rhs_evaluations,
            breaking_points: stats.breaking_points,
            dropped_breaking_points: stats.dropped_breaking_points,
            contact_events: stats.events,
            wall_s,
            passes,
        }
    }
}
