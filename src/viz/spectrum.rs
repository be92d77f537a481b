//! What a run rings at, in the viewer: the amplitude spectra of the relative z motion
//! and the normal force over each pass and over a sliding window, with the lines a
//! reader looks for marked (the wheel's rotation and the exciter with their
//! harmonics, and the chatter frequency the stability analysis predicts at the
//! pass's own depth), and a lane per mode with each pass's verdict.

use rerun::{BarChart, RecordingStream, RecordingStreamError, StateChange, TextDocument, TextLog};

use super::style::color;
use crate::analysis::stability::{self, RootFigures};
use crate::scene::{ControlState, Mode, Scene};
use crate::sim::PassMetrics;
use crate::sim::spectrum::{RATE_HZ, Record, SHOWN_TO_HZ, Spectra, Spectrum};

/// The live spectrum is taken over this much of the latest simulated time, every
/// [`LIVE_EVERY_S`].
pub const LIVE_WINDOW_S: f64 = 0.2;
pub const LIVE_EVERY_S: f64 = 0.05;
/// Width of a mark's bar (Hz): wide enough to be seen beside 1 Hz bins; the
/// predicted chatter's is wider, as it often lies under the run's own line.
const MARK_WIDTH_HZ: f32 = 2.5;
const CHATTER_MARK_WIDTH_HZ: f32 = 5.0;
/// Marks rise this much above the largest line, so that their tops show.
const MARK_OVERSHOOT: f64 = 1.12;
/// A pass out of contact for more than this share is "contact lost" in its lane.
const CONTACT_LOST_SHARE: f64 = 0.01;

const WHEEL_GREY: [u8; 3] = [150, 150, 150];
const EXCITER_GREEN: [u8; 3] = [40, 170, 60];
const CHATTER_RED: [u8; 3] = [220, 30, 40];

/// The two windows a spectrum is shown for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Window {
    Pass,
    Live,
}

impl Window {
    pub fn name(self) -> &'static str {
        match self {
            Window::Pass => "pass",
            Window::Live => "live",
        }
    }
}

/// The signals whose spectra are shown: entity name and what it is, with its unit.
pub const SIGNALS: [(&str, &str); 2] = [("z_rel", "relative z (µm)"), ("f_n", "F_n (N)")];

/// Entity path of one mode's spectrum of `signal` over `window`, under which its
/// marks lie too (`…/spectrum`, `…/wheel`, `…/exciter`, `…/chatter`).
pub fn path(window: Window, signal: &str, mode: Mode) -> String {
    format!("spectrum/{}/{signal}/{}", window.name(), mode.name())
}

/// The lines marked in a spectrum: the wheel's rotation frequency and the
/// exciter's (while it runs), each with its harmonics, and each mode's chatter
/// frequency predicted at its last pass's depth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Marks {
    pub wheel_hz: f64,
    pub exciter_hz: Option<f64>,
    pub chatter: [Option<RootFigures>; 2],
}

/// The harmonics of `f` up to [`SHOWN_TO_HZ`] (none for a non-positive `f`).
fn harmonics(f: f64) -> Vec<f64> {
    if f > 0.0 {
        (1..)
            .map(|n| f64::from(n) * f)
            .take_while(|&h| h <= SHOWN_TO_HZ)
            .collect()
    } else {
        Vec::new()
    }
}

