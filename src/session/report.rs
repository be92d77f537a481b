//! A pass's report, made once where the pass ends, on the simulation's side: its
//! metrics and spectra, the parameters in force, the stability analysis at its own
//! mean depth, its verdict and its chips. The recording draws it, `summary` and
//! `stability` print it and the captions quote it, so that no two of them compute a
//! figure apart.

use serde::Serialize;

use crate::analysis::kinematics::ChipStats;
use crate::analysis::stability::{self, RootFigures, StabilityError};
use crate::scene::{ControlState, Mode, Scene};
use crate::sim::PassMetrics;
use crate::sim::spectrum::Spectra;

/// A pass out of contact for more than this share is "contact lost": the linear
/// analysis, which assumes an unbroken cut, no longer applies to it.
pub const CONTACT_LOST_SHARE: f64 = 0.01;

/// A pass whose mean depth is below this (0.1 nm) cut nothing to linearise about.
const MIN_PASS_DEPTH_M: f64 = 1e-10;

/// The stability analysis of a pass at its own mean depth, with the parameters in
/// force at its end (docs/model.md §8.8).
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum PassAnalysis {
    /// The rightmost root at the pass's depth.
    Root(RootFigures),
    /// The pass cut nothing to linearise about.
    NoCut,
    /// The analysis does not apply to the scene (no pass loop, a reciprocating
    /// table) or failed at this depth: why, in its own words.
    Refused { reason: String, by_scene: bool },
}

impl PassAnalysis {
    /// The analysis of a pass of mean depth `mean_depth_um` on the machine `machine`
    /// with the parameters of `in_force`.
    pub fn of(in_force: &Scene, machine: Mode, mean_depth_um: f64) -> Self {
        let depth_m = mean_depth_um * 1e-6;
        if depth_m <= MIN_PASS_DEPTH_M {
            return Self::NoCut;
        }
        match stability::at_depth(in_force, machine, depth_m) {
            Ok(root) => Self::Root(root),
            Err(e) => Self::Refused {
                by_scene: matches!(
                    e,
                    StabilityError::NoRegeneration | StabilityError::Reciprocating
                ),
                reason: e.to_string(),
            },
        }
    }

    pub fn root(&self) -> Option<&RootFigures> {
        match self {
            Self::Root(r) => Some(r),
            _ => None,
        }
    }
}

/// What a pass shows, by one rule: contact lost where the wheel left the work for
/// more than [`CONTACT_LOST_SHARE`] of it, else the sign of the gain per pass at its
/// own depth.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Verdict {
    ContactLost {
        out_of_contact_share: f64,
    },
    ChatterGrows {
        gain_per_pass: f64,
    },
    Stable {
        gain_per_pass: f64,
    },
    /// The pass cut, but the analysis does not apply (`by_scene`) or failed.
    Unanalysed {
        by_scene: bool,
    },
    NoCut,
}

impl Verdict {
    pub fn of(metrics: &PassMetrics, analysis: &PassAnalysis) -> Self {
        if metrics.out_of_contact_share > CONTACT_LOST_SHARE {
            return Self::ContactLost {
                out_of_contact_share: metrics.out_of_contact_share,
            };
        }
        match analysis {
            PassAnalysis::Root(a) if a.gain_per_pass > 1.0 => Self::ChatterGrows {
                gain_per_pass: a.gain_per_pass,
            },
            PassAnalysis::Root(a) => Self::Stable {
                gain_per_pass: a.gain_per_pass,
            },
            PassAnalysis::Refused { by_scene, .. } if metrics.mean_depth_um > 0.0 => {
                Self::Unanalysed {
                    by_scene: *by_scene,
                }
            }
            _ => Self::NoCut,
        }
    }

