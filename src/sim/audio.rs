//! The sound of a run: the normal force's fluctuation as a 16-bit mono WAV at the
//! solver's step rate ([`rate_hz`]: 10 kHz at the paper's step), so that it plays in
//! real time (chatter, beating and the exciter can be heard; Rerun has no audio).
//!
//! The force is resampled onto a uniform grid (the solver's steps are not uniform at
//! breaking points), its jump at each pass start and at each event (a new depth or
//! wheel speed) taken out (a step the high-pass would turn into a click; each pass
//! keeps its own fluctuation), high-passed at [`HIGH_PASS_HZ`] to take away the
//! static force and the spark-out's slow fall, normalised so that the
//! [`LOUD_QUANTILE`] of its magnitude is at [`LOUD_LEVEL`] of full scale (the clicks
//! where contact is made or lost clip instead of making the rest inaudible), and
//! faded in over [`SEAM_S`], where the wheel first touches the work. [`Sound::looped`] plays each pass over and over for at least
//! [`LOOPED_PASS_S`], so that a pass of 0.15 s can be heard; each pass's level is in
//! [`Sound::passes`].

use std::path::Path;

use serde::Serialize;
use thiserror::Error;

use crate::sim::spectrum::{Peak, Spectrum};

/// Below this the fluctuation is not sound (the static force, the passes).
pub const HIGH_PASS_HZ: f64 = 20.0;
/// The magnitude that sets the level, as a quantile of all of them.
pub const LOUD_QUANTILE: f64 = 0.995;
/// Where that magnitude sits, as a share of full scale.
pub const LOUD_LEVEL: f64 = 0.8;

#[derive(Debug, Error)]
pub enum AudioError {
    #[error("cannot write the sound to {path}")]
    Write {
        path: String,
        #[source]
        source: hound::Error,
    },
    #[error("too few samples for a sound ({0}; at least 2 are needed)")]
    TooShort(usize),
}

/// The sound's sample rate for `scene`: one sample per solver step (the fixed step,
/// or the largest adaptive one), rounded to 1 Hz.
pub fn rate_hz(scene: &crate::scene::Scene) -> u32 {
    (1.0 / scene.solver.step_s)
        .round()
        .clamp(1.0, f64::from(u32::MAX)) as u32
}

/// The normal force of one run, sample after sample, with its passes.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ForceTrace {
    times_s: Vec<f64>,
    f_n: Vec<f64>,
    /// Where each pass starts: the sample's index and the pass.
    passes: Vec<(usize, u32)>,
    /// Where the force jumps: the sample's index and the jump (after − before), at
    /// each pass start and at each time sampled twice (a breaking point: an event).
    jumps: Vec<(usize, f64)>,
}

/// How loud a pass of a sound is and what it holds: over the pass, the RMS of the
/// force's fluctuation (N, high-passed) and of the samples, in decibels against full
/// scale, and the strongest lines of the fluctuation (amplitudes in N).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PassLevel {
    pub pass: u32,
    pub from_s: f64,
    pub to_s: f64,
    pub fluctuation_rms_n: f64,
    pub level_dbfs: f64,
    /// The [`LINES`] strongest lines from [`HIGH_PASS_HZ`] up to the spectra's
    /// [`SHOWN_TO_HZ`](crate::sim::spectrum::SHOWN_TO_HZ), strongest first.
    pub lines: Vec<Peak>,
}

/// How many of a pass's strongest lines are reported: what one hears (a hum and a
/// tone or ring above it).
pub const LINES: usize = 2;

/// A sound: its rate, its samples in −1..1 and each pass's level.
#[derive(Debug, Clone, PartialEq)]
pub struct Sound {
    pub rate_hz: u32,
    pub samples: Vec<f32>,
    pub passes: Vec<PassLevel>,
    /// Where each pass starts in the samples.
    starts: Vec<usize>,
}

