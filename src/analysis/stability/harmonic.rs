//! The vibratory process: the linearisation about its forced orbit, whose
//! coefficients repeat with the exciter period T_e, and the harmonic pass map
//! (docs/model.md §8.6).
//!
//! The orbit is that of a pass over a flat surface with a true wheel (no delayed
//! term), with the engagement averaging a0: the cut the exciter modulates before
//! the passes build anything up. A perturbation `e^{st}·p(t)` with p T_e-periodic
//! is a vector of harmonics at `s + i·n·ω_e`; the periodic coefficients k_p(t),
//! c_v(t) and the contact switch mix them (Toeplitz matrices of their Fourier
//! coefficients), the structure and the wear act on each alone. One pass maps the
//! surface harmonics by `M(iω)·E`, E the pass delay of each harmonic; the gain per
//! pass is its spectral radius, maximised over ω in one exciter band.

use std::f64::consts::PI;

use nalgebra::{DMatrix, DVector, linalg::Schur};
use serde::Serialize;

use super::{
    C64, GRID_FROM_HZ, GRID_STEP_HZ, Maximum, Process, Receptances, Root, RootCheck,
    StabilityError, golden_max,
};

/// Samples of the orbit per exciter period (at least; more for low frequencies).
const ORBIT_SAMPLES: usize = 128;
/// The Floquet argument count starts no further left than this (1/s): the pass
/// map's poles, the wheel loop's own roots, lie nearer the axis.
pub const POLE_CLEARANCE_PER_S: f64 = 0.02;
/// The orbit's Newton iteration stops at this residual relative to F0.
const ORBIT_TOLERANCE: f64 = 1e-11;

/// The forced T_e-periodic orbit, sampled over one period.
#[derive(Debug, Clone, PartialEq)]
pub struct Orbit {
    pub depth_m: Vec<f64>,
    pub force_n: Vec<f64>,
    pub speed_m_per_s: Vec<f64>,
    /// ∂F/∂a and ∂F/∂v_w along the orbit (zero out of contact).
    pub process_stiffness_n_per_m: Vec<f64>,
    pub speed_coefficient_ns_per_m: Vec<f64>,
    /// 1 in contact, 0 out of it.
    pub contact: Vec<f64>,
    pub iterations: usize,
}

/// What the vibratory analysis found, beside the gain.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct HarmonicSummary {
    /// Harmonics n·ω_e kept on each side (the map's size is 2N + 1).
    pub harmonics: usize,
    pub orbit_samples: usize,
    pub orbit_iterations: usize,
    pub orbit_force_min_n: f64,
    pub orbit_force_max_n: f64,
    /// Fraction of the exciter period in contact.
    pub contact_fraction: f64,
    /// Largest |v_w − v0| / v0 on the orbit: the oscillation velocity over the feed.
    pub speed_ratio: f64,
    /// Amplitude of the waviness one pass over a flat surface leaves at ω_e.
    pub forced_waviness_um: f64,
    /// That waviness once the passes have built it up (× `build_up`).
    pub built_up_waviness_um: f64,
    /// The largest spectral radius of the pass map over ω (not a growth: the gain
    /// per pass is the rightmost Floquet root's multiplier).
    pub max_spectral_radius: Maximum,
    /// The same machine (table released) at the same operating point with the
    /// exciter off: the rightmost root's multiplier and the largest |P(iω)|, what
    /// the exciter's own effect is measured against.
    pub exciter_off_gain_per_pass: f64,
    pub exciter_off_max_pass_transfer: f64,
    /// That no Floquet root lies right of the reported one ([`Floquet::check_roots`];
    /// the single analysis makes it, a chart's points do not).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub root_check: Option<RootCheck>,
}

