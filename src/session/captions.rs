//! A lesson's captions (`[[captions]]`), filled on the simulation's side: when a run
//! passes a caption's time it keeps the figures the caption may quote, each from the
//! pass or the exciter period that ends at that time, and once every run of the
//! session (its control run included) has passed it the caption goes out as text.
//! So the recording, `summary` and the tests read the same words.

use crate::analysis::kinematics::ChipStats;
use crate::scene::{Caption, Mode, Scene};

use super::report::PassReport;

/// What a caption may quote of one run at its time.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Figures {
    /// The pass under way at the caption's time.
    pub pass: u32,
    /// The last pass finished by the caption's time (one ending at it included).
    pub last_pass: Option<u32>,
    pub depth_um: Option<f64>,
    pub dominant_frequency_hz: Option<f64>,
    pub gain_per_pass: Option<f64>,
    pub chatter_frequency_hz: Option<f64>,
    pub rms_z_rel_um: Option<f64>,
    pub mean_fn_n: Option<f64>,
    /// The running dynamic relief (the vibratory run of a comparison).
    pub beta: Option<f64>,
    /// Every grit's chip over the exciter period that ends at the caption's time.
    pub chips: Option<ChipStats>,
}

impl Figures {
    /// The figures of a run at `t_s`: the pass under way, the last report finished
    /// by then, the running β and the period's chips.
    pub fn at(
        t_s: f64,
        pass: u32,
        reports: &[PassReport],
        beta: Option<f64>,
        chips: Option<ChipStats>,
    ) -> Self {
        let last = reports
            .iter()
            .rev()
            .find(|r| r.metrics.end_s <= t_s + same_time_s(t_s));
        Self {
            pass,
            last_pass: last.map(|r| r.metrics.pass),
            depth_um: last.map(|r| r.metrics.mean_depth_um),
            dominant_frequency_hz: last.and_then(|r| r.metrics.dominant_frequency_hz),
            gain_per_pass: last.and_then(|r| r.root()).map(|a| a.gain_per_pass),
            chatter_frequency_hz: last.and_then(|r| r.root()).map(|a| a.chatter_frequency_hz),
            rms_z_rel_um: last.map(|r| r.metrics.rms_z_rel_um),
            mean_fn_n: last.map(|r| r.metrics.mean_fn_n),
            beta,
            chips,
        }
    }
}

/// Times closer than this to `t_s` are the same instant: a pass that ends at
/// 0.6000000000000001 s ends at a caption's 0.6 s.
fn same_time_s(t_s: f64) -> f64 {
    1e-9 * t_s.abs().max(1.0)
}

/// The captions of a session and the figures each run kept for them.
#[derive(Debug, Clone)]
pub struct Captions {
    captions: Vec<Caption>,
    /// The first caption not yet sent.
    next: usize,
    /// Per caption, per lane (the runs in order, then the control run), the
    /// figures kept when the lane passed it.
    kept: Vec<Vec<Option<Figures>>>,
    modes: Vec<Mode>,
    control: bool,
}

impl Captions {
    /// The captions of `scene` in time order, for the runs of `modes` and, if
    /// `control`, a control run after them.
    pub fn new(scene: &Scene, modes: &[Mode], control: bool) -> Self {
        let mut captions = scene.captions.clone();
        captions.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
        let lanes = modes.len() + usize::from(control);
        Self {
            kept: vec![vec![None; lanes]; captions.len()],
            captions,
            next: 0,
            modes: modes.to_vec(),
            control,
        }
    }

    /// The captions lane `lane` still has to keep figures for at `t_s`: those it
    /// has passed beyond rounding, so that a pass ending at a caption's time has its
    /// report by then (a caption at the run's very end once it is `done`; one after
    /// the end never).
    pub fn passed(&self, lane: usize, t_s: f64, done: bool) -> Vec<usize> {
        (self.next..self.captions.len())
            .filter(|&k| self.kept[k][lane].is_none())
            .filter(|&k| {
                let at = self.captions[k].t_s;
                t_s > at + same_time_s(at) || (done && at <= t_s + same_time_s(t_s))
            })
            .collect()
    }

    /// The time of caption `k`.
    pub fn time_s(&self, k: usize) -> f64 {
        self.captions[k].t_s
    }

    /// Lane `lane` keeps `figures` for caption `k`.
    pub fn keep(&mut self, k: usize, lane: usize, figures: Figures) {
        self.kept[k][lane] = Some(figures);
    }

