//! A lesson's captions (`[[captions]]`): each logged as a `TextDocument` at `lesson`
//! when the run reaches its time, its placeholders filled with the run's own figures
//! at that moment, so that the "lesson" view shows the caption of the time under the
//! cursor, live and when scrubbing a shared recording.

use rerun::{RecordingStream, RecordingStreamError, TextDocument};

use crate::analysis::stability::RootFigures;
use crate::scene::{Caption, Mode, Scene};
use crate::sim::PassMetrics;

/// The entity the captions are logged at.
pub const ENTITY: &str = "lesson";

/// What a caption may quote of one run, as known so far.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Figures {
    /// The run's last sample time (s).
    t_s: f64,
    pass: u32,
    depth_um: Option<f64>,
    dominant_frequency_hz: Option<f64>,
    gain_per_pass: Option<f64>,
    chatter_frequency_hz: Option<f64>,
    beta: Option<f64>,
    /// One grit's chips over the last exciter period: the largest (µm) and the
    /// share without a chip (%).
    max_chip_thickness_um: Option<f64>,
    chipless_share: Option<f64>,
    rms_z_rel_um: Option<f64>,
    mean_fn_n: Option<f64>,
}

/// The captions of a run and the figures they quote.
#[derive(Debug, Clone)]
pub struct Lesson {
    captions: Vec<Caption>,
    next: usize,
    runs: Vec<(Mode, Figures)>,
    /// The control run's figures (a single run with changes has one).
    control: Figures,
}

impl Lesson {
    /// The scene's captions in time order, for the runs of `modes`.
    pub fn new(scene: &Scene, modes: &[Mode]) -> Self {
        let mut captions = scene.captions.clone();
        captions.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
        Self {
            captions,
            next: 0,
            runs: modes.iter().map(|&m| (m, Figures::default())).collect(),
            control: Figures::default(),
        }
    }

    fn figures(&mut self, mode: Mode) -> Option<&mut Figures> {
        self.runs
            .iter_mut()
            .find(|(m, _)| *m == mode)
            .map(|(_, f)| f)
    }

    /// A sample of `mode`'s run at `t_s`: the pass under way and the running β.
    pub fn sample(&mut self, mode: Mode, t_s: f64, pass: u32, beta: Option<f64>) {
        if let Some(f) = self.figures(mode) {
            f.t_s = t_s;
            f.pass = pass;
            f.beta = beta.or(f.beta);
        }
    }

    /// One grit's chips of `mode`'s run over the last exciter period.
    pub fn chips(&mut self, mode: Mode, max_thickness_um: f64, chipless_share: f64) {
        if let Some(f) = self.figures(mode) {
            f.max_chip_thickness_um = Some(max_thickness_um);
            f.chipless_share = Some(chipless_share);
        }
    }

    /// The time every run has reached: a caption waits for the slowest, so that in
    /// a comparison both runs' figures are of the same moment.
    pub fn reached_s(&self) -> f64 {
        self.runs
            .iter()
            .map(|(_, f)| f.t_s)
            .fold(f64::INFINITY, f64::min)
    }

    /// A pass of `mode`'s run has ended, with its analysis at its own depth.
    pub fn pass(&mut self, mode: Mode, p: &PassMetrics, analysis: Option<&RootFigures>) {
        if let Some(f) = self.figures(mode) {
            f.depth_um = Some(p.mean_depth_um);
            f.dominant_frequency_hz = p.dominant_frequency_hz;
            f.gain_per_pass = analysis.map(|a| a.gain_per_pass);
            f.chatter_frequency_hz = analysis.map(|a| a.chatter_frequency_hz);
            f.rms_z_rel_um = Some(p.rms_z_rel_um);
            f.mean_fn_n = Some(p.mean_fn_n);
        }
    }

    /// A pass of the control run has ended.
    pub fn control_pass(&mut self, p: &PassMetrics) {
        self.control.rms_z_rel_um = Some(p.rms_z_rel_um);
        self.control.mean_fn_n = Some(p.mean_fn_n);
    }

    /// `text` with its placeholders replaced by the figures known now.
    pub fn fill(&self, text: &str) -> String {
        let mut out = String::with_capacity(text.len());
        let mut rest = text;
        while let Some(open) = rest.find('{') {
            out.push_str(&rest[..open]);
            let after = &rest[open + 1..];
            match after.split_once('}') {
                Some((name, tail)) if !name.contains('\n') => {
                    out.push_str(&self.value(name));
                    rest = tail;
                }
                _ => {
                    out.push('{');
                    rest = after;
                }
            }
        }
        out.push_str(rest);
        out
    }