    /// The verdict in words, as the recording's lane and notes give it.
    pub fn text(&self) -> String {
        match *self {
            Self::ContactLost {
                out_of_contact_share,
            } => format!(
                "contact lost ({:.0} % of the pass)",
                100.0 * out_of_contact_share
            ),
            Self::ChatterGrows { gain_per_pass } => {
                format!("chatter grows ×{gain_per_pass:.3} per pass")
            }
            Self::Stable { gain_per_pass } => format!("stable (×{gain_per_pass:.3} per pass)"),
            Self::Unanalysed { by_scene: true } => {
                "cuts (the scene has no stability analysis)".into()
            }
            Self::Unanalysed { by_scene: false } => {
                "cuts (the stability analysis failed at its depth)".into()
            }
            Self::NoCut => "no cut".into(),
        }
    }
}

/// The run's own line at the chatter frequency the analysis predicts for a pass: its
/// amplitude fitted over the whole pass (a constant, a trend and the line, no
/// window), which is the root's part of the motion and grows by that root's
/// multiplier; the pass's Hann peak mixes in the roots 1/τ_p on either side and grows
/// faster (docs/model.md §8.8). A line 1/τ_p or more away barely leaks into the fit
/// over one pass; a forced line closer than half that cannot be told apart from it,
/// and is named.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ChatterLine {
    /// The predicted root's frequency (Hz).
    pub frequency_hz: f64,
    /// The run's amplitude of z_rel at that frequency over the pass (µm).
    pub amplitude_um: f64,
    /// A forced line within half a root spacing 1/(2τ_p) of it, which one pass
    /// cannot tell apart from it (Hz).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub forced_line_within_hz: Option<f64>,
    /// This pass's amplitude over the last pass's: the root's growth, to set beside
    /// the last pass's gain per pass.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub growth: Option<f64>,
}

/// The forced lines of a run on `machine` with the parameters `in_force`: the
/// wheel's rotation and the exciter's (while it runs), with their harmonics up to
/// the spectra's top.
pub fn forced_lines_hz(in_force: &Scene, machine: Mode) -> Vec<f64> {
    let harmonics = |f: f64| {
        (1..)
            .map(move |k| f64::from(k) * f)
            .take_while(|h| *h <= crate::sim::spectrum::SHOWN_TO_HZ)
    };
    let mut lines: Vec<f64> = harmonics(crate::model::wheel_frequency_hz(in_force)).collect();
    if machine == Mode::Vibratory && in_force.exciter.frequency_hz > 0.0 {
        lines.extend(harmonics(in_force.exciter.frequency_hz));
    }
    lines
}

impl ChatterLine {
    /// The line at `root`'s frequency in the pass of `metrics` and `spectra`.
    fn of(
        metrics: &PassMetrics,
        spectra: &Spectra,
        root: &RootFigures,
        forced: &[f64],
    ) -> Option<Self> {
        let f = root.chatter_frequency_hz;
        let resolved = 0.5 / metrics.duration_s.max(1e-9);
        // Fitting the wheel's harmonics beside it does not help: near the root they
        // are wheel-regeneration roots of their own, which the fit would load with the
        // neighbouring workpiece roots (tried: −2.5 % against the gain, +2 % without).
        let within = forced
            .iter()
            .copied()
            .filter(|g| (g - f).abs() < resolved)
            .min_by(|a, b| (a - f).abs().total_cmp(&(b - f).abs()));
        let amplitude_um = crate::sim::spectrum::line_amplitude(
            &spectra.z_rel_record_um,
            crate::sim::spectrum::RATE_HZ,
            f,
        )?;
        Some(Self {
            frequency_hz: f,
            amplitude_um,
            forced_line_within_hz: within,
            growth: None,
        })
    }
}

/// One pass of a run, as everything that shows it reads it.
#[derive(Debug, Clone, PartialEq)]
pub struct PassReport {
    pub metrics: PassMetrics,
    pub spectra: Spectra,
    /// The controllable parameters in force at the pass's end.
    pub controls: ControlState,
    /// The machine in force at the pass's end: a run whose vibration was switched on
    /// is analysed as vibratory from then.
    pub machine: Mode,
    pub analysis: PassAnalysis,
    pub verdict: Verdict,
    /// Every grit's chip over the pass, where the grit kinematics apply (not on a
    /// reciprocating table, nor for a control run).
    pub chips: Option<ChipStats>,
    /// The run's line at the predicted chatter frequency, where there is a root.
    pub chatter: Option<ChatterLine>,
    /// Where the pass rings at neither a forced line nor the predicted root: what it
    /// rings at, in words.
    pub remark: Option<String>,
}

