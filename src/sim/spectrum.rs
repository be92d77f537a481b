//! Amplitude spectra of a run's signals (the relative z motion and the normal force),
//! over each pass and over a sliding window of a live run: what a run rings at, set
//! beside what the stability analysis predicts.
//!
//! The samples come at the solver's steps, which are not evenly spaced (breaking
//! points, contact events, pass starts), so they are first resampled onto an even
//! grid at [`RATE_HZ`] by linear interpolation. A record is then detrended (its
//! least-squares line removed: the static deflection and the spark-out's slow fall),
//! Hann-windowed and zero-padded to at least [`PAD`] times its length, and transformed
//! with `rustfft`. Amplitudes are scaled so that a sinusoid `A·sin(2πft)` shows `A` at
//! f. The peak is refined between bins by fitting a parabola to the logarithm of the
//! three largest bins, which for a Hann window zero-padded fourfold locates a
//! sinusoid's frequency to a few thousandths of a bin (test).

use std::collections::VecDeque;

use rustfft::FftPlanner;
use rustfft::num_complex::Complex;
use serde::{Deserialize, Serialize};

/// The even grid signals are resampled onto: 4 kHz, well above twice the fastest
/// motion of interest (the machine's modes lie below 700 Hz).
pub const RATE_HZ: f64 = 4000.0;
/// Zero padding: the transform is at least this many times longer than the record.
pub const PAD: usize = 4;
/// The dominant frequency is sought above this (the spark-out's drift lies below).
pub const DOMINANT_FROM_HZ: f64 = 5.0;
/// Spectra are kept and shown up to this frequency: the chatter of the shipped
/// scenes lies at 150–300 Hz, the exciters at 100–300 Hz.
pub const SHOWN_TO_HZ: f64 = 600.0;
/// The longest record a spectrum is taken of (about 16 s at [`RATE_HZ`]): a pass
/// longer than that is analysed over its last part, so that memory and the
/// transform stay bounded.
pub const MAX_RECORD: usize = 1 << 16;

/// An amplitude spectrum from 0 Hz in steps of `bin_hz`, up to [`SHOWN_TO_HZ`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Spectrum {
    pub bin_hz: f64,
    /// Amplitude of a sinusoid at each bin, in the signal's unit.
    pub amplitude: Vec<f64>,
}

/// A line more than 60 dB below the strongest is not one of [`Spectrum::lines`]:
/// beside the strongest it is not heard, and detrending a record leaves content at
/// that level (test).
pub const LINE_FLOOR: f64 = 1e-3;

/// The largest line of a spectrum, interpolated between bins.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Peak {
    pub frequency_hz: f64,
    pub amplitude: f64,
}