/// The result of the harmonic map.
#[derive(Debug, Clone, PartialEq)]
pub struct Harmonic {
    /// The rightmost Floquet root: the chatter of the vibratory process.
    pub rightmost_root: Root,
    /// Its multiplier per pass, e^{Re s·τ_p}.
    pub gain_per_pass: f64,
    /// The largest spectral radius of the pass map over ω: the map's counterpart of
    /// the LTI spectrum's maximum, a picture of the loop, not a growth.
    pub max_spectral_radius: Maximum,
    pub harmonics: usize,
    pub orbit: Orbit,
    pub forced_waviness_m: f64,
    pub build_up: f64,
    /// The same machine (table released) at the same operating point with the
    /// exciter off: its rightmost root's multiplier and the largest |P(iω)|.
    pub exciter_off_gain_per_pass: f64,
    pub exciter_off_max_pass_transfer: f64,
    /// That no Floquet root lies right of the reported one, where it was counted.
    pub root_check: Option<RootCheck>,
}

impl Harmonic {
    pub fn summary(&self) -> HarmonicSummary {
        let o = &self.orbit;
        let (lo, hi) = o
            .force_n
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &f| {
                (a.min(f), b.max(f))
            });
        let n = o.contact.len() as f64;
        let v0 = o.speed_m_per_s.iter().sum::<f64>() / n;
        HarmonicSummary {
            harmonics: self.harmonics,
            orbit_samples: o.force_n.len(),
            orbit_iterations: o.iterations,
            orbit_force_min_n: lo,
            orbit_force_max_n: hi,
            contact_fraction: o.contact.iter().sum::<f64>() / n,
            speed_ratio: o
                .speed_m_per_s
                .iter()
                .map(|v| (v - v0).abs() / v0)
                .fold(0.0, f64::max),
            forced_waviness_um: self.forced_waviness_m * 1e6,
            built_up_waviness_um: self.forced_waviness_m * self.build_up * 1e6,
            max_spectral_radius: self.max_spectral_radius,
            exciter_off_gain_per_pass: self.exciter_off_gain_per_pass,
            exciter_off_max_pass_transfer: self.exciter_off_max_pass_transfer,
            root_check: self.root_check,
        }
    }
}

/// Fourier coefficient `k` of samples over one period, `(1/J)·Σ x_j e^{−2πijk/J}`.
fn coefficient(x: &[f64], k: i64) -> C64 {
    let j = x.len() as f64;
    x.iter()
        .enumerate()
        .map(|(i, &v)| v * C64::from_polar(1.0, -2.0 * PI * (i as f64) * (k as f64) / j))
        .sum::<C64>()
        / j
}

/// The circulant matrix of a linear operator with frequency response `h(k)` on the
/// zero-mean part of a J-periodic sampled signal (k = ±1 … ±(J/2 − 1)).
fn circulant(samples: usize, h: impl Fn(i64) -> C64) -> DMatrix<f64> {
    let j = samples as i64;
    let hk: Vec<C64> = (1..j / 2).map(&h).collect();
    let kernel: Vec<f64> = (0..j)
        .map(|m| {
            hk.iter()
                .enumerate()
                .map(|(i, &hv)| {
                    let k = (i + 1) as f64;
                    2.0 * (hv * C64::from_polar(1.0, 2.0 * PI * k * m as f64 / j as f64)).re
                })
                .sum::<f64>()
                / j as f64
        })
        .collect();
    DMatrix::from_fn(samples, samples, |r, c| {
        kernel[((r as i64 - c as i64).rem_euclid(j)) as usize]
    })
}