impl PassReport {
    /// The report of a finished pass run with the parameters `in_force` on `machine`.
    pub fn new(
        metrics: PassMetrics,
        spectra: Spectra,
        in_force: &Scene,
        machine: Mode,
        chips: Option<ChipStats>,
    ) -> Self {
        let analysis = PassAnalysis::of(in_force, machine, metrics.mean_depth_um);
        let verdict = Verdict::of(&metrics, &analysis);
        let forced = forced_lines_hz(in_force, machine);
        let chatter = analysis
            .root()
            .and_then(|root| ChatterLine::of(&metrics, &spectra, root, &forced));
        let remark = remark(&metrics, analysis.root(), &forced);
        Self {
            controls: ControlState::of(in_force, machine),
            machine,
            analysis,
            verdict,
            chips,
            chatter,
            remark,
            metrics,
            spectra,
        }
    }

    /// The rightmost root at the pass's depth, where the analysis applies.
    pub fn root(&self) -> Option<&RootFigures> {
        self.analysis.root()
    }

    /// The event line at the pass's end: what it rang at against what was predicted.
    pub fn note(&self, mode: Mode) -> String {
        let p = &self.metrics;
        let rang = p.dominant_frequency_hz.map_or_else(
            || "no spectrum".into(),
            |f| {
                format!(
                    "rings at {f:.1} Hz ({:.3} µm)",
                    p.dominant_amplitude_um.unwrap_or(0.0)
                )
            },
        );
        let predicted = self.root().map_or_else(String::new, |a| {
            format!(
                "; at its mean depth {:.3} µm the rightmost root is ×{:.4} per pass at {:.1} Hz",
                a.depth_um, a.gain_per_pass, a.chatter_frequency_hz
            )
        });
        let lost = if p.contact_losses > 0 {
            format!(
                "; lost contact {} times, {:.1} % of the pass",
                p.contact_losses,
                100.0 * p.out_of_contact_share
            )
        } else {
            String::new()
        };
        let remark = self
            .remark
            .as_ref()
            .map_or_else(String::new, |r| format!("; {r}"));
        format!(
            "{}: pass {} ({}) {rang}{predicted}{lost}; {}{remark}",
            mode.name(),
            p.pass,
            pass_figures(p),
            self.verdict.text()
        )
    }

    /// The report as `summary --json` gives it: the pass's metrics with the
    /// parameters in force, the analysis, the verdict and the chips beside them.
    pub fn to_json(&self) -> serde_json::Value {
        #[derive(Serialize)]
        struct Json<'a> {
            #[serde(flatten)]
            metrics: &'a PassMetrics,
            machine: Mode,
            controls: &'a ControlState,
            analysis: &'a PassAnalysis,
            verdict: Verdict,
            verdict_text: String,
            chips: &'a Option<ChipStats>,
            chatter: &'a Option<ChatterLine>,
            #[serde(skip_serializing_if = "Option::is_none")]
            remark: &'a Option<String>,
        }
        serde_json::to_value(Json {
            metrics: &self.metrics,
            machine: self.machine,
            controls: &self.controls,
            analysis: &self.analysis,
            verdict: self.verdict,
            verdict_text: self.verdict.text(),
            chips: &self.chips,
            chatter: &self.chatter,
            remark: &self.remark,
        })
        .unwrap_or(serde_json::Value::Null)
    }
}

/// What a pass rings at where that is neither a forced line (within half a bin of
/// one) nor within half a root spacing 1/(2τ_p) of the predicted root.
fn remark(p: &PassMetrics, root: Option<&RootFigures>, forced: &[f64]) -> Option<String> {
    let f = p.dominant_frequency_hz?;
    let half = 0.5 / p.duration_s.max(1e-9);
    if forced.iter().any(|g| (g - f).abs() < half) {
        return None;
    }
    match root {
        Some(r) if (r.chatter_frequency_hz - f).abs() < half => None,
        Some(r) => Some(format!(
            "rings at {f:.1} Hz: neither a forced line nor within 1/(2τ_p) = {half:.1} Hz of the predicted root at {:.1} Hz",
            r.chatter_frequency_hz
        )),
        None => Some(format!(
            "rings at {f:.1} Hz, which is no forced line (the analysis predicts no root here)"
        )),
    }
}