impl Spectrum {
    /// The spectrum of `values`, sampled evenly at `rate_hz`; `None` for fewer than
    /// four values.
    pub fn of(values: &[f64], rate_hz: f64) -> Option<Spectrum> {
        let n = values.len();
        if n < 4 {
            return None;
        }
        let detrended = detrend(values);
        let window: Vec<f64> = (0..n)
            .map(|i| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / (n - 1) as f64).cos())
            .collect();
        let gain: f64 = window.iter().sum();
        let len = (PAD * n).next_power_of_two();
        let mut buffer: Vec<Complex<f64>> = detrended
            .iter()
            .zip(&window)
            .map(|(v, w)| Complex::new(v * w, 0.0))
            .chain(std::iter::repeat(Complex::new(0.0, 0.0)))
            .take(len)
            .collect();
        FftPlanner::new().plan_fft_forward(len).process(&mut buffer);
        let bin_hz = rate_hz / len as f64;
        let bins = ((SHOWN_TO_HZ / bin_hz).floor() as usize + 1).min(len / 2 + 1);
        Some(Spectrum {
            bin_hz,
            amplitude: buffer[..bins]
                .iter()
                .map(|c| 2.0 * c.norm() / gain)
                .collect(),
        })
    }

    /// The frequency of every bin.
    pub fn frequencies_hz(&self) -> impl Iterator<Item = f64> + '_ {
        (0..self.amplitude.len()).map(|k| k as f64 * self.bin_hz)
    }

    /// The largest line above `from_hz`, interpolated between bins; `None` if the
    /// spectrum holds nothing there (a signal that is a straight line).
    pub fn peak_above(&self, from_hz: f64) -> Option<Peak> {
        let first = (from_hz / self.bin_hz).ceil() as usize;
        let (k, _) = self
            .amplitude
            .iter()
            .enumerate()
            .skip(first.max(1))
            .max_by(|x, y| x.1.total_cmp(y.1))?;
        self.refined(k)
    }

    /// The `count` strongest lines above `from_hz` of a spectrum taken over
    /// `record_s`, strongest first, each interpolated between bins. A line is a local
    /// maximum that a stronger line's Hann window cannot explain: not within its main
    /// lobe (2/`record_s`), and above twice the envelope of its side lobes,
    /// 1/(π·d·(d² − 1)) of its amplitude at d record-lengths⁻¹ away (Harris 1978,
    /// "On the use of windows for harmonic analysis with the DFT", Proc. IEEE 66), nor
    /// below [`LINE_FLOOR`] of the strongest.
    pub fn lines(&self, from_hz: f64, record_s: f64, count: usize) -> Vec<Peak> {
        let a = &self.amplitude;
        let first = ((from_hz / self.bin_hz).ceil() as usize).max(1);
        let mut maxima: Vec<usize> = (first..a.len().saturating_sub(1))
            .filter(|&k| a[k] > a[k - 1] && a[k] >= a[k + 1])
            .collect();
        maxima.sort_by(|&x, &y| a[y].total_cmp(&a[x]));
        let mut lines: Vec<Peak> = Vec::new();
        for k in maxima {
            if lines.len() == count {
                break;
            }
            let Some(peak) = self.refined(k) else {
                continue;
            };
            let own = |l: &Peak| {
                let d = (l.frequency_hz - peak.frequency_hz).abs() * record_s;
                d > 2.0
                    && peak.amplitude
                        > 2.0 * l.amplitude / (std::f64::consts::PI * d * (d * d - 1.0))
            };
            let audible = lines
                .first()
                .is_none_or(|s| peak.amplitude > LINE_FLOOR * s.amplitude);
            if audible && lines.iter().all(own) {
                lines.push(peak);
            }
        }
        lines
    }

    /// The line whose top is bin `k`; `None` where the spectrum holds nothing.
    fn refined(&self, k: usize) -> Option<Peak> {
        let a = &self.amplitude;
        let top = a[k];
        if top.is_nan() || top <= 0.0 {
            return None;
        }
        // The parabola through the logarithms of the three bins around the top: its
        // vertex is the line's frequency and its height the line's amplitude.
        let left = k.checked_sub(1).and_then(|j| a.get(j));
        let (offset, log_amplitude) = match (left, a.get(k + 1)) {
            (Some(&l), Some(&r)) if l > 0.0 && r > 0.0 => {
                let (l, c, r) = (l.ln(), top.ln(), r.ln());
                let curvature = l - 2.0 * c + r;
                if curvature < 0.0 {
                    let p = (0.5 * (l - r) / curvature).clamp(-0.5, 0.5);
                    (p, c - 0.25 * (l - r) * p)
                } else {
                    (0.0, c)
                }
            }
            _ => (0.0, top.ln()),
        };
        Some(Peak {
            frequency_hz: (k as f64 + offset) * self.bin_hz,
            amplitude: log_amplitude.exp(),
        })
    }
}

/// `values` less their least-squares line.
fn detrend(values: &[f64]) -> Vec<f64> {
    let n = values.len() as f64;
    let mean_i = 0.5 * (n - 1.0);
    let mean_v = values.iter().sum::<f64>() / n;
    let (sxy, sxx) = values
        .iter()
        .enumerate()
        .fold((0.0, 0.0), |(sxy, sxx), (i, v)| {
            let di = i as f64 - mean_i;
            (sxy + di * (v - mean_v), sxx + di * di)
        });
    let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    values
        .iter()
        .enumerate()
        .map(|(i, v)| v - mean_v - slope * (i as f64 - mean_i))
        .collect()
}

/// The two signals whose spectra are taken: the relative z motion (µm) and the
/// normal force (N), and the relative motion itself on the even grid (for
/// [`line_amplitude`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Spectra {
    pub z_rel_um: Spectrum,
    pub f_n_n: Spectrum,
    /// z_rel (µm) at [`RATE_HZ`] over the record.
    #[serde(skip)]
    pub z_rel_record_um: Vec<f64>,
}