/// The forced orbit over a flat surface with a true wheel: Newton's method on the
/// force samples, with the depth and speed from the structure's response to the
/// exciter and to the force (harmonic balance with the nonlinear law in time).
pub fn orbit(process: &Process, samples: usize) -> Result<Orbit, StabilityError> {
    let p = process.point;
    let we = 2.0 * PI * process.exciter_frequency_hz;
    let period = 1.0 / process.exciter_frequency_hz;
    let t: Vec<f64> = (0..samples)
        .map(|j| j as f64 * period / samples as f64)
        .collect();
    // The exciter's share: F_w2 = A2·sin(ω_e t) moves the wheel out of the cut by
    // Re(H·A2·(−i)·e^{iω_e t}).
    let e = process.exciter_receptances(C64::new(0.0, we));
    let a2 = process.exciter_n;
    let excite = |h: C64, t: f64| (h * a2 * C64::new(0.0, -1.0) * C64::from_polar(1.0, we * t)).re;
    let depth_exc: Vec<f64> = t.iter().map(|&t| -excite(e.normal, t)).collect();
    let speed_exc: Vec<f64> = t
        .iter()
        .map(|&t| -excite(e.feed * C64::new(0.0, we), t))
        .collect();
    // The flat-surface operators: the depth gives way by H_n + dδ/dF + λ (the wear
    // of this contact only), the speed by s·H_x.
    let r: Vec<Receptances> = (1..samples as i64 / 2)
        .map(|k| process.receptances(C64::new(0.0, k as f64 * we)))
        .collect();
    let give = circulant(samples, |k| {
        r[(k - 1) as usize].normal + process.contact_compliance_m_per_n + process.wear_m_per_n
    });
    let slow = circulant(samples, |k| {
        C64::new(0.0, k as f64 * we) * r[(k - 1) as usize].feed
    });
    let state = |f: &DVector<f64>| {
        let (a, v) = (&give * f, &slow * f);
        let depth: Vec<f64> = (0..samples)
            .map(|j| p.depth_m + depth_exc[j] - a[j])
            .collect();
        let speed: Vec<f64> = (0..samples)
            .map(|j| p.workpiece_speed_m_per_s + speed_exc[j] - v[j])
            .collect();
        (depth, speed)
    };
    let residual = |f: &DVector<f64>| -> (DVector<f64>, Vec<f64>, Vec<f64>) {
        let (depth, speed) = state(f);
        let r = DVector::from_fn(samples, |j, _| f[j] - process.law.force(speed[j], depth[j]));
        (r, depth, speed)
    };
    let mut f = DVector::from_element(samples, p.force_n);
    let (mut r, mut depth, mut speed) = residual(&f);
    let mut iterations = 0;
    while r.amax() > ORBIT_TOLERANCE * p.force_n {
        iterations += 1;
        if iterations > 60 {
            return Err(StabilityError::Orbit(format!(
                "residual {:.2e} N after 60 Newton iterations",
                r.amax()
            )));
        }
        let slopes: Vec<(f64, f64)> = (0..samples)
            .map(|j| {
                let (_, k, c) = process.law.force_and_slopes(speed[j], depth[j]);
                (k, c)
            })
            .collect();
        let jac = DMatrix::from_fn(samples, samples, |i, l| {
            let d = if i == l { 1.0 } else { 0.0 };
            d + slopes[i].0 * give[(i, l)] + slopes[i].1 * slow[(i, l)]
        });
        let step = jac
            .lu()
            .solve(&r)
            .ok_or_else(|| StabilityError::Orbit("singular Newton matrix".into()))?;
        // Halve the step until the residual falls (the law has a kink at contact).
        let mut lambda = 1.0;
        loop {
            let trial = &f - &step * lambda;
            let (rt, dt, st) = residual(&trial);
            if rt.amax() < r.amax() || lambda < 1e-3 {
                (f, r, depth, speed) = (trial, rt, dt, st);
                break;
            }
            lambda *= 0.5;
        }
    }
    let mut k_p = Vec::with_capacity(samples);
    let mut c_v = Vec::with_capacity(samples);
    let mut contact = Vec::with_capacity(samples);
    for j in 0..samples {
        let (force, k, c) = process.law.force_and_slopes(speed[j], depth[j]);
        k_p.push(k);
        c_v.push(c);
        contact.push(if force > 0.0 { 1.0 } else { 0.0 });
    }
    Ok(Orbit {
        depth_m: depth.iter().map(|&a| a.max(0.0)).collect(),
        force_n: f.iter().copied().collect(),
        speed_m_per_s: speed,
        process_stiffness_n_per_m: k_p,
        speed_coefficient_ns_per_m: c_v,
        contact,
        iterations,
    })
}