/// One pass beside the analysis at its own depth: what `stability` prints of each
/// pass of a run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PassStability {
    pub pass: u32,
    /// The analysis at the pass's mean depth of cut (`None` for a pass that cut
    /// nothing, or where the analysis does not apply: `refused` says why).
    #[serde(flatten)]
    pub analysis: Option<RootFigures>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub refused: Option<String>,
    /// What the run shows in the pass: its dominant frequency (z_rel, above 5 Hz)
    /// and the share of it out of contact.
    pub run_dominant_frequency_hz: Option<f64>,
    pub run_out_of_contact_share: f64,
    /// The run's line at the predicted chatter frequency ([`ChatterLine`], µm): the
    /// chatter apart from the forced lines. `None` without a root, or where the
    /// pass's spectra are not at hand (a table made from the metrics alone).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub chatter_line_um: Option<f64>,
    /// Where the pass rings at neither a forced line nor the predicted root.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub remark: Option<String>,
    pub verdict: String,
}

impl PassStability {
    pub fn new(p: &PassMetrics, analysis: &PassAnalysis) -> Self {
        Self {
            pass: p.pass,
            analysis: analysis.root().copied(),
            refused: match analysis {
                PassAnalysis::Refused { reason, .. } => Some(reason.clone()),
                _ => None,
            },
            run_dominant_frequency_hz: p.dominant_frequency_hz,
            run_out_of_contact_share: p.out_of_contact_share,
            chatter_line_um: None,
            remark: None,
            verdict: Verdict::of(p, analysis).text(),
        }
    }
}

impl PassReport {
    /// The pass beside its analysis, with the run's chatter line and remark.
    pub fn stability(&self) -> PassStability {
        PassStability {
            chatter_line_um: self.chatter.map(|c| c.amplitude_um),
            remark: self.remark.clone(),
            ..PassStability::new(&self.metrics, &self.analysis)
        }
    }
}

/// A pass's figures a reader compares with its control's.
pub fn pass_figures(p: &PassMetrics) -> String {
    format!(
        "RMS z_rel {:.3} µm, mean F_n {:.2} N",
        p.rms_z_rel_um, p.mean_fn_n
    )
}

/// The frequencies of the motions a run draws: the wheel's turning, the exciter's
/// (while it runs) and the chatter predicted at the last pass's depth (at the set
/// depth before the first pass ends). The 3D views send their poses often enough for
/// the fastest of them, and the spectra mark them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Motions {
    pub wheel_hz: f64,
    pub exciter_hz: Option<f64>,
    pub chatter_hz: Option<f64>,
}

impl Motions {
    /// At the start of a run of `scene` on `machine`.
    pub fn new(scene: &Scene, machine: Mode) -> Self {
        let depth_m = scene.process.depth_of_cut_mm * 1e-3;
        Self {
            wheel_hz: crate::model::wheel_frequency_hz(scene),
            exciter_hz: (machine == Mode::Vibratory).then_some(scene.exciter.frequency_hz),
            chatter_hz: (depth_m > 0.0 && scene.process.in_contact)
                .then(|| stability::at_depth(scene, machine, depth_m).ok())
                .flatten()
                .map(|a| a.chatter_frequency_hz),
        }
    }

    /// The parameters in force changed: the wheel and the exciter follow them.
    pub fn follow(&mut self, scene: &Scene, machine: Mode) {
        self.wheel_hz = crate::model::wheel_frequency_hz(scene);
        self.exciter_hz = (machine == Mode::Vibratory).then_some(scene.exciter.frequency_hz);
    }

    /// The fastest of them.
    pub fn fastest_hz(&self) -> f64 {
        [Some(self.wheel_hz), self.exciter_hz, self.chatter_hz]
            .into_iter()
            .flatten()
            .fold(0.0, f64::max)
    }
}
