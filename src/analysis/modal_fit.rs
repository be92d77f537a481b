//! Modes from a measured frequency response (docs/model.md §2a, "From a measured
//! FRF"): a receptance `H(iω)` in m/N, as `frf --relative --csv` writes it or as
//! modal-test software exports it (the Universal File Format's dataset 58), fitted
//! by least-squares rational fraction polynomials (Richardson & Formenti, *Parameter
//! estimation from frequency response measurements using rational fraction
//! polynomials*, 1st IMAC, 1982) with Sanathanan–Koerner reweighting, and the modes'
//! residues by linear least squares on the fitted poles.
//!
//! Each mode r is a pair of poles λ_r, λ̄_r = −ζ_r·ω_r ± i·ω_r·√(1 − ζ_r²) with
//! residues R_r, R̄_r; a real mode of stiffness k_r (receptance
//! `1/(k_r·(1 − (ω/ω_r)² + 2iζ_r·ω/ω_r))`) has `R_r = ω_r²/(2i·ω_d,r·k_r)`, which
//! gives k_r back.

use std::f64::consts::PI;

use nalgebra::{Complex, DMatrix, DVector};
use serde::Serialize;
use thiserror::Error;

type C64 = Complex<f64>;

#[derive(Debug, Clone, Error, PartialEq)]
pub enum FitError {
    #[error("line {line}: {message}")]
    Data { line: usize, message: String },
    #[error("{0}")]
    Format(String),
    #[error("{points} points cannot fit {modes} mode(s): give at least {needed}")]
    TooFewPoints {
        points: usize,
        modes: usize,
        needed: usize,
    },
    #[error("the number of modes must be 1 to {max}, got {modes}")]
    Modes { modes: usize, max: usize },
    #[error(
        "the fit found {found} damped mode(s) in the band where {asked} were asked for: fit fewer modes, or a band that holds them"
    )]
    Poles { found: usize, asked: usize },
    #[error("the least-squares problem is singular (are the frequencies distinct?)")]
    Singular,
}

/// The most modes one fit takes (the polynomials' degree is twice that).
pub const MAX_MODES: usize = 8;
/// Sanathanan–Koerner iterations: the weights 1/|D| of the last denominator undo
/// Levy's bias towards high frequencies; the poles settle in a few.
const ITERATIONS: usize = 20;

/// A measured (or computed) receptance.
#[derive(Debug, Clone, PartialEq)]
pub struct FrfData {
    pub freq_hz: Vec<f64>,
    /// H(iω) (m/N).
    pub h_m_per_n: Vec<C64>,
}

/// One fitted mode.
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct FittedMode {
    /// Undamped natural frequency |λ|/2π.
    pub frequency_hz: f64,
    /// −Re λ / |λ|.
    pub damping_ratio: f64,
    /// `ω²/(2·ω_d·|R|)`: the stiffness of the real mode of the same residue modulus.
    pub stiffness_n_per_m: f64,
    /// arg R + 90°: 0 for a real mode of positive stiffness, ±180° for one of
    /// negative stiffness (a cross receptance's anti-phase mode); other values say how
    /// far the residue is from a real mode's.
    pub residue_phase_deg: f64,
}

/// The fit and how well it matches.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Fit {
    /// By ascending frequency.
    pub modes: Vec<FittedMode>,
    /// RMS of |H_fit − H| over the points, relative to the largest |H|.
    pub misfit: f64,
    /// The fit at the data's frequencies (m/N).
    #[serde(skip)]
    pub fitted_m_per_n: Vec<C64>,
}