/// The amplitude of the line at `f_hz` in `values` (evenly sampled at `rate_hz`): a
/// least-squares fit over the whole record, without a window, of a constant, a trend
/// and the line. Over a pass it is what one characteristic root contributes, which
/// grows from pass to pass by the root's multiplier, and lines a whole number of
/// cycles per record away do not leak into it; a Hann window's peak mixes in the
/// roots 1/τ_p on either side (docs/model.md §8.8). `None` for too few points.
pub fn line_amplitude(values: &[f64], rate_hz: f64, f_hz: f64) -> Option<f64> {
    let n = values.len();
    let lines = [f_hz];
    let unknowns = 2 + 2 * lines.len();
    if n < 2 * unknowns {
        return None;
    }
    let mid = 0.5 * (n as f64 - 1.0);
    let column = |j: usize, i: usize| -> f64 {
        let t = (i as f64 - mid) / rate_hz;
        match j {
            0 => 1.0,
            1 => t,
            _ => {
                let phase = std::f64::consts::TAU * lines[(j - 2) / 2] * t;
                if j.is_multiple_of(2) {
                    phase.cos()
                } else {
                    phase.sin()
                }
            }
        }
    };
    let a = nalgebra::DMatrix::from_fn(n, unknowns, |i, j| column(j, i));
    let b = nalgebra::DVector::from_column_slice(values);
    let normal = a.transpose() * &a;
    let x = normal.cholesky()?.solve(&(a.transpose() * b));
    Some(x[2].hypot(x[3]))
}

impl Spectra {
    /// The dominant frequency of the relative z motion above [`DOMINANT_FROM_HZ`].
    pub fn dominant(&self) -> Option<Peak> {
        self.z_rel_um.peak_above(DOMINANT_FROM_HZ)
    }
}

/// Samples of (z_rel, F_n) at uneven times, resampled onto the even grid
/// `t0 + k/RATE_HZ` by linear interpolation, keeping the last [`MAX_RECORD`] (or
/// `capacity`) points.
#[derive(Debug, Clone)]
pub struct Record {
    capacity: usize,
    /// The grid's origin and the next grid point's index.
    t0_s: f64,
    next: u64,
    last: Option<(f64, [f64; 2])>,
    values: VecDeque<[f64; 2]>,
}

impl Record {
    /// A record of at most `capacity` grid points (clamped to [`MAX_RECORD`]).
    pub fn new(capacity: usize) -> Self {
        Self {
            capacity: capacity.clamp(4, MAX_RECORD),
            t0_s: 0.0,
            next: 0,
            last: None,
            values: VecDeque::new(),
        }
    }

    /// Adds the sample `(z_rel (µm), F_n (N))` at `t_s`; samples come in time order,
    /// and one at the time of the last (the other side of a jump) replaces it.
    pub fn push(&mut self, t_s: f64, v: [f64; 2]) {
        let Some((ta, va)) = self.last else {
            self.t0_s = t_s;
            self.next = 0;
            self.last = Some((t_s, v));
            return;
        };
        loop {
            let t = self.t0_s + self.next as f64 / RATE_HZ;
            if t > t_s {
                break;
            }
            let w = if t_s > ta { (t - ta) / (t_s - ta) } else { 1.0 };
            let w = w.clamp(0.0, 1.0);
            self.values
                .push_back([va[0] + w * (v[0] - va[0]), va[1] + w * (v[1] - va[1])]);
            if self.values.len() > self.capacity {
                self.values.pop_front();
            }
            self.next += 1;
        }
        self.last = Some((t_s, v));
    }

    /// The most grid points held.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Grid points held.
    pub fn len(&self) -> usize {
        self.values.len()
    }

    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// Whether a sample has come in.
    pub fn is_started(&self) -> bool {
        self.last.is_some()
    }