impl Marks {
    /// The marks of `mode`'s spectra: entity name, colour and frequencies.
    fn bars(&self, mode: Mode) -> [(&'static str, [u8; 3], Vec<f64>); 3] {
        [
            ("wheel", WHEEL_GREY, harmonics(self.wheel_hz)),
            (
                "exciter",
                EXCITER_GREEN,
                self.exciter_hz.map_or_else(Vec::new, harmonics),
            ),
            (
                "chatter",
                CHATTER_RED,
                self.chatter[index(mode)]
                    .map(|a| a.chatter_frequency_hz)
                    .into_iter()
                    .collect(),
            ),
        ]
    }

    /// The key of the spectra, with the figures of the marks now.
    fn key(&self, modes: &[Mode]) -> String {
        let mut md = format!(
            "**Bars:** what the run rings at. **Grey:** the wheel's rotation, {:.1} Hz × n (unbalance). ",
            self.wheel_hz
        );
        match self.exciter_hz {
            Some(f) => md.push_str(&format!("**Green:** the exciter, {f:.1} Hz × n. ")),
            None => md.push_str("No exciter runs. "),
        }
        md.push_str("**Red:** chatter predicted at the last pass's depth:");
        let predicted: Vec<String> = modes
            .iter()
            .map(|&mode| match self.chatter[index(mode)] {
                Some(a) => format!(
                    " {} {:.1} Hz, ×{:.3}/pass at {:.3} µm",
                    mode.name(),
                    a.chatter_frequency_hz,
                    a.gain_per_pass,
                    a.depth_um
                ),
                None => format!(" {} – (no pass yet)", mode.name()),
            })
            .collect();
        md.push_str(&predicted.join(";"));
        md.push('.');
        md
    }
}

/// The spectra of a recording: each mode's latest pass and live window, the marks,
/// and the scale the marks are drawn to.
#[derive(Debug, Clone)]
pub struct SpectrumLog {
    marks: Marks,
    modes: Vec<Mode>,
    live: [Record; 2],
    next_live_s: [f64; 2],
}

fn index(mode: Mode) -> usize {
    match mode {
        Mode::Conventional => 0,
        Mode::Vibratory => 1,
    }
}

impl SpectrumLog {
    pub fn new(scene: &Scene) -> Self {
        let live = || Record::new((LIVE_WINDOW_S * RATE_HZ) as usize);
        Self {
            marks: Marks {
                wheel_hz: crate::model::wheel_speed_rad_per_s(scene) / (2.0 * std::f64::consts::PI),
                exciter_hz: None,
                chatter: [None; 2],
            },
            modes: Vec::new(),
            live: [live(), live()],
            next_live_s: [0.0; 2],
        }
    }

    /// A mode's run (re)starts: its live window starts empty.
    pub fn begin(&mut self, mode: Mode, offset_s: f64) {
        let i = index(mode);
        self.live[i] = Record::new((LIVE_WINDOW_S * RATE_HZ) as usize);
        self.next_live_s[i] = offset_s + LIVE_EVERY_S;
        self.marks.chatter[i] = None;
        if !self.modes.contains(&mode) {
            self.modes.push(mode);
            self.modes.sort_by_key(|m| index(*m));
        }
    }

    /// The controls in force changed: the wheel speed and the exciter move marks.
    pub fn controls(&mut self, mode: Mode, state: &ControlState, wheel_diameter_mm: f64) {
        self.marks.wheel_hz =
            state.wheel_speed_m_per_s / (std::f64::consts::PI * wheel_diameter_mm * 1e-3);
        if mode == Mode::Vibratory || state.vibration {
            self.marks.exciter_hz = state.vibration.then_some(state.exciter_frequency_hz);
        }
    }

    /// Adds a sample to the live window and logs its spectra when due.
    pub fn sample(
        &mut self,
        rec: &RecordingStream,
        mode: Mode,
        t_s: f64,
        z_rel_um: f64,
        f_n_n: f64,
    ) -> Result<(), RecordingStreamError> {
        let i = index(mode);
        self.live[i].push(t_s, [z_rel_um, f_n_n]);
        if t_s < self.next_live_s[i] {
            return Ok(());
        }
        self.next_live_s[i] = t_s + LIVE_EVERY_S;
        if self.live[i].len() < self.live[i].capacity() {
            return Ok(());
        }
        if let Some(spectra) = self.live[i].spectra() {
            rec.set_duration_secs("sim_time", t_s);
            self.log(rec, Window::Live, mode, &spectra)?;
        }
        Ok(())
    }

    /// A pass is over: its spectra, the analysis at its own depth (which moves the
    /// chatter mark, and is returned) and its verdict. `(mode, machine)`: the run, and
    /// the machine in force at the pass's end, which the analysis takes (a run whose
    /// vibration was switched on is analysed as vibratory from then). `t_offset_s`
    /// shifts the run's time onto the recording's after a restart.
    pub fn pass(
        &mut self,
        rec: &RecordingStream,
        (mode, machine): (Mode, Mode),
        metrics: &PassMetrics,
        spectra: &Spectra,
        scene: &Scene,
        t_offset_s: f64,
    ) -> Result<Option<RootFigures>, RecordingStreamError> {
        let analysis = pass_analysis(scene, machine, metrics);
        self.marks.chatter[index(mode)] = analysis;
        rec.set_duration_secs("sim_time", metrics.start_s + t_offset_s);
        rec.log(
            format!("verdict/{}", mode.name()),
            &StateChange::single(verdict(metrics, analysis.as_ref())),
        )?;
        rec.set_duration_secs("sim_time", metrics.end_s + t_offset_s);
        rec.log(
            "events",
            &TextLog::new(pass_note(mode, metrics, analysis.as_ref())).with_level("INFO"),
        )?;
        rec.log(
            "spectrum/key",
            &TextDocument::from_markdown(self.marks.key(&self.modes)),
        )?;
        self.log(rec, Window::Pass, mode, spectra)?;
        Ok(analysis)
    }

