//! What a run rings at, in the viewer: the amplitude spectra of the relative z motion
//! and the normal force over each pass and over a sliding window, with the lines a
//! reader looks for marked (the wheel's rotation and the exciter with their
//! harmonics, and the chatter frequency the stability analysis predicts at the
//! pass's own depth), and a lane per mode with each pass's verdict.

use super::paths;
use rerun::{
    BarChart, RecordingStream, RecordingStreamError, StateChange, StateConfiguration, TextDocument,
    TextLog,
};

use super::style::color;
use crate::scene::Mode;
use crate::session::{Motions, PassReport, Verdict};
use crate::sim::Sample;
use crate::sim::spectrum::{RATE_HZ, Record, SHOWN_TO_HZ, Spectra, Spectrum};

/// The live spectrum is taken over this much of the latest simulated time, every
/// [`LIVE_EVERY_S`].
pub const LIVE_WINDOW_S: f64 = 0.2;
pub const LIVE_EVERY_S: f64 = 0.05;
/// Width of a mark's bar (Hz): wide enough to be seen beside 1 Hz bins; the
/// predicted chatter's is wider, as it often lies under the run's own line.
const MARK_WIDTH_HZ: f32 = 2.5;
const CHATTER_MARK_WIDTH_HZ: f32 = 5.0;
/// Marks rise this much above the largest line, so that their tops show; the
/// predicted chatter's rises higher, so that it stands out where it falls on a
/// harmonic (in lesson-chatter-spectrum it lies 0.5 Hz from the wheel's 6th).
const MARK_OVERSHOOT: f64 = 1.12;
const CHATTER_MARK_OVERSHOOT: f64 = 1.35;
/// A harmonic this close to the predicted chatter is named in the key (Hz): closer
/// than a pass's resolution, the spectrum alone cannot tell the two apart.
const COINCIDENT_HZ: f64 = 3.0;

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

/// The chatter a pass's report predicts at its own depth, as the marks show it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Predicted {
    pub frequency_hz: f64,
    pub gain_per_pass: f64,
    pub depth_um: f64,
}

/// The lines marked in a spectrum: the wheel's rotation frequency and the
/// exciter's (while it runs), each with its harmonics, and each mode's chatter
/// frequency predicted at its last pass's depth.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Marks {
    pub wheel_hz: f64,
    pub exciter_hz: Option<f64>,
    pub chatter: [Option<Predicted>; 2],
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
                    .map(|a| a.frequency_hz)
                    .into_iter()
                    .collect(),
            ),
        ]
    }

    /// Where the predicted chatter falls on a harmonic, which one: the two are then
    /// told apart by which grows from pass to pass, not by where they lie.
    fn coincident(&self, chatter_hz: f64) -> String {
        let near = |f: f64, name: &str| {
            harmonics(f)
                .iter()
                .position(|h| (h - chatter_hz).abs() < COINCIDENT_HZ)
                .map(|k| {
                    let n = k + 1;
                    let th = match (n % 10, n % 100) {
                        (1, r) if r != 11 => "st",
                        (2, r) if r != 12 => "nd",
                        (3, r) if r != 13 => "rd",
                        _ => "th",
                    };
                    format!(
                        " (on the {name}'s {n}{th} harmonic, {:.1} Hz: the line that grows is the chatter)",
                        n as f64 * f
                    )
                })
        };
        near(self.wheel_hz, "wheel")
            .or_else(|| self.exciter_hz.and_then(|f| near(f, "exciter")))
            .unwrap_or_default()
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
                    " {} {:.1} Hz, ×{:.3}/pass at {:.3} µm{}",
                    mode.name(),
                    a.frequency_hz,
                    a.gain_per_pass,
                    a.depth_um,
                    self.coincident(a.frequency_hz)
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
    /// Each mode's verdicts so far with their colours: the verdict lane's key.
    verdicts: [Vec<(String, u32)>; 2],
}

/// A verdict's colour in the verdict lane, the same in every viewer: chatter growing
/// red, stable green, contact lost dark grey, no analysis pale.
fn verdict_color(v: &Verdict) -> u32 {
    match v {
        Verdict::ChatterGrows { .. } => 0xE0_4B_3A_FF,
        Verdict::Stable { .. } => 0x3A_A3_5B_FF,
        Verdict::ContactLost { .. } => 0x6E_6E_78_FF,
        Verdict::Unanalysed { .. } | Verdict::NoCut => 0xC8_C8_D0_FF,
    }
}

/// The verdict lane's title: what its colours mean.
pub const VERDICT_TITLE: &str =
    "each pass, analysed at its own depth: red chatter grows, green stable, grey contact lost";

fn index(mode: Mode) -> usize {
    match mode {
        Mode::Conventional => 0,
        Mode::Vibratory => 1,
    }
}

fn live_record() -> Record {
    Record::new((LIVE_WINDOW_S * RATE_HZ) as usize)
}