    /// A placeholder's value: the run's, or each run's by name in a comparison.
    fn value(&self, name: &str) -> String {
        let passed = |v: Option<f64>, digits: usize| {
            v.map_or_else(
                || "— (no pass has ended yet)".to_string(),
                |v| format!("{v:.digits$}"),
            )
        };
        match name {
            "control_rms_z_rel_um" => return passed(self.control.rms_z_rel_um, 3),
            "control_mean_fn_n" => return passed(self.control.mean_fn_n, 2),
            _ => {}
        }
        let one = |f: &Figures| -> String {
            let shown = |v: Option<f64>, digits: usize| {
                v.map_or_else(
                    || "— (no pass has ended yet)".to_string(),
                    |v| format!("{v:.digits$}"),
                )
            };
            match name {
                "pass" => f.pass.to_string(),
                "depth_um" => shown(f.depth_um, 3),
                "dominant_frequency_hz" => shown(f.dominant_frequency_hz, 1),
                "gain_per_pass" => shown(f.gain_per_pass, 3),
                "chatter_frequency_hz" => shown(f.chatter_frequency_hz, 1),
                "rms_z_rel_um" => shown(f.rms_z_rel_um, 3),
                "mean_fn_n" => shown(f.mean_fn_n, 2),
                "max_chip_thickness_um" => f
                    .max_chip_thickness_um
                    .map_or_else(|| "— (no grit has cut yet)".into(), |h| format!("{h:.4}")),
                "chipless_share" => f
                    .chipless_share
                    .map_or_else(|| "—".into(), |c| format!("{c:.0} %")),
                "beta" => f.beta.map_or_else(
                    || "— (a compare run gives it)".into(),
                    |b| format!("{b:.4}"),
                ),
                // `scene::validate` refuses any other name.
                other => format!("{{{other}}}"),
            }
        };
        match self.runs.as_slice() {
            [(_, f)] => one(f),
            // β is one figure of the comparison.
            runs if name == "beta" => runs
                .iter()
                .find(|(_, f)| f.beta.is_some())
                .map_or_else(|| one(&Figures::default()), |(_, f)| one(f)),
            runs => runs
                .iter()
                .map(|(m, f)| format!("{} {}", m.name(), one(f)))
                .collect::<Vec<_>>()
                .join(", "),
        }
    }

    /// Logs the captions whose time has come by `t_s`, each at its own time (one
    /// after the run's end is never shown).
    pub fn log_due(&mut self, rec: &RecordingStream, t_s: f64) -> Result<(), RecordingStreamError> {
        while let Some(c) = self.captions.get(self.next) {
            if c.t_s > t_s {
                break;
            }
            let text = self.fill(&c.text);
            rec.set_duration_secs("sim_time", c.t_s);
            rec.log(ENTITY, &TextDocument::from_markdown(text))?;
            self.next += 1;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lesson(modes: &[Mode]) -> Lesson {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper-compare.toml");
        Lesson::new(&Scene::load(&path).expect("the flagship loads"), modes)
    }

    fn metrics(depth_um: f64, dominant_hz: f64) -> PassMetrics {
        PassMetrics {
            pass: 2,
            start_s: 0.3,
            end_s: 0.45,
            duration_s: 0.15,
            set_depth_um: 0.0,
            rms_z_rel_um: 0.1,
            p2p_z_rel_um: 0.3,
            mean_fn_n: 4.0,
            mean_ft_n: 1.6,
            actual_depth_um: 0.3,
            mean_depth_um: depth_um,
            material_removed_mm3: 0.1,
            dominant_frequency_hz: Some(dominant_hz),
            dominant_amplitude_um: Some(0.05),
            contact_losses: 0,
            out_of_contact_share: 0.0,
        }
    }

    #[test]
    fn placeholders_quote_the_figures_known_at_the_time() {
        let mut l = lesson(&[Mode::Conventional]);
        assert_eq!(
            l.fill("gain {gain_per_pass}, {not closed"),
            "gain — (no pass has ended yet), {not closed"
        );
        let root = RootFigures {
            depth_um: 0.291,
            gain_per_pass: 1.1296,
            chatter_frequency_hz: 186.44,
            growth_rate_per_s: 0.8,
        };
        l.pass(Mode::Conventional, &metrics(0.291, 47.74), Some(&root));
        l.sample(Mode::Conventional, 0.5, 3, None);
        assert_eq!(
            l.fill("pass {pass}: ×{gain_per_pass} at {chatter_frequency_hz} Hz, rings at {dominant_frequency_hz} Hz, {depth_um} µm"),
            "pass 3: ×1.130 at 186.4 Hz, rings at 47.7 Hz, 0.291 µm"
        );
    }

    #[test]
    fn a_comparison_quotes_both_runs_and_one_beta() {
        let mut l = lesson(&[Mode::Conventional, Mode::Vibratory]);
        l.sample(Mode::Conventional, 0.31, 1, None);
        assert_eq!(l.reached_s(), 0.0, "the vibratory run has not started");
        l.sample(Mode::Vibratory, 0.3, 1, Some(0.99961));
        assert_eq!(l.reached_s(), 0.3);
        assert_eq!(l.fill("{pass}"), "conventional 1, vibratory 1");
        assert_eq!(l.fill("β = {beta}"), "β = 0.9996");
    }
}