/// Fits `modes` modes to `data`.
pub fn fit(data: &FrfData, modes: usize) -> Result<Fit, FitError> {
    if modes == 0 || modes > MAX_MODES {
        return Err(FitError::Modes {
            modes,
            max: MAX_MODES,
        });
    }
    let points = data.freq_hz.len();
    // 4n real unknowns from two equations per point, with room to spare.
    let needed = 4 * modes + 2;
    if points < needed {
        return Err(FitError::TooFewPoints {
            points,
            modes,
            needed,
        });
    }
    let w_scale = data.freq_hz.iter().fold(0.0f64, |a, &f| a.max(f)) * 2.0 * PI;
    let h_scale = data.h_m_per_n.iter().fold(0.0f64, |a, h| a.max(h.norm()));
    if !(w_scale > 0.0 && h_scale > 0.0 && h_scale.is_finite()) {
        return Err(FitError::Format(
            "the receptance is zero or not finite everywhere".into(),
        ));
    }
    let s: Vec<C64> = data
        .freq_hz
        .iter()
        .map(|&f| C64::new(0.0, 2.0 * PI * f / w_scale))
        .collect();
    let h: Vec<C64> = data.h_m_per_n.iter().map(|&x| x / h_scale).collect();
    let denominator = rational_fraction(&s, &h, modes)?;
    let poles: Vec<C64> = polynomial_roots(&denominator)
        .into_iter()
        .filter(|p| p.im > 0.0 && p.re < 0.0)
        .collect();
    if poles.len() < modes {
        return Err(FitError::Poles {
            found: poles.len(),
            asked: modes,
        });
    }
    let residues = residues(&s, &h, &poles)?;
    let fitted: Vec<C64> = s
        .iter()
        .map(|&sk| pole_sum(sk, &poles, &residues) * h_scale)
        .collect();
    let misfit = (fitted
        .iter()
        .zip(&data.h_m_per_n)
        .map(|(a, b)| (a - b).norm_sqr())
        .sum::<f64>()
        / points as f64)
        .sqrt()
        / h_scale;
    let mut found: Vec<FittedMode> = poles
        .iter()
        .zip(&residues)
        .map(|(&p, &r)| {
            // Back to rad/s and m/N: λ = p·ω_s, R = r·h_s·ω_s.
            let (lambda, residue) = (p * w_scale, r * h_scale * w_scale);
            let omega = lambda.norm();
            let omega_d = lambda.im;
            FittedMode {
                frequency_hz: omega / (2.0 * PI),
                damping_ratio: -lambda.re / omega,
                stiffness_n_per_m: omega * omega / (2.0 * omega_d * residue.norm()),
                residue_phase_deg: wrap_deg(residue.arg().to_degrees() + 90.0),
            }
        })
        .collect();
    found.sort_by(|a, b| a.frequency_hz.total_cmp(&b.frequency_hz));
    Ok(Fit {
        modes: found,
        misfit,
        fitted_m_per_n: fitted,
    })
}

fn wrap_deg(d: f64) -> f64 {
    let w = (d + 180.0).rem_euclid(360.0) - 180.0;
    if w == -180.0 { 180.0 } else { w }
}

/// Σ R/(s − λ) + R̄/(s − λ̄).
fn pole_sum(s: C64, poles: &[C64], residues: &[C64]) -> C64 {
    poles
        .iter()
        .zip(residues)
        .map(|(&p, &r)| r / (s - p) + r.conj() / (s - p.conj()))
        .sum()
}