/// The pass map of one exciter band: the Toeplitz matrices of the orbit's
/// coefficients and what the map needs at each ω.
struct PassMap<'a> {
    process: &'a Process,
    n: usize,
    k_p: DMatrix<C64>,
    c_v: DMatrix<C64>,
    contact: DMatrix<C64>,
    /// The pass delay of harmonic n relative to the base, e^{−i·n·ω_e·τ_p}.
    delay: Vec<C64>,
}

impl<'a> PassMap<'a> {
    fn new(process: &'a Process, orbit: &Orbit, n: usize) -> Self {
        let size = 2 * n + 1;
        let toeplitz = |x: &[f64]| {
            let c: Vec<C64> = (-(2 * n as i64)..=2 * n as i64)
                .map(|k| coefficient(x, k))
                .collect();
            DMatrix::from_fn(size, size, |r, col| c[r + 2 * n - col])
        };
        let we = 2.0 * PI * process.exciter_frequency_hz;
        Self {
            process,
            n,
            k_p: toeplitz(&orbit.process_stiffness_n_per_m),
            c_v: toeplitz(&orbit.speed_coefficient_ns_per_m),
            contact: toeplitz(&orbit.contact),
            delay: (0..size)
                .map(|i| {
                    let h = i as f64 - n as f64;
                    C64::from_polar(1.0, -h * we * process.workpiece_delay_s)
                })
                .collect(),
        }
    }

    /// M(s)·E at the band's base `s` (harmonic n at s + i·n·ω_e):
    /// `M = I − (I + G·Φ·K̂)⁻¹·G`, `K̂ = (I + C_v·S)⁻¹·K_p`.
    fn matrix(&self, base: C64) -> Option<DMatrix<C64>> {
        let size = 2 * self.n + 1;
        let we = 2.0 * PI * self.process.exciter_frequency_hz;
        let mut phi = Vec::with_capacity(size);
        let mut speed = Vec::with_capacity(size);
        let mut delay = Vec::with_capacity(size);
        for i in 0..size {
            let s = base + C64::new(0.0, (i as f64 - self.n as f64) * we);
            let r = self.process.receptances(s);
            phi.push(self.process.compliance(s, r));
            speed.push(s * r.feed);
            delay.push(self.delay[i] * self.process.contact_filter(s));
        }
        let eye = DMatrix::<C64>::identity(size, size);
        let cs = DMatrix::from_fn(size, size, |r, c| self.c_v[(r, c)] * speed[c]);
        let k_hat = (&eye + cs).lu().solve(&self.k_p)?;
        let g_phi = DMatrix::from_fn(size, size, |r, c| self.contact[(r, c)] * phi[c]);
        let a = (&eye + g_phi * k_hat).lu().solve(&self.contact)?;
        let m = eye - a;
        Some(DMatrix::from_fn(size, size, |r, c| m[(r, c)] * delay[c]))
    }

    /// The spectral radius at ω and the frequency of the dominant eigenvector's
    /// largest harmonic.
    fn radius(&self, w: f64) -> (f64, f64) {
        let Some(m) = self.matrix(C64::new(0.0, w)) else {
            return (f64::NAN, f64::NAN);
        };
        let Some(eig) = Schur::try_new(m.clone(), 1e-15, 10_000).and_then(|s| s.eigenvalues())
        else {
            return (f64::NAN, f64::NAN);
        };
        let (lambda, rho) = eig.iter().map(|&l| (l, l.norm())).fold(
            (C64::new(0.0, 0.0), f64::NEG_INFINITY),
            |a, b| {
                if b.1 > a.1 { b } else { a }
            },
        );
        // Inverse iteration for the dominant eigenvector.
        let size = m.nrows();
        let shifted = &m - DMatrix::<C64>::identity(size, size) * (lambda * (1.0 + 1e-9));
        let lu = shifted.lu();
        let mut x = DVector::from_element(size, C64::new(1.0, 0.0));
        for _ in 0..3 {
            if let Some(y) = lu.solve(&x) {
                let norm = y.norm();
                if norm > 0.0 && norm.is_finite() {
                    x = y / C64::new(norm, 0.0);
                }
            }
        }
        let we = 2.0 * PI * self.process.exciter_frequency_hz;
        let (i, _) = x.iter().enumerate().fold((self.n, 0.0), |a, (i, v)| {
            if v.norm() > a.1 { (i, v.norm()) } else { a }
        });
        let f = (w + (i as f64 - self.n as f64) * we).abs() / (2.0 * PI);
        (rho, f)
    }
}