/// A pass looped to at least this long in the looped sound (s).
pub const LOOPED_PASS_S: f64 = 1.5;
/// The crossfade at a loop's seam and the fade-in at the start (s): long enough to
/// hide the seam, short against the chatter's period of a few milliseconds.
const SEAM_S: f64 = 0.01;

impl ForceTrace {
    /// Takes in F_n at `t_s` in `pass` (times must not go back; a sample at the time
    /// of the last one replaces it, as the other side of a breaking point: a pass
    /// start or an event).
    pub fn push(&mut self, t_s: f64, f_n_n: f64, pass: u32) {
        let before = self.f_n.last().copied();
        let again = self.times_s.last().is_some_and(|&last| t_s <= last);
        if again {
            if let Some(f) = self.f_n.last_mut() {
                *f = f_n_n;
            }
        } else {
            self.times_s.push(t_s);
            self.f_n.push(f_n_n);
        }
        let at = self.f_n.len() - 1;
        let new_pass = self.passes.last().is_none_or(|p| p.1 != pass);
        if new_pass {
            self.passes.push((at, pass));
        }
        if let Some(b) = before.filter(|_| at > 0 && (again || new_pass)) {
            // Twice at one sample (an event on a pass start) adds up.
            match self.jumps.last_mut() {
                Some(last) if last.0 == at && again => last.1 += f_n_n - b,
                _ => self.jumps.push((at, f_n_n - b)),
            }
        }
    }

    pub fn len(&self) -> usize {
        self.times_s.len()
    }

    pub fn is_empty(&self) -> bool {
        self.times_s.is_empty()
    }

    /// The sound at `rate_hz`: resampled linearly, the force's jump at each pass start
    /// and event taken out (a step the high-pass would turn into a click; each pass
    /// keeps its own fluctuation), high-passed, normalised and faded in.
    pub fn sound(&self, rate_hz: u32) -> Result<Sound, AudioError> {
        let n = self.len();
        if n < 2 {
            return Err(AudioError::TooShort(n));
        }
        // The force made continuous: each jump taken out of what follows.
        let mut offset = 0.0;
        let mut next = 0;
        let continuous: Vec<f64> = self
            .f_n
            .iter()
            .enumerate()
            .map(|(i, f)| {
                while self.jumps.get(next).is_some_and(|j| j.0 <= i) {
                    offset += self.jumps[next].1;
                    next += 1;
                }
                f - offset
            })
            .collect();
        let (t0, t1) = (self.times_s[0], self.times_s[n - 1]);
        let dt = 1.0 / f64::from(rate_hz);
        let count = ((t1 - t0) / dt).floor() as usize + 1;
        let mut uniform = Vec::with_capacity(count);
        let mut j = 0;
        for i in 0..count {
            let t = t0 + i as f64 * dt;
            while j + 2 < n && self.times_s[j + 1] < t {
                j += 1;
            }
            let (ta, tb) = (self.times_s[j], self.times_s[j + 1]);
            let k = ((t - ta) / (tb - ta)).clamp(0.0, 1.0);
            uniform.push(continuous[j] + k * (continuous[j + 1] - continuous[j]));
        }
        let filtered = high_pass(&uniform, HIGH_PASS_HZ, f64::from(rate_hz));
        let mut samples = normalise(&filtered);
        let fade = ((SEAM_S * f64::from(rate_hz)) as usize).min(samples.len());
        for (i, s) in samples[..fade].iter_mut().enumerate() {
            let w = 0.5 - 0.5 * (std::f64::consts::PI * (i as f64 + 0.5) / fade as f64).cos();
            *s *= w as f32;
        }
        let index_of = |t: f64| (((t - t0) / dt).round().max(0.0) as usize).min(count);
        let mut starts: Vec<usize> = self
            .passes
            .iter()
            .map(|p| index_of(self.times_s[p.0]))
            .collect();
        starts.dedup();
        let passes = self
            .passes
            .iter()
            .zip(&starts)
            .enumerate()
            .map(|(k, (p, &from))| {
                let to = starts.get(k + 1).copied().unwrap_or(count);
                let rms = |x: &mut dyn Iterator<Item = f64>| {
                    let (sum, m) = x.fold((0.0, 0usize), |(s, m), v| (s + v * v, m + 1));
                    (sum / m.max(1) as f64).sqrt()
                };
                let level = rms(&mut samples[from..to].iter().map(|&v| f64::from(v)));
                let record_s = (to - from) as f64 / f64::from(rate_hz);
                let lines = Spectrum::of(&filtered[from..to], f64::from(rate_hz))
                    .map(|s| s.lines(HIGH_PASS_HZ, record_s, LINES))
                    .unwrap_or_default();
                PassLevel {
                    pass: p.1,
                    from_s: t0 + from as f64 * dt,
                    to_s: t0 + to as f64 * dt,
                    fluctuation_rms_n: rms(&mut filtered[from..to].iter().copied()),
                    level_dbfs: 20.0 * level.max(1e-12).log10(),
                    lines,
                }
            })
            .collect();
        Ok(Sound {
            rate_hz,
            samples,
            passes,
            starts,
        })
    }
}