/// The monic denominator `D(s) = s^{2n} + Σ a_j s^j` (coefficients a_0 … a_{2n−1})
/// of the fit `N/D` to `h` at `s` (normalised): Levy's linearised least squares
/// `N(s_k) − h_k·(D(s_k) − s_k^{2n}) = h_k·s_k^{2n}`, reweighted by 1/|D(s_k)| of
/// the last iteration (Sanathanan–Koerner).
fn rational_fraction(s: &[C64], h: &[C64], modes: usize) -> Result<Vec<f64>, FitError> {
    let order = 2 * modes;
    let unknowns = 2 * order;
    let mut a = vec![0.0; order];
    let mut weights = vec![1.0; s.len()];
    for _ in 0..ITERATIONS {
        let mut m = DMatrix::<f64>::zeros(2 * s.len(), unknowns);
        let mut rhs = DVector::<f64>::zeros(2 * s.len());
        for (k, (&sk, &hk)) in s.iter().zip(h).enumerate() {
            let w = weights[k];
            let mut power = C64::new(1.0, 0.0);
            for j in 0..order {
                // N's coefficient b_j, and D's a_j.
                let (nb, da) = (power * w, -hk * power * w);
                m[(2 * k, j)] = nb.re;
                m[(2 * k + 1, j)] = nb.im;
                m[(2 * k, order + j)] = da.re;
                m[(2 * k + 1, order + j)] = da.im;
                power *= sk;
            }
            let r = hk * power * w;
            rhs[2 * k] = r.re;
            rhs[2 * k + 1] = r.im;
        }
        let x = least_squares(m, &rhs)?;
        let next: Vec<f64> = x.iter().skip(order).copied().collect();
        let settled = next
            .iter()
            .zip(&a)
            .all(|(n, o)| (n - o).abs() <= 1e-12 * n.abs().max(1.0));
        a = next;
        for (k, &sk) in s.iter().enumerate() {
            let d = evaluate_monic(&a, sk);
            weights[k] = 1.0 / d.norm().max(f64::MIN_POSITIVE);
        }
        if settled {
            break;
        }
    }
    Ok(a)
}

fn evaluate_monic(a: &[f64], s: C64) -> C64 {
    a.iter()
        .rev()
        .fold(C64::new(1.0, 0.0), |acc, &c| acc * s + c)
}

/// The roots of `s^n + Σ a_j s^j`: the eigenvalues of its companion matrix.
fn polynomial_roots(a: &[f64]) -> Vec<C64> {
    let n = a.len();
    let mut companion = DMatrix::<f64>::zeros(n, n);
    for i in 1..n {
        companion[(i, i - 1)] = 1.0;
    }
    for (i, &c) in a.iter().enumerate() {
        companion[(i, n - 1)] = -c;
    }
    companion.complex_eigenvalues().iter().copied().collect()
}

/// The residues R_r of the poles (normalised), by linear least squares on
/// `h = Σ R/(s − λ) + R̄/(s − λ̄)` with Re R and Im R the real unknowns.
fn residues(s: &[C64], h: &[C64], poles: &[C64]) -> Result<Vec<C64>, FitError> {
    let n = poles.len();
    let mut m = DMatrix::<f64>::zeros(2 * s.len(), 2 * n);
    let mut rhs = DVector::<f64>::zeros(2 * s.len());
    for (k, (&sk, &hk)) in s.iter().zip(h).enumerate() {
        for (r, &p) in poles.iter().enumerate() {
            let (a, b) = (1.0 / (sk - p), 1.0 / (sk - p.conj()));
            let re_part = a + b;
            let im_part = C64::i() * (a - b);
            m[(2 * k, 2 * r)] = re_part.re;
            m[(2 * k + 1, 2 * r)] = re_part.im;
            m[(2 * k, 2 * r + 1)] = im_part.re;
            m[(2 * k + 1, 2 * r + 1)] = im_part.im;
        }
        rhs[2 * k] = hk.re;
        rhs[2 * k + 1] = hk.im;
    }
    let x = least_squares(m, &rhs)?;
    Ok((0..n).map(|r| C64::new(x[2 * r], x[2 * r + 1])).collect())
}

/// The least-squares solution of `m·x = rhs`, columns scaled to unit length first
/// (the powers of s span many decades).
fn least_squares(mut m: DMatrix<f64>, rhs: &DVector<f64>) -> Result<DVector<f64>, FitError> {
    let scales: Vec<f64> = m
        .column_iter()
        .map(|c| {
            let n = c.norm();
            if n > 0.0 { 1.0 / n } else { 1.0 }
        })
        .collect();
    for (j, &sc) in scales.iter().enumerate() {
        m.column_mut(j).scale_mut(sc);
    }
    let x = m
        .svd(true, true)
        .solve(rhs, 1e-14)
        .map_err(|_| FitError::Singular)?;
    if x.iter().any(|v| !v.is_finite()) {
        return Err(FitError::Singular);
    }
    Ok(DVector::from_iterator(
        x.len(),
        x.iter().zip(&scales).map(|(v, sc)| v * sc),
    ))
}