    /// Logs `spectra` of `mode` over `window` and their marks at the current time.
    fn log(
        &mut self,
        rec: &RecordingStream,
        window: Window,
        mode: Mode,
        spectra: &Spectra,
    ) -> Result<(), RecordingStreamError> {
        for ((signal, _), spectrum) in SIGNALS.iter().zip([&spectra.z_rel_um, &spectra.f_n_n]) {
            let base = path(window, signal, mode);
            rec.log(format!("{base}/spectrum"), &bars(spectrum, color(mode)))?;
            // The marks reach the top of the largest line above the lowest bins.
            let top = spectrum
                .amplitude
                .iter()
                .skip(2)
                .copied()
                .fold(0.0, f64::max);
            for (name, rgb, at) in self.marks.bars(mode) {
                let width = if name == "chatter" {
                    CHATTER_MARK_WIDTH_HZ
                } else {
                    MARK_WIDTH_HZ
                };
                rec.log(
                    format!("{base}/{name}"),
                    &mark(&at, MARK_OVERSHOOT * top, width, rgb),
                )?;
            }
        }
        Ok(())
    }
}

/// A spectrum as a bar chart in Hz, each bar centred on its bin.
fn bars(s: &Spectrum, rgb: [u8; 3]) -> BarChart {
    let half = 0.5 * s.bin_hz;
    BarChart::new(s.amplitude.iter().map(|&a| a as f32).collect::<Vec<f32>>())
        .with_abscissa(
            s.frequencies_hz()
                .map(|f| (f - half) as f32)
                .collect::<Vec<f32>>(),
        )
        .with_widths(std::iter::repeat_n(s.bin_hz as f32, s.amplitude.len()))
        .with_color(rgb)
}

/// Bars `width_hz` wide and `top` high at the frequencies `at`.
fn mark(at: &[f64], top: f64, width_hz: f32, rgb: [u8; 3]) -> BarChart {
    BarChart::new(vec![top as f32; at.len()])
        .with_abscissa(
            at.iter()
                .map(|&f| f as f32 - 0.5 * width_hz)
                .collect::<Vec<f32>>(),
        )
        .with_widths(std::iter::repeat_n(width_hz, at.len()))
        .with_color(rgb)
}

/// The stability analysis at a pass's own mean depth, if the pass cut and the scene
/// has a pass loop to analyse.
fn pass_analysis(scene: &Scene, mode: Mode, p: &PassMetrics) -> Option<RootFigures> {
    let depth_m = p.mean_depth_um * 1e-6;
    (depth_m > 1e-10)
        .then(|| stability::at_depth(scene, mode, depth_m).ok())
        .flatten()
}

/// The verdict lane's text for a pass.
pub fn verdict(p: &PassMetrics, analysis: Option<&RootFigures>) -> String {
    if p.out_of_contact_share > CONTACT_LOST_SHARE {
        return format!(
            "contact lost ({:.0} % of the pass)",
            100.0 * p.out_of_contact_share
        );
    }
    match analysis {
        Some(a) if a.gain_per_pass > 1.0 => {
            format!("chatter grows ×{:.3} per pass", a.gain_per_pass)
        }
        Some(a) => format!("stable (×{:.3} per pass)", a.gain_per_pass),
        // The analysis refuses some scenes (a reciprocating table): say so, not "no cut".
        None if p.mean_depth_um > 0.0 => "cuts (the scene has no stability analysis)".into(),
        None => "no cut".into(),
    }
}

/// The event line at a pass's end: what it rang at against what was predicted.
fn pass_note(mode: Mode, p: &PassMetrics, analysis: Option<&RootFigures>) -> String {
    let rang = p.dominant_frequency_hz.map_or_else(
        || "no spectrum".into(),
        |f| {
            format!(
                "rings at {f:.1} Hz ({:.3} µm)",
                p.dominant_amplitude_um.unwrap_or(0.0)
            )
        },
    );
    let predicted = analysis.map_or_else(String::new, |a| {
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
    format!(
        "{}: pass {} ({}) {rang}{predicted}{lost}; {}",
        mode.name(),
        p.pass,
        pass_figures(p),
        verdict(p, analysis)
    )
}

/// A pass's figures a reader compares with its control's.
pub fn pass_figures(p: &PassMetrics) -> String {
    format!(
        "RMS z_rel {:.3} µm, mean F_n {:.2} N",
        p.rms_z_rel_um, p.mean_fn_n
    )
}