impl Default for SpectrumLog {
    fn default() -> Self {
        Self {
            marks: Marks::default(),
            modes: Vec::new(),
            live: [live_record(), live_record()],
            next_live_s: [0.0; 2],
            verdicts: [Vec::new(), Vec::new()],
        }
    }
}

impl SpectrumLog {
    /// A mode's run (re)starts: its live window starts empty.
    pub fn begin(&mut self, mode: Mode, offset_s: f64) {
        let i = index(mode);
        self.live[i] = live_record();
        self.next_live_s[i] = offset_s + LIVE_EVERY_S;
        self.marks.chatter[i] = None;
        if !self.modes.contains(&mode) {
            self.modes.push(mode);
            self.modes.sort_by_key(|m| index(*m));
        }
    }

    /// Adds a sample (the recording's time in `s.t_s`) to the live window, with the
    /// motions the marks follow, and logs its spectra when due.
    pub fn sample(
        &mut self,
        rec: &RecordingStream,
        mode: Mode,
        s: &Sample,
        motions: &Motions,
    ) -> Result<(), RecordingStreamError> {
        self.marks.wheel_hz = motions.wheel_hz;
        // The exciter is marked by the run that has one: the vibratory run, or a
        // conventional one whose vibration was switched on.
        if mode == Mode::Vibratory || motions.exciter_hz.is_some() {
            self.marks.exciter_hz = motions.exciter_hz;
        }
        let i = index(mode);
        self.live[i].push(s.t_s, [s.z_rel_m * 1e6, s.f_n_n]);
        if s.t_s < self.next_live_s[i] {
            return Ok(());
        }
        self.next_live_s[i] = s.t_s + LIVE_EVERY_S;
        if self.live[i].len() < self.live[i].capacity() {
            return Ok(());
        }
        if let Some(spectra) = self.live[i].spectra() {
            rec.set_duration_secs(paths::TIMELINE, s.t_s);
            self.log(rec, Window::Live, mode, &spectra)?;
        }
        Ok(())
    }

    /// A pass is over: its spectra, the chatter its report predicts at its own depth
    /// (which moves the mark), its verdict and its note. `t_offset_s` shifts the run's
    /// time onto the recording's after a restart.
    pub fn pass(
        &mut self,
        rec: &RecordingStream,
        mode: Mode,
        report: &PassReport,
        t_offset_s: f64,
    ) -> Result<(), RecordingStreamError> {
        let metrics = &report.metrics;
        self.marks.chatter[index(mode)] = report.root().map(|a| Predicted {
            frequency_hz: a.chatter_frequency_hz,
            gain_per_pass: a.gain_per_pass,
            depth_um: a.depth_um,
        });
        let text = report.verdict.text();
        let seen = &mut self.verdicts[index(mode)];
        if !seen.iter().any(|(v, _)| *v == text) {
            seen.push((text.clone(), verdict_color(&report.verdict)));
            // The key of every verdict so far (static: the latest is the whole key).
            rec.log_static(
                paths::verdict(mode),
                &StateConfiguration::new()
                    .with_values(seen.iter().map(|(v, _)| v.clone()))
                    .with_colors(seen.iter().map(|&(_, c)| c)),
            )?;
        }
        rec.set_duration_secs(paths::TIMELINE, metrics.start_s + t_offset_s);
        rec.log(paths::verdict(mode), &StateChange::single(text))?;
        rec.set_duration_secs(paths::TIMELINE, metrics.end_s + t_offset_s);
        rec.log(
            paths::EVENTS,
            &TextLog::new(report.note(mode)).with_level("INFO"),
        )?;
        rec.log(
            paths::SPECTRUM_KEY,
            &TextDocument::from_markdown(self.marks.key(&self.modes)),
        )?;
        self.log(rec, Window::Pass, mode, &report.spectra)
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
                let (width, overshoot) = if name == "chatter" {
                    (CHATTER_MARK_WIDTH_HZ, CHATTER_MARK_OVERSHOOT)
                } else {
                    (MARK_WIDTH_HZ, MARK_OVERSHOOT)
                };
                rec.log(
                    format!("{base}/{name}"),
                    &mark(&at, overshoot * top, width, rgb),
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The key names the harmonic the predicted chatter falls on, and only then.
    #[test]
    fn the_key_names_a_harmonic_under_the_chatter_mark() {
        let marks = Marks {
            wheel_hz: 47.75,
            exciter_hz: Some(140.0),
            chatter: [None, None],
        };
        assert!(
            marks
                .coincident(286.0)
                .contains("wheel's 6th harmonic, 286.5 Hz"),
            "{}",
            marks.coincident(286.0)
        );
        assert!(marks.coincident(281.0).contains("exciter's 2nd harmonic"));
        assert_eq!(marks.coincident(250.0), "");
    }
}