/// How finely the harmonic map resolves the process: harmonics kept on each side
/// and orbit samples per exciter period.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Resolution {
    pub harmonics: usize,
    pub orbit_samples: usize,
}

impl Resolution {
    /// Harmonics up to the top of the LTI spectrum and one more; at least
    /// [`ORBIT_SAMPLES`] samples, and 8 per harmonic.
    pub fn for_process(process: &Process) -> Self {
        let harmonics = (process.to_hz / process.exciter_frequency_hz).ceil() as usize + 1;
        Self {
            harmonics,
            orbit_samples: ORBIT_SAMPLES.max((8 * harmonics).next_power_of_two()),
        }
    }
}

/// The harmonic pass map of a vibratory process, built once: the forced orbit and
/// the Toeplitz matrices of its coefficients, for the Floquet roots and the
/// spectral radius.
pub struct Floquet<'a> {
    process: &'a Process,
    resolution: Resolution,
    orbit: Orbit,
    map: PassMap<'a>,
}

impl std::fmt::Debug for Floquet<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Floquet")
            .field("resolution", &self.resolution)
            .finish_non_exhaustive()
    }
}

impl<'a> Floquet<'a> {
    pub fn new(process: &'a Process, resolution: Resolution) -> Result<Self, StabilityError> {
        let orbit = orbit(process, resolution.orbit_samples)?;
        let map = PassMap::new(process, &orbit, resolution.harmonics);
        Ok(Self {
            process,
            resolution,
            orbit,
            map,
        })
    }

    pub fn orbit(&self) -> &Orbit {
        &self.orbit
    }

    /// The Floquet root nearest `f_hz`: `s` with an eigenvalue μ of the pass map
    /// M(s)·E equal to e^{sτ_p} (s taken in the band [0, ω_e), the mode at harmonic
    /// n), by the fixed point `s = (Log μ(s) + 2πik)/τ_p` from s = 2πi·f, tracking the
    /// eigenvalue nearest the map's diagonal entry for that harmonic. Its multiplier
    /// e^{Re s·τ_p} is what twin runs seeded at `f_hz` measure.
    pub fn root_near(&self, f_hz: f64) -> Result<Root, StabilityError> {
        let process = self.process;
        let fe = process.exciter_frequency_hz;
        let n = self.resolution.harmonics;
        let band = (f_hz / fe).floor();
        let index = n as f64 + band;
        if index < 0.0 || index >= (2 * n + 1) as f64 {
            return Err(StabilityError::Orbit(format!(
                "{f_hz} Hz lies beyond the harmonics kept"
            )));
        }
        let index = index as usize;
        let tau = process.workpiece_delay_s;
        let no_root =
            || StabilityError::Orbit(format!("no root of the harmonic map near {f_hz} Hz"));
        let mut s = C64::new(0.0, 2.0 * PI * (f_hz - band * fe));
        let mut residual = f64::INFINITY;
        for _ in 0..30 {
            let m = self.map.matrix(s).ok_or_else(no_root)?;
            let diagonal = m[(index, index)];
            let eig = Schur::try_new(m, 1e-15, 10_000)
                .and_then(|d| d.eigenvalues())
                .ok_or_else(no_root)?;
            let mu = eig
                .iter()
                .copied()
                .min_by(|a, b| (*a - diagonal).norm().total_cmp(&(*b - diagonal).norm()))
                .ok_or_else(no_root)?;
            // The branch whose frequency is nearest the current one.
            let k = ((s.im * tau - mu.arg()) / (2.0 * PI)).round();
            let next = C64::new(mu.norm().ln(), mu.arg() + 2.0 * PI * k) / tau;
            residual = ((s * tau).exp() - mu).norm();
            let step = (next - s).norm();
            s = next;
            if step < 1e-12 * s.norm().max(1.0) {
                break;
            }
        }
        if !(s.is_finite() && residual < 1e-6) {
            return Err(no_root());
        }
        let f = s.im / (2.0 * PI) + band * fe;
        Ok(Root {
            re: s.re,
            im: 2.0 * PI * f,
            frequency_hz: f,
            residual,
        })
    }