/// Which receptance of a `frf --relative` table to read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Term {
    Xx,
    Zz,
}

impl Term {
    pub fn name(self) -> &'static str {
        match self {
            Term::Xx => "xx",
            Term::Zz => "zz",
        }
    }
}

/// Reads a CSV receptance: a header, then rows. The columns are found by name — the
/// `frf --relative` table's `{term}_re_m_per_n` and `{term}_im_m_per_n` — or, in a
/// table of three columns, are frequency (Hz), real and imaginary part (m/N) in that
/// order. Lines starting with `#` are comments.
pub fn parse_csv(text: &str, term: Term) -> Result<FrfData, FitError> {
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
    let (_, header) = lines
        .next()
        .ok_or_else(|| FitError::Format("the file holds no table".into()))?;
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    let find = |suffix: &str| {
        names
            .iter()
            .position(|n| *n == format!("{}_{suffix}", term.name()))
    };
    let (re, im) = match (find("re_m_per_n"), find("im_m_per_n")) {
        (Some(re), Some(im)) => (re, im),
        _ if names.len() == 3 => (1, 2),
        _ => {
            return Err(FitError::Format(format!(
                "the header names neither {t}_re_m_per_n and {t}_im_m_per_n (a `frf --relative` table) nor three columns (frequency in Hz, real and imaginary part in m/N): «{}»",
                header.chars().take(120).collect::<String>(),
                t = term.name()
            )));
        }
    };
    let mut data = FrfData {
        freq_hz: Vec::new(),
        h_m_per_n: Vec::new(),
    };
    for (i, line) in lines {
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        let number = |col: usize| -> Result<f64, FitError> {
            let field = fields.get(col).ok_or_else(|| FitError::Data {
                line: i + 1,
                message: format!("{} columns, the header has {}", fields.len(), names.len()),
            })?;
            field
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| FitError::Data {
                    line: i + 1,
                    message: format!(
                        "«{}» is not a finite number",
                        field.chars().take(40).collect::<String>()
                    ),
                })
        };
        push_point(&mut data, number(0)?, number(re)?, number(im)?, i + 1)?;
    }
    Ok(data)
}

fn push_point(data: &mut FrfData, f: f64, re: f64, im: f64, line: usize) -> Result<(), FitError> {
    if f <= 0.0 {
        return Err(FitError::Data {
            line,
            message: format!("frequency {f} Hz: frequencies must be positive"),
        });
    }
    if data.freq_hz.last().is_some_and(|&last| f <= last) {
        return Err(FitError::Data {
            line,
            message: format!("frequency {f} Hz: frequencies must rise from row to row"),
        });
    }
    data.freq_hz.push(f);
    data.h_m_per_n.push(C64::new(re, im));
    Ok(())
}