    /// The spectra of the points held; `None` for fewer than four.
    pub fn spectra(&self) -> Option<Spectra> {
        let channel = |i: usize| -> Vec<f64> { self.values.iter().map(|v| v[i]).collect() };
        let z_rel = channel(0);
        Some(Spectra {
            z_rel_um: Spectrum::of(&z_rel, RATE_HZ)?,
            f_n_n: Spectrum::of(&channel(1), RATE_HZ)?,
            z_rel_record_um: z_rel,
        })
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn sine(f_hz: f64, amplitude: f64, seconds: f64) -> Vec<f64> {
        let n = (seconds * RATE_HZ) as usize;
        (0..n)
            .map(|i| amplitude * (2.0 * std::f64::consts::PI * f_hz * i as f64 / RATE_HZ).sin())
            .collect()
    }

    /// Two lines 16 dB apart are both found, strongest first, at their frequencies and
    /// amplitudes; a lone line's side lobes are not taken for lines of their own.
    #[test]
    fn the_strongest_lines_are_lines_and_not_side_lobes() {
        let hum_and_ring: Vec<f64> = sine(47.7, 0.6, 0.15)
            .iter()
            .zip(sine(286.0, 0.1, 0.15))
            .map(|(a, b)| a + b)
            .collect();
        let lines = Spectrum::of(&hum_and_ring, RATE_HZ)
            .unwrap()
            .lines(20.0, 0.15, 2);
        assert_eq!(lines.len(), 2, "{lines:?}");
        for (line, (f, a)) in lines.iter().zip([(47.7, 0.6), (286.0, 0.1)]) {
            assert!((line.frequency_hz - f).abs() < 0.1, "{lines:?}");
            assert!((line.amplitude / a - 1.0).abs() < 0.02, "{lines:?}");
        }
        let lone = Spectrum::of(&sine(140.0, 1.0, 0.15), RATE_HZ)
            .unwrap()
            .lines(20.0, 0.15, 2);
        assert_eq!(lone.len(), 1, "a side lobe taken for a line: {lone:?}");
    }

    /// A sinusoid between bins, on a ramp and an offset, is found at its frequency
    /// within a hundredth of a bin and at its amplitude within 1 % (the
    /// interpolated top; a bin's own amplitude can be up to 1 % low with fourfold
    /// padding).
    #[test]
    fn a_sinusoid_on_a_ramp_is_found_at_its_frequency_and_amplitude() {
        for f in [47.7, 140.0, 186.31, 285.2] {
            let values: Vec<f64> = sine(f, 0.3, 0.15)
                .iter()
                .enumerate()
                .map(|(i, v)| v + 4.5 - 2.0 * i as f64 / RATE_HZ)
                .collect();
            let s = Spectrum::of(&values, RATE_HZ).unwrap();
            let p = s.peak_above(DOMINANT_FROM_HZ).unwrap();
            assert!(
                (p.frequency_hz - f).abs() < 0.01 * s.bin_hz,
                "{f} Hz found at {} (bin {} Hz)",
                p.frequency_hz,
                s.bin_hz
            );
            assert!(
                (p.amplitude / 0.3 - 1.0).abs() < 0.01,
                "{f} Hz: amplitude {}",
                p.amplitude
            );
        }
    }

    /// Resampling uneven samples of a smooth signal keeps it: the record holds the
    /// signal at the grid's times to the linear interpolation's error.
    #[test]
    fn uneven_samples_are_resampled_onto_the_grid() {
        let f = |t: f64| (2.0 * std::f64::consts::PI * 100.0 * t).sin();
        let mut r = Record::new(1000);
        let mut t = 0.0;
        let mut k = 0u32;
        while t < 0.1 {
            r.push(t, [f(t), 2.0 * f(t)]);
            // Steps of 0.7, 1.0 and 0.3 × 1e-4 s, with a repeated time now and then.
            t += [0.7e-4, 1.0e-4, 0.3e-4][(k % 3) as usize];
            if k.is_multiple_of(7) {
                r.push(t, [f(t), 2.0 * f(t)]);
            }
            k += 1;
        }
        assert!(r.len() >= (0.1 * RATE_HZ) as usize, "{} points", r.len());
        for (i, v) in r.values.iter().enumerate() {
            let t = i as f64 / RATE_HZ;
            assert!((v[0] - f(t)).abs() < 5e-4, "at {t}: {} vs {}", v[0], f(t));
            assert!((v[1] - 2.0 * v[0]).abs() < 1e-12);
        }
        let p = r.spectra().unwrap().dominant().unwrap();
        assert!((p.frequency_hz - 100.0).abs() < 0.05, "{p:?}");
    }

    /// The line fit finds a sinusoid's amplitude on a trend, beside a line three times
    /// stronger one root spacing (one cycle per record) away, which a Hann window's
    /// peak would mix in by a quarter.
    #[test]
    fn the_line_fit_reads_one_line_beside_its_neighbour() {
        let n = (0.15 * RATE_HZ) as usize;
        let record = n as f64 / RATE_HZ;
        let values: Vec<f64> = (0..n)
            .map(|i| {
                let t = i as f64 / RATE_HZ;
                0.05 * (std::f64::consts::TAU * 186.5 * t + 0.3).sin()
                    + 0.15 * (std::f64::consts::TAU * (186.5 + 1.0 / record) * t).sin()
                    + 3.0
                    - 2.0 * t
            })
            .collect();
        let a = line_amplitude(&values, RATE_HZ, 186.5).unwrap();
        assert!((a / 0.05 - 1.0).abs() < 0.01, "{a}");
        let hann = Spectrum::of(&values, RATE_HZ).unwrap();
        let k = (186.5 / hann.bin_hz).round() as usize;
        assert!(
            (hann.amplitude[k] / 0.05 - 1.0).abs() > 0.2,
            "{}",
            hann.amplitude[k]
        );
    }

    /// A record keeps only its last `capacity` points.
    #[test]
    fn a_record_keeps_its_last_points() {
        let mut r = Record::new(10);
        for i in 0..100 {
            r.push(f64::from(i) / RATE_HZ, [f64::from(i), 0.0]);
        }
        assert_eq!(r.len(), 10);
        assert_eq!(r.values.front().unwrap()[0], 90.0);
    }
}