    /// The fastest of the Floquet roots nearest `seeds_hz`, in the band of the LTI
    /// roots (below it lies the surface's uniform offset).
    pub fn rightmost_root(&self, seeds_hz: &[f64]) -> Result<Root, StabilityError> {
        seeds_hz
            .iter()
            .filter_map(|&f| self.root_near(f).ok())
            .filter(|r| (GRID_FROM_HZ..=self.process.to_hz).contains(&r.frequency_hz))
            .max_by(|a, b| a.re.total_cmp(&b.re))
            .ok_or_else(|| StabilityError::Orbit("no Floquet root converged".into()))
    }

    /// `det(I − e^{−sτ_p}·M(s)·E)` at the band's base `s`: zero exactly at the
    /// Floquet roots, where an eigenvalue μ of the pass map is e^{sτ_p}.
    fn characteristic(&self, s: C64) -> C64 {
        let Some(m) = self.map.matrix(s) else {
            return C64::new(f64::NAN, f64::NAN);
        };
        let size = m.nrows();
        let e = (-s * self.process.workpiece_delay_s).exp();
        (DMatrix::<C64>::identity(size, size) - m * e).determinant()
    }

    /// The spectral radius of M(s)·E (NaN where the map cannot be built).
    fn spectral_radius(&self, s: C64) -> f64 {
        self.map
            .matrix(s)
            .and_then(|m| Schur::try_new(m, 1e-15, 10_000))
            .and_then(|d| d.eigenvalues())
            .map_or(f64::NAN, |e| e.iter().map(|l| l.norm()).fold(0.0, f64::max))
    }

    /// The proof that no Floquet root was missed (docs/model.md §8.5): the argument
    /// principle for `det(I − e^{−sτ_p}·M(s)·E)` over one exciter band of the base s
    /// (Im s from 0 to ω_e, which holds every Floquet root once), right of the
    /// reported root. The map's poles, the wheel loop's own roots, lie within 1e-2
    /// 1/s of the axis (as the LTI loop's do), so the rectangle starts no further
    /// left than [`POLE_CLEARANCE_PER_S`]: a root missed left of that line grows by
    /// less than e^{0.02·τ_p} per pass. Right of `to_per_s` no root can lie, as every
    /// eigenvalue is below e^{Re s·τ_p} there (`max_radius`, the largest spectral
    /// radius on the axis, sets it, and the right edge checks it).
    pub fn check_roots(&self, rightmost: &Root, max_radius: f64) -> RootCheck {
        let tau = self.process.workpiece_delay_s;
        let from_per_s =
            (rightmost.re + 1e-3 * rightmost.re.abs().max(1.0)).max(POLE_CLEARANCE_PER_S);
        let to_per_s = (4.0 * max_radius.max(1.0)).ln() / tau + from_per_s;
        let fe = self.process.exciter_frequency_hz;
        let w = super::winding(
            [from_per_s, to_per_s, 0.0, 2.0 * PI * fe],
            tau,
            |z| self.characteristic(z),
            |z| self.spectral_radius(z) < (z.re * tau).exp(),
        );
        RootCheck {
            from_per_s,
            to_per_s,
            from_hz: 0.0,
            to_hz: fe,
            roots_counted: w.roots,
            wheel_roots_inside: 0,
            evaluations: w.evaluations,
            confirmed: w.reliable && w.right_edge_holds && w.roots == 0,
        }
    }