impl Sound {
    /// The sound with each pass looped to at least [`LOOPED_PASS_S`], its seams
    /// crossfaded over [`SEAM_S`]; and how many times each pass plays.
    pub fn looped(&self) -> (Sound, usize) {
        let rate = f64::from(self.rate_hz);
        let seam = ((SEAM_S * rate) as usize).max(1);
        let shortest = self
            .starts
            .iter()
            .zip(self.starts.iter().skip(1).chain([&self.samples.len()]))
            .map(|(a, b)| b - a)
            .filter(|&len| len > 2 * seam)
            .min()
            .unwrap_or(self.samples.len());
        // A repeat after the first adds its length less the seam it shares.
        let period = shortest.saturating_sub(seam).max(1);
        let repeats = 1
            + (((LOOPED_PASS_S * rate - shortest as f64) / period as f64).ceil()).max(0.0) as usize;
        let mut samples = Vec::new();
        let mut starts = Vec::new();
        let mut passes = Vec::new();
        for (k, &from) in self.starts.iter().enumerate() {
            let to = self
                .starts
                .get(k + 1)
                .copied()
                .unwrap_or(self.samples.len());
            let part = &self.samples[from..to];
            starts.push(samples.len());
            for r in 0..repeats {
                let body = if part.len() > 2 * seam && r + 1 < repeats {
                    &part[..part.len() - seam]
                } else {
                    part
                };
                if r == 0 || part.len() <= 2 * seam {
                    samples.extend_from_slice(body);
                    continue;
                }
                // The end of the last repeat fades into the start of this one.
                let tail: Vec<f32> = part[part.len() - seam..].to_vec();
                for (i, (a, b)) in tail.iter().zip(&body[..seam]).enumerate() {
                    let w = (i as f32 + 0.5) / seam as f32;
                    samples.push(a * (1.0 - w) + b * w);
                }
                samples.extend_from_slice(&body[seam..]);
            }
            if let Some(level) = self.passes.get(k) {
                passes.push(PassLevel {
                    from_s: starts[k] as f64 / rate,
                    to_s: samples.len() as f64 / rate,
                    ..level.clone()
                });
            }
        }
        (
            Sound {
                rate_hz: self.rate_hz,
                samples,
                passes,
                starts,
            },
            repeats,
        )
    }

    /// Writes the sound as a 16-bit mono WAV.
    pub fn write(&self, path: &Path) -> Result<(), AudioError> {
        let failed = |source| AudioError::Write {
            path: path.display().to_string(),
            source,
        };
        let spec = hound::WavSpec {
            channels: 1,
            sample_rate: self.rate_hz,
            bits_per_sample: 16,
            sample_format: hound::SampleFormat::Int,
        };
        let mut writer = hound::WavWriter::create(path, spec).map_err(failed)?;
        for &s in &self.samples {
            let value = (f64::from(s) * f64::from(i16::MAX)).round() as i16;
            writer.write_sample(value).map_err(failed)?;
        }
        writer.finalize().map_err(failed)
    }