/// Reads the first dataset 58 (a function at nodes) of a Universal File, in ASCII: a
/// frequency response function (record 6, function type 4) of complex values
/// (record 7, ordinate type 5 or 6) with even or uneven abscissa, whose ordinate is a
/// displacement over a force (records 9 and 10: specific data types 8 and 13), in SI
/// units (m/N).
pub fn parse_uff58(text: &str) -> Result<FrfData, FitError> {
    let lines: Vec<&str> = text.lines().collect();
    let start = lines
        .windows(2)
        .position(|w| w[0].trim() == "-1" && w[1].trim() == "58")
        .ok_or_else(|| {
            FitError::Format("no dataset 58 (a line \"-1\" followed by \"58\") in the file".into())
        })?;
    // Records 1–11 follow the dataset number; 1-based line numbers for errors.
    let record = |n: usize| -> Result<(usize, &str), FitError> {
        let at = start + 1 + n;
        lines
            .get(at)
            .map(|l| (at + 1, *l))
            .ok_or_else(|| FitError::Format(format!("dataset 58 ends before its record {n}")))
    };
    let ints = |n: usize| -> Result<(usize, Vec<i64>), FitError> {
        let (line, text) = record(n)?;
        Ok((
            line,
            text.split_whitespace()
                .filter_map(|t| t.parse::<i64>().ok())
                .collect(),
        ))
    };
    let (line6, r6) = ints(6)?;
    if r6.first() != Some(&4) {
        return Err(FitError::Data {
            line: line6,
            message: format!(
                "record 6 gives function type {:?}; a frequency response function is type 4",
                r6.first()
            ),
        });
    }
    let (line7, r7_text) = record(7)?;
    let r7: Vec<f64> = r7_text
        .split_whitespace()
        .filter_map(|t| t.parse::<f64>().ok())
        .collect();
    let [kind, count, even, x_min, dx, ..] = r7[..] else {
        return Err(FitError::Data {
            line: line7,
            message: "record 7 needs the ordinate type, the number of points, the spacing, the first abscissa and its increment".into(),
        });
    };
    if kind != 5.0 && kind != 6.0 {
        return Err(FitError::Data {
            line: line7,
            message: format!("ordinate type {kind}: a receptance is complex (type 5 or 6)"),
        });
    }
    for (n, want, what) in [(9, 8, "a displacement (8)"), (10, 13, "a force (13)")] {
        let (line, r) = ints(n)?;
        if r.first() != Some(&want) {
            return Err(FitError::Data {
                line,
                message: format!(
                    "record {n} gives data type {:?}; the fit reads a receptance, so it must be {what}",
                    r.first()
                ),
            });
        }
    }
    let values: Vec<(usize, f64)> = lines[start + 13..]
        .iter()
        .enumerate()
        .take_while(|(_, l)| l.trim() != "-1")
        .flat_map(|(i, l)| {
            l.split_whitespace()
                .map(move |t| (start + 14 + i, t.replace(['D', 'd'], "E")))
        })
        .map(|(line, t)| {
            t.parse::<f64>()
                .map(|v| (line, v))
                .map_err(|_| FitError::Data {
                    line,
                    message: format!("«{t}» is not a number"),
                })
        })
        .collect::<Result<_, _>>()?;
    let count = count as usize;
    let per_point = if even == 1.0 { 2 } else { 3 };
    if values.len() != per_point * count {
        return Err(FitError::Format(format!(
            "dataset 58 announces {count} points ({} numbers) and holds {}",
            per_point * count,
            values.len()
        )));
    }
    let mut data = FrfData {
        freq_hz: Vec::new(),
        h_m_per_n: Vec::new(),
    };
    for (k, chunk) in values.chunks(per_point).enumerate() {
        let line = chunk[0].0;
        let (f, re, im) = if per_point == 2 {
            (x_min + dx * k as f64, chunk[0].1, chunk[1].1)
        } else {
            (chunk[0].1, chunk[1].1, chunk[2].1)
        };
        // A measured FRF often starts at 0 Hz, where a receptance carries no phase.
        if f == 0.0 {
            continue;
        }
        push_point(&mut data, f, re, im, line)?;
    }
    Ok(data)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roots_of_a_known_polynomial() {
        // (s² + 2s + 5)(s + 3) = s³ + 5s² + 11s + 15.
        let mut r = polynomial_roots(&[15.0, 11.0, 5.0]);
        r.sort_by(|a, b| a.im.total_cmp(&b.im));
        assert!((r[0] - C64::new(-1.0, -2.0)).norm() < 1e-12);
        assert!((r[1] - C64::new(-3.0, 0.0)).norm() < 1e-12);
        assert!((r[2] - C64::new(-1.0, 2.0)).norm() < 1e-12);
    }

    #[test]
    fn the_phase_wraps_into_a_half_open_turn() {
        assert_eq!(wrap_deg(270.0), -90.0);
        assert_eq!(wrap_deg(-180.0), 180.0);
        assert_eq!(wrap_deg(10.0), 10.0);
    }
}