    /// The largest spectral radius of M(iω)·E over ω ∈ [0, ω_e) and the frequency
    /// of its eigenvector's largest harmonic (0.25 Hz grid, refined by golden-section
    /// search).
    pub fn max_spectral_radius(&self) -> Result<(f64, f64), StabilityError> {
        let fe = self.process.exciter_frequency_hz;
        let map = &self.map;
        let steps = (fe / GRID_STEP_HZ).ceil() as usize;
        let (mut best_w, mut best) = (0.0, f64::NEG_INFINITY);
        for k in 0..steps {
            let w = 2.0 * PI * fe * k as f64 / steps as f64;
            // A base within GRID_FROM_HZ of 0 or f_e puts a harmonic at zero
            // frequency, the pole of the wear term (a uniform offset of the surface,
            // which the passes keep at gain 1): excluded, as from the LTI grid.
            let base_hz = w / (2.0 * PI);
            if base_hz < GRID_FROM_HZ || fe - base_hz < GRID_FROM_HZ {
                continue;
            }
            let (rho, _) = map.radius(w);
            if rho > best {
                (best_w, best) = (w, rho);
            }
        }
        let dw = 2.0 * PI * fe / steps as f64;
        let (lo, hi) = (2.0 * PI * GRID_FROM_HZ, 2.0 * PI * (fe - GRID_FROM_HZ));
        let (w, rho) = golden_max((best_w - dw).max(lo), (best_w + dw).min(hi), |w| {
            map.radius(w).0
        });
        let w = if rho > best { w } else { best_w };
        let (radius, frequency_hz) = map.radius(w);
        if !radius.is_finite() {
            return Err(StabilityError::Orbit(
                "the harmonic pass map has no finite spectral radius".into(),
            ));
        }
        Ok((radius, frequency_hz))
    }
}

/// The Floquet root of the vibratory process nearest `f_hz` ([`Floquet::root_near`]).
pub fn root_near(process: &Process, f_hz: f64) -> Result<Root, StabilityError> {
    Floquet::new(process, Resolution::for_process(process))?.root_near(f_hz)
}

/// The vibratory process's rightmost Floquet root and the harmonic map's spectral
/// radius, with 2N + 1 harmonics covering the spectrum of the LTI analysis. The
/// Floquet roots continue the LTI roots of the same machine as the exciter is
/// switched on, so the search starts from each of `lti_roots` (the fastest LTI
/// roots at the same operating point, on the receptance grid `lti_grid`) and from
/// the frequency of the largest spectral radius.
pub fn analyse_with(
    process: &Process,
    lti_grid: &[Receptances],
    lti_roots: &[Root],
    resolution: Resolution,
    count_roots: bool,
) -> Result<Harmonic, StabilityError> {
    let floquet = Floquet::new(process, resolution)?;
    let (radius, radius_hz) = floquet.max_spectral_radius()?;
    let seeds: Vec<f64> = lti_roots
        .iter()
        .map(|r| r.frequency_hz)
        .chain([radius_hz])
        .collect();
    let rightmost_root = floquet.rightmost_root(&seeds)?;
    let root_check = count_roots.then(|| floquet.check_roots(&rightmost_root, radius));
    let orbit = floquet.orbit;
    // The waviness a pass over a flat surface leaves at ω_e: ζ̃ = −ã.
    let forced = 2.0 * coefficient(&orbit.depth_m, 1).norm();
    let tau = process.workpiece_delay_s;
    Ok(Harmonic {
        gain_per_pass: (rightmost_root.re * tau).exp(),
        rightmost_root,
        max_spectral_radius: Maximum {
            value: radius,
            frequency_hz: radius_hz,
        },
        harmonics: resolution.harmonics,
        forced_waviness_m: forced,
        build_up: super::build_up(process),
        exciter_off_gain_per_pass: lti_roots.first().map_or(f64::NAN, |r| (r.re * tau).exp()),
        exciter_off_max_pass_transfer: super::lti(process, lti_grid).value,
        root_check,
        orbit,
    })
}