    /// Its length (s).
    pub fn duration_s(&self) -> f64 {
        self.samples.len() as f64 / f64::from(self.rate_hz)
    }
}

/// A second-order Butterworth high-pass (the bilinear transform's biquad, RBJ's
/// cookbook), started at rest on the first value so that the static force makes no
/// click at the start.
fn high_pass(x: &[f64], cutoff_hz: f64, rate_hz: f64) -> Vec<f64> {
    let w0 = std::f64::consts::TAU * cutoff_hz / rate_hz;
    let alpha = w0.sin() / std::f64::consts::SQRT_2;
    let cos = w0.cos();
    let a0 = 1.0 + alpha;
    let (b0, b1, b2) = (
        (1.0 + cos) / 2.0 / a0,
        -(1.0 + cos) / a0,
        (1.0 + cos) / 2.0 / a0,
    );
    let (a1, a2) = (-2.0 * cos / a0, (1.0 - alpha) / a0);
    let first = x.first().copied().unwrap_or(0.0);
    let (mut x1, mut x2, mut y1, mut y2) = (0.0, 0.0, 0.0, 0.0);
    x.iter()
        .map(|&v| {
            let v = v - first;
            let y = b0 * v + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2;
            (x2, x1, y2, y1) = (x1, v, y1, y);
            y
        })
        .collect()
}