    /// The captions every lane has kept figures for, in time order, filled: their
    /// times and texts.
    pub fn due(&mut self) -> Vec<(f64, String)> {
        let mut out = Vec::new();
        while let Some(c) = self.captions.get(self.next) {
            let kept = &self.kept[self.next];
            if kept.iter().any(Option::is_none) {
                break;
            }
            let runs: Vec<(Mode, &Figures)> = self
                .modes
                .iter()
                .zip(kept.iter().flatten())
                .map(|(m, f)| (*m, f))
                .collect();
            let control = if self.control {
                kept.last().and_then(Option::as_ref)
            } else {
                None
            };
            out.push((c.t_s, fill(&c.text, &runs, control)));
            self.next += 1;
        }
        out
    }
}

/// `text` with its placeholders replaced by the figures of `runs` (and the control
/// run's); a `{` not closed on its line is text.
pub fn fill(text: &str, runs: &[(Mode, &Figures)], control: Option<&Figures>) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(open) = rest.find('{') {
        out.push_str(&rest[..open]);
        let after = &rest[open + 1..];
        match after.split_once('}') {
            Some((name, tail)) if !name.contains('\n') => {
                out.push_str(&value(name, runs, control));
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

/// Before a run's first pass has ended.
const NO_PASS: &str = "— (no pass has ended yet)";

fn shown(v: Option<f64>, digits: usize) -> String {
    v.map_or_else(|| NO_PASS.to_string(), |v| format!("{v:.digits$}"))
}

/// A placeholder's value: the run's, or each run's by name in a comparison.
fn value(name: &str, runs: &[(Mode, &Figures)], control: Option<&Figures>) -> String {
    match name {
        "control_rms_z_rel_um" => return shown(control.and_then(|c| c.rms_z_rel_um), 3),
        "control_mean_fn_n" => return shown(control.and_then(|c| c.mean_fn_n), 2),
        _ => {}
    }
    let one = |f: &Figures| -> String {
        let chips = f.chips.as_ref().filter(|c| c.grits > 0);
        match name {
            "pass" => f.pass.to_string(),
            "depth_um" => shown(f.depth_um, 3),
            "dominant_frequency_hz" => shown(f.dominant_frequency_hz, 1),
            "gain_per_pass" => shown(f.gain_per_pass, 3),
            "chatter_frequency_hz" => shown(f.chatter_frequency_hz, 1),
            "rms_z_rel_um" => shown(f.rms_z_rel_um, 3),
            "mean_fn_n" => shown(f.mean_fn_n, 2),
            "max_chip_thickness_um" => chips
                .and_then(|c| c.max("max_chip_thickness_um"))
                .map_or_else(|| "— (no grit has cut yet)".into(), |h| format!("{h:.4}")),
            "chipless_share" => chips
                .and_then(ChipStats::without_chip_share)
                .map_or_else(|| "—".into(), |c| format!("{:.0} %", 100.0 * c)),
            "beta" => f.beta.map_or_else(
                || "— (a compare run gives it)".into(),
                |b| format!("{b:.4}"),
            ),
            // `scene::validate` refuses any other name.
            other => format!("{{{other}}}"),
        }
    };
    match runs {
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

#[cfg(test)]
mod tests {
    use super::*;

    fn figures(pass: u32) -> Figures {
        Figures {
            pass,
            last_pass: Some(2),
            depth_um: Some(0.291),
            dominant_frequency_hz: Some(47.74),
            gain_per_pass: Some(1.1296),
            chatter_frequency_hz: Some(186.44),
            rms_z_rel_um: Some(0.1),
            mean_fn_n: Some(4.0),
            beta: None,
            chips: None,
        }
    }

    #[test]
    fn placeholders_quote_the_figures_kept() {
        let empty = Figures::default();
        assert_eq!(
            fill(
                "gain {gain_per_pass}, {not closed",
                &[(Mode::Conventional, &empty)],
                None
            ),
            "gain — (no pass has ended yet), {not closed"
        );
        let f = figures(3);
        assert_eq!(
            fill(
                "pass {pass}: ×{gain_per_pass} at {chatter_frequency_hz} Hz, rings at {dominant_frequency_hz} Hz, {depth_um} µm",
                &[(Mode::Conventional, &f)],
                None
            ),
            "pass 3: ×1.130 at 186.4 Hz, rings at 47.7 Hz, 0.291 µm"
        );
    }

    #[test]
    fn a_comparison_quotes_both_runs_and_one_beta() {
        let c = figures(1);
        let v = Figures {
            beta: Some(0.99961),
            ..figures(1)
        };
        let runs = [(Mode::Conventional, &c), (Mode::Vibratory, &v)];
        assert_eq!(fill("{pass}", &runs, None), "conventional 1, vibratory 1");
        assert_eq!(fill("β = {beta}", &runs, None), "β = 0.9996");
    }
}