/// Scales `x` so that its [`LOUD_QUANTILE`] magnitude is at [`LOUD_LEVEL`], clipping
/// beyond full scale; silence stays silence.
fn normalise(x: &[f64]) -> Vec<f32> {
    let mut magnitudes: Vec<f64> = x.iter().map(|v| v.abs()).collect();
    magnitudes.sort_by(f64::total_cmp);
    let loud = magnitudes
        .get(((magnitudes.len() as f64 - 1.0) * LOUD_QUANTILE).round() as usize)
        .copied()
        .unwrap_or(0.0);
    let gain = if loud > 0.0 { LOUD_LEVEL / loud } else { 0.0 };
    x.iter()
        .map(|v| (v * gain).clamp(-1.0, 1.0) as f32)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trace(f: impl Fn(f64) -> f64, rate_hz: f64, seconds: f64) -> ForceTrace {
        let mut t = ForceTrace::default();
        let n = (rate_hz * seconds) as usize;
        for i in 0..=n {
            let time = i as f64 / rate_hz;
            t.push(time, f(time), 0);
        }
        t
    }

    #[test]
    fn the_static_force_is_taken_away_and_a_tone_kept() {
        // 5 N static with 0.1 N at 180 Hz: the sound is the tone, at its level.
        let t = trace(
            |t| 5.0 + 0.1 * (std::f64::consts::TAU * 180.0 * t).sin(),
            10_000.0,
            1.0,
        );
        let sound = t.sound(10_000).expect("a sound");
        assert_eq!(sound.rate_hz, 10_000);
        assert_eq!(sound.samples.len(), 10_001);
        let late = &sound.samples[2000..];
        let peak = late.iter().fold(0.0f32, |m, s| m.max(s.abs()));
        let mean = late.iter().map(|&s| f64::from(s)).sum::<f64>() / late.len() as f64;
        assert!((f64::from(peak) - LOUD_LEVEL).abs() < 0.01, "peak {peak}");
        assert!(mean.abs() < 1e-3, "mean {mean}");
    }

    #[test]
    fn a_slow_staircase_is_below_the_cut_off() {
        // Steps of 1 N every 0.15 s (the passes) and nothing else: after each step's
        // transient the sound is quiet against a 180 Hz tone of a tenth of a newton.
        let steps = trace(|t| (t / 0.15).floor(), 10_000.0, 1.0);
        let filtered: Vec<f64> = {
            let u: Vec<f64> = steps.f_n.clone();
            high_pass(&u, HIGH_PASS_HZ, 10_000.0)
        };
        // 0.1 s after a step its response has died to a few per cent.
        let after = filtered[1500 + 1000];
        assert!(after.abs() < 0.05, "{after}");
    }

    /// The largest step from sample to sample.
    fn largest_step(sound: &Sound) -> f32 {
        sound
            .samples
            .windows(2)
            .map(|w| (w[1] - w[0]).abs())
            .fold(0.0f32, f32::max)
    }

    /// A jump of the force at each pass start makes no click: the largest step from
    /// sample to sample stays that of the tone, and each pass keeps its level.
    #[test]
    fn a_pass_starts_jump_makes_no_click() {
        let mut t = ForceTrace::default();
        let rate = 10_000.0;
        for pass in 0..4u32 {
            // Each pass its own static force, and a tone twice as loud as the last.
            let amplitude = 0.05 * f64::from(1 << pass);
            for i in 0..=1500 {
                let time = f64::from(pass) * 0.15 + f64::from(i) / rate;
                let tone = amplitude * (std::f64::consts::TAU * 180.0 * time).sin();
                t.push(time, 10.0 - 2.0 * f64::from(pass) + tone, pass);
            }
        }
        let sound = t.sound(10_000).expect("a sound");
        let largest_step = largest_step(&sound);
        // The loudest tone moves by 2π·180/10⁴ of its amplitude per sample.
        let tone_step = LOUD_LEVEL as f32 * (std::f32::consts::TAU * 180.0 / 10_000.0);
        assert!(
            largest_step < 1.2 * tone_step,
            "{largest_step} vs {tone_step}"
        );
        let levels: Vec<f64> = sound.passes.iter().map(|p| p.level_dbfs).collect();
        for w in levels.windows(2).skip(1) {
            assert!((w[1] - w[0] - 6.02).abs() < 0.5, "{levels:?}");
        }
        let (looped, repeats) = sound.looped();
        assert_eq!(repeats, 11);
        for p in &looped.passes {
            let long = p.to_s - p.from_s;
            assert!(
                (LOOPED_PASS_S..LOOPED_PASS_S + 0.15).contains(&long),
                "{p:?}"
            );
        }
    }

    /// A jump of the force at an event inside a pass (sampled twice at its time, as
    /// the solver lands on it) makes no click either, and the sound fades in from
    /// silence instead of starting on a loud sample.
    #[test]
    fn an_events_jump_makes_no_click_and_the_sound_fades_in() {
        let mut t = ForceTrace::default();
        let rate = 10_000.0;
        let tone = |time: f64| 0.1 * (std::f64::consts::TAU * 180.0 * time).sin();
        for i in 0..=3000 {
            let time = f64::from(i) / rate;
            if i == 1500 {
                t.push(time, 10.0 + tone(time), 0);
            }
            let level = if i < 1500 { 10.0 } else { 14.0 };
            t.push(time, level + tone(time), 0);
        }
        let sound = t.sound(10_000).expect("a sound");
        let largest_step = largest_step(&sound);
        let tone_step = LOUD_LEVEL as f32 * (std::f32::consts::TAU * 180.0 / 10_000.0);
        assert!(
            largest_step < 1.2 * tone_step,
            "{largest_step} vs {tone_step}"
        );
        assert!(sound.samples[0].abs() < 1e-3, "{}", sound.samples[0]);
        let fade = (SEAM_S * rate) as usize;
        let peak = |s: &[f32]| s.iter().fold(0.0f32, |m, v| m.max(v.abs()));
        assert!(peak(&sound.samples[..fade / 4]) < 0.2 * peak(&sound.samples[fade..]));
    }

    #[test]
    fn too_few_samples_are_refused() {
        let mut t = ForceTrace::default();
        t.push(0.0, 1.0, 0);
        assert!(matches!(t.sound(10_000), Err(AudioError::TooShort(1))));
    }
}
