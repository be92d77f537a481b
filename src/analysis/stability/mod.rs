//! Linear stability of the regenerative grinding process (docs/model.md §8): when
//! does a waviness of the surface grow from pass to pass, and how much does the
//! superimposed vibration change that?
//!
//! The process is linearised about its stationary operating point (steady infeed,
//! no unbalance). A surface waviness met by the wheel comes back one pass later
//! multiplied by the pass transfer `P(s)`; `|P(iω)|` is the gain per pass. Both
//! delays are kept: the workpiece one (τ_p) closes the pass loop, the wheel one (τ_s)
//! enters through the wear of the wheel profile. The vibratory process has
//! coefficients periodic in the exciter period and is treated by a harmonic
//! transfer map ([`harmonic`]). Twin runs of the full simulator measure the same
//! gain ([`twin`]); charts map it over two parameters ([`chart`]).

pub mod chart;
pub mod harmonic;
pub mod twin;

use std::f64::consts::PI;

use nalgebra::Complex;
use serde::Serialize;
use thiserror::Error;

use crate::model::{self, Model, Structure, Vec8};
use crate::scene::{Mode, Scene};

type C64 = Complex<f64>;

#[derive(Debug, Error, PartialEq)]
pub enum StabilityError {
    #[error(
        "the scene has no pass-to-pass loop to analyse: set process.in_contact and process.workpiece_regeneration to true"
    )]
    NoRegeneration,
    #[error(
        "the stability analysis is for passes one constant delay τ_p apart; a reciprocating table (process.passes) meets the last pass after a delay that changes along the workpiece: compare runs instead"
    )]
    Reciprocating,
    #[error(
        "the operating depth must be positive and finite, got {depth_um} µm (process.depth_of_cut_mm or --depth)"
    )]
    Depth { depth_um: f64 },
    #[error("the forced orbit of the vibratory process did not converge: {0}")]
    Orbit(String),
    #[error("twin runs: {0}")]
    Twin(String),
    #[error("chart: {0}")]
    Chart(String),
}

/// Frequency resolution of the gain spectrum; the maximum is refined beyond it.
pub const GRID_STEP_HZ: f64 = 0.25;
/// Lowest frequency of the spectrum.
pub const GRID_FROM_HZ: f64 = 1.0;

/// The stationary operating point the process is linearised about.
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct OperatingPoint {
    /// a0: the depth of steady infeed, the set depth less the wheel wear of one pass
    /// (or `--depth`).
    pub depth_m: f64,
    /// F0 = F_n(a0, v0) of eq. (13).
    pub force_n: f64,
    pub workpiece_speed_m_per_s: f64,
    /// k_p = ∂F/∂a = ε·F0/a0.
    pub process_stiffness_n_per_m: f64,
    /// c_v = ∂F/∂v_w = (2ε−1)·F0/v0.
    pub speed_coefficient_ns_per_m: f64,
}

/// The receptances at the contact that the process loop sees at one `s`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Receptances {
    /// H_n: normal approach of wheel and workpiece, `(z_w − z_c)`, per newton of F_n
    /// (with F_t = μ·F_n acting alongside).
    pub normal: C64,
    /// H_x: feed-direction approach `(x_w − x_c)` per newton of F_n.
    pub feed: C64,
}

/// The linearised process of one scene and mode.
#[derive(Debug, Clone)]
pub struct Process {
    structure: Structure,
    /// Generalised force of F_n = 1 N with F_t = μ·F_n (eqs. 2–10).
    force: Vec8,
    /// `z_w − z_c`: how far the wheel has moved out of the cut.
    normal: Vec8,
    /// `x_w − x_c`: v_w = v0 − d/dt of it.
    feed: Vec8,
    /// Generalised force of F_w2 = 1 N (eq. 12).
    exciter: Vec8,
    exciter_n: f64,
    exciter_frequency_hz: f64,
    workpiece_delay_s: f64,
    wheel_delay_s: f64,
    /// dδ/dF at F0 (1/k3 for the constant law).
    contact_compliance_m_per_n: f64,
    /// λ of eq. (15); zero without wheel regeneration.
    wear_m_per_n: f64,
    point: OperatingPoint,
    mode: Mode,
    law: model::GrindingLaw,
    /// Highest frequency of the spectrum.
    to_hz: f64,
    /// The contact-length filter's window l_c/v0 at the operating point (zero
    /// without the filter; docs/model.md §9.1).
    contact_window_s: f64,
}

impl Process {
    /// Linearises `scene` in `mode` at steady infeed, or at the operating depth
    /// `depth_m` if given.
    pub fn new(scene: &Scene, mode: Mode, depth_m: Option<f64>) -> Result<Self, StabilityError> {
        if scene.process.passes == crate::scene::PassPattern::Reciprocating {
            return Err(StabilityError::Reciprocating);
        }
        let model = Model::new(scene, mode);
        if !model.workpiece_regeneration() {
            return Err(StabilityError::NoRegeneration);
        }
        let s = model.structure().clone();
        let law = model.law().clone();
        let v0 = scene.process.feed_m_per_min / 60.0;
        let (tau_p, tau_s) = (model.workpiece_delay_s(), model.wheel_delay_s());
        let wear = law.wear_m_per_n();
        let depth_m = match depth_m {
            Some(a) => a,
            None => {
                // Steady infeed: the depth that makes each pass remove the set depth
                // less the wheel wear of one pass, λ·F0 per revolution over τ_p/τ_s
                // revolutions (docs/model.md §8.1). A fixed point, converging at once
                // since the wear per pass is a tiny fraction of the depth.
                let a_set = scene.process.depth_of_cut_mm * 1e-3;
                let mut a = a_set;
                for _ in 0..50 {
                    a = a_set - wear * law.force(v0, a) * tau_p / tau_s;
                }
                a
            }
        };
        if !(depth_m.is_finite() && depth_m > 0.0) {
            return Err(StabilityError::Depth {
                depth_um: depth_m * 1e6,
            });
        }
        let (f0, k_p, c_v) = law.force_and_slopes(v0, depth_m);
        let mu = model.force_ratio();
        let to_hz = s
            .natural_frequencies_hz()
            .last()
            .map_or(1000.0, |&f| (1.5 * f).max(500.0));
        // The free depth at the operating point, a0 + δ(F0) + λF0 (the solve's
        // equation), sets the geometric contact length as in the simulation.
        let contact_window_s = if scene.contact.filter == crate::scene::ContactFilter::Uniform {
            let free = depth_m + law.contact_deflection_m(f0) + wear * f0;
            crate::model::contact_window_s(free, scene.wheel.diameter_mm * 1e-3, v0)
        } else {
            0.0
        };
        Ok(Self {
            contact_window_s,
            force: (s.wheel_z - s.work_z) + (s.wheel_x - s.work_x) * mu,
            normal: s.wheel_z - s.work_z,
            feed: s.wheel_x - s.work_x,
            exciter: *model.exciter_load(),
            exciter_n: model.exciter_n(),
            exciter_frequency_hz: scene.exciter.frequency_hz,
            workpiece_delay_s: tau_p,
            wheel_delay_s: tau_s,
            contact_compliance_m_per_n: law.contact_compliance_m_per_n(f0),
            wear_m_per_n: wear,
            point: OperatingPoint {
                depth_m,
                force_n: f0,
                workpiece_speed_m_per_s: v0,
                process_stiffness_n_per_m: k_p,
                speed_coefficient_ns_per_m: c_v,
            },
            mode,
            law,
            structure: s,
            to_hz,
        })
    }

    pub fn point(&self) -> OperatingPoint {
        self.point
    }
    pub fn mode(&self) -> Mode {
        self.mode
    }
    pub fn workpiece_delay_s(&self) -> f64 {
        self.workpiece_delay_s
    }
    pub fn wheel_delay_s(&self) -> f64 {
        self.wheel_delay_s
    }
    pub fn structure(&self) -> &Structure {
        &self.structure
    }

    /// The frequencies of the gain spectrum: [`GRID_FROM_HZ`] to 1.5× the highest
    /// natural frequency (at least 500 Hz), in [`GRID_STEP_HZ`] steps.
    pub fn grid_hz(&self) -> Vec<f64> {
        let n = ((self.to_hz - GRID_FROM_HZ) / GRID_STEP_HZ).floor() as usize;
        (0..=n)
            .map(|k| GRID_FROM_HZ + k as f64 * GRID_STEP_HZ)
            .collect()
    }

    /// H_n and H_x at `s`.
    pub fn receptances(&self, s: C64) -> Receptances {
        self.at_contact(s, &self.force)
    }

    /// The normal and feed-direction approach at the contact per unit of `input`.
    fn at_contact(&self, s: C64, input: &Vec8) -> Receptances {
        let x = self.structure.response(s, input);
        let dot = |out: &Vec8| -> C64 { out.iter().zip(x.iter()).map(|(&o, &xi)| xi * o).sum() };
        Receptances {
            normal: dot(&self.normal),
            feed: dot(&self.feed),
        }
    }

    /// The receptances on the spectrum's grid, shared by every analysis of a process
    /// with this structure (the charts reuse them across process parameters).
    pub fn receptance_grid(&self) -> Vec<Receptances> {
        self.grid_hz()
            .iter()
            .map(|&f| self.receptances(C64::new(0.0, 2.0 * PI * f)))
            .collect()
    }

    /// The exciter's share of the normal and feed-direction approach per newton of
    /// F_w2 at `s`.
    fn exciter_receptances(&self, s: C64) -> Receptances {
        self.at_contact(s, &self.exciter)
    }

    /// k̂(s) = k_p / (1 + c_v·s·H_x): the force per unit depth change, with the
    /// change of v_w that the feed-direction deflection brings (eq. 13). `scale`
    /// multiplies the cutting coefficient (1 for the process as it is).
    fn dynamic_stiffness(&self, s: C64, r: Receptances, scale: f64) -> C64 {
        let p = self.point;
        scale * p.process_stiffness_n_per_m
            / (1.0 + scale * p.speed_coefficient_ns_per_m * s * r.feed)
    }

    /// Φ(s) = H_n + dδ/dF + λ/(1 − e^{−sτ_s}): how far the wheel gives way per
    /// newton, through the structure, the contact and the wear of its profile.
    fn compliance(&self, s: C64, r: Receptances) -> C64 {
        let wear = if self.wear_m_per_n == 0.0 {
            C64::new(0.0, 0.0)
        } else {
            self.wear_m_per_n / (1.0 - (-s * self.wheel_delay_s).exp())
        };
        r.normal + self.contact_compliance_m_per_n + wear
    }

    /// The pass transfer `P(s) = F(s)·k̂Φ / (1 + k̂Φ)`: the surface left by a pass per
    /// unit of the surface it met (eq. 8.4 of docs/model.md), with the contact
    /// filter F (1 without it; §9.1).
    pub fn pass_transfer_with(&self, s: C64, r: Receptances, scale: f64) -> C64 {
        let kf = self.dynamic_stiffness(s, r, scale) * self.compliance(s, r);
        self.contact_filter(s) * kf / (1.0 + kf)
    }

    /// F(s) = (e^{sT} − 1)/(sT), the transfer of the mean over the window T = l_c/v0
    /// ahead of the contact point (docs/model.md §9.1); 1 without the filter.
    pub fn contact_filter(&self, s: C64) -> C64 {
        let st = s * self.contact_window_s;
        if st.norm() < 1e-6 {
            1.0 + st / 2.0
        } else {
            (st.exp() - 1.0) / st
        }
    }

    pub fn pass_transfer(&self, s: C64) -> C64 {
        self.pass_transfer_with(s, self.receptances(s), 1.0)
    }

    /// The characteristic function `D(s) = 1 + k̂Φ·(1 − F(s)·e^{−sτ_p})`.
    pub fn characteristic(&self, s: C64) -> C64 {
        let r = self.receptances(s);
        let kf = self.dynamic_stiffness(s, r, 1.0) * self.compliance(s, r);
        1.0 + kf * (1.0 - self.contact_filter(s) * (-s * self.workpiece_delay_s).exp())
    }

    /// `D(s)` multiplied by `1 − e^{−sτ_s}`, which removes the poles of the wear term
    /// at the wheel's harmonics and leaves the wheel-regeneration roots near them.
    fn characteristic_wheel(&self, s: C64) -> C64 {
        let r = self.receptances(s);
        let k = self.dynamic_stiffness(s, r, 1.0);
        let ew = 1.0 - (-s * self.wheel_delay_s).exp();
        let ep = 1.0 - self.contact_filter(s) * (-s * self.workpiece_delay_s).exp();
        ew * (1.0 + k * (r.normal + self.contact_compliance_m_per_n) * ep)
            + k * self.wear_m_per_n * ep
    }
}

/// One frequency of the gain spectrum.
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct GainPoint {
    pub frequency_hz: f64,
    /// |P(iω)|.
    pub gain_per_pass: f64,
    pub re: f64,
    pub im: f64,
}

/// A characteristic root `s = re + i·im` (1/s, rad/s).
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct Root {
    pub re: f64,
    pub im: f64,
    /// im / 2π.
    pub frequency_hz: f64,
    /// |D(s)| after the Newton refinement (how well it is a root).
    pub residual: f64,
}

/// What the analysis of one scene gives (`vibrogrind stability --json`).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Stability {
    pub mode: Mode,
    pub operating_depth_um: f64,
    pub operating_force_n: f64,
    pub process_stiffness_n_per_m: f64,
    pub speed_coefficient_ns_per_m: f64,
    pub workpiece_delay_s: f64,
    pub wheel_delay_s: f64,
    /// The largest gain per pass over frequency (the spectral radius of the harmonic
    /// pass map for the vibratory process).
    pub gain_per_pass: f64,
    /// Where it lies.
    pub chatter_frequency_hz: f64,
    /// σ = ln(gain per pass) / τ_p: positive when a waviness grows. The roots lie
    /// 1/τ_p apart in frequency, so the fastest of them (`rightmost_root`) grows a
    /// little slower unless one sits at the peak.
    pub growth_rate_per_s: f64,
    /// The rightmost characteristic root: the chatter the process would show.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rightmost_root: Option<Root>,
    /// k_p / k_lim: above 1 the loop is unstable. Zero if no process stiffness makes
    /// it unstable.
    pub margin: f64,
    /// The process stiffness at which the largest gain per pass would be 1.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub limit_stiffness_n_per_m: Option<f64>,
    /// The rightmost roots of D(s), from the gain spectrum's estimates refined by
    /// Newton (conventional process only).
    pub roots: Vec<Root>,
    /// The roots near the wheel's harmonics 2πn/τ_s.
    pub wheel_roots: Vec<Root>,
    pub exciter_frequency_hz: f64,
    /// f·τ_p: an integer puts each pass's forced waviness in phase with the last.
    pub exciter_cycles_per_pass: f64,
    /// The contact-length filter's l_c at the operating point (docs/model.md §9.1),
    /// when the scene has it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contact_length_mm: Option<f64>,
    /// 1 / |1 − P(iω_e)·e^{−iω_eτ_p}|: how much the passes amplify a waviness forced
    /// at the exciter frequency, once it has built up.
    pub build_up: f64,
    /// The harmonic map's details (vibratory process only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub harmonic: Option<harmonic::HarmonicSummary>,
    /// |P(iω)| over the grid (the LTI process at the operating point).
    pub spectrum: Vec<GainPoint>,
}

impl Stability {
    /// Where a growing chatter shows: the rightmost root's frequency, or the gain's
    /// peak if no root was found (the frequency twin runs are seeded at).
    pub fn rightmost_frequency_hz(&self) -> f64 {
        self.rightmost_root
            .map_or(self.chatter_frequency_hz, |r| r.frequency_hz)
    }
}

/// Options of one analysis.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Options {
    /// The operating depth a0 (m); steady infeed when `None`.
    pub depth_m: Option<f64>,
}

/// Analyses `scene` in its own mode.
pub fn analyse(scene: &Scene, opts: &Options) -> Result<Stability, StabilityError> {
    let process = Process::new(scene, scene.mode, opts.depth_m)?;
    let grid = process.receptance_grid();
    let conventional = lti(&process, &grid);
    let margin = limit(&process, &grid);
    let roots = roots(&process, conventional.frequency_hz);
    let wheel_roots = wheel_roots(&process);
    let p = process.point;
    let spectrum: Vec<GainPoint> = process
        .grid_hz()
        .iter()
        .zip(&grid)
        .map(|(&f, &r)| {
            let t = process.pass_transfer_with(C64::new(0.0, 2.0 * PI * f), r, 1.0);
            GainPoint {
                frequency_hz: f,
                gain_per_pass: t.norm(),
                re: t.re,
                im: t.im,
            }
        })
        .collect();
    let (gain, frequency_hz, harmonic) = match (scene.mode, process.exciter_n) {
        (Mode::Vibratory, a) if a != 0.0 => {
            let h = harmonic::analyse_with(
                &process,
                &grid,
                harmonic::Resolution::for_process(&process),
            )?;
            (h.gain_per_pass, h.chatter_frequency_hz, Some(h.summary()))
        }
        _ => (conventional.gain, conventional.frequency_hz, None),
    };
    let tau_p = process.workpiece_delay_s;
    Ok(Stability {
        mode: scene.mode,
        operating_depth_um: p.depth_m * 1e6,
        operating_force_n: p.force_n,
        process_stiffness_n_per_m: p.process_stiffness_n_per_m,
        speed_coefficient_ns_per_m: p.speed_coefficient_ns_per_m,
        workpiece_delay_s: tau_p,
        wheel_delay_s: process.wheel_delay_s,
        gain_per_pass: gain,
        chatter_frequency_hz: frequency_hz,
        growth_rate_per_s: gain.ln() / tau_p,
        rightmost_root: roots.first().copied(),
        margin: margin.map_or(0.0, |scale| 1.0 / scale),
        limit_stiffness_n_per_m: margin.map(|scale| scale * p.process_stiffness_n_per_m),
        roots,
        wheel_roots,
        exciter_frequency_hz: process.exciter_frequency_hz,
        exciter_cycles_per_pass: process.exciter_frequency_hz * tau_p,
        contact_length_mm: (process.contact_window_s > 0.0)
            .then_some(process.contact_window_s * p.workpiece_speed_m_per_s * 1e3),
        build_up: build_up(&process),
        harmonic,
        spectrum,
    })
}

/// The characteristic root nearest `f_hz`: of D(s) for the LTI process, or the
/// Floquet root of the harmonic map for the vibratory process with its exciter on.
pub fn root_near(process: &Process, f_hz: f64) -> Result<Root, StabilityError> {
    if process.mode == Mode::Vibratory && process.exciter_n != 0.0 {
        return harmonic::root_near(process, f_hz);
    }
    let tau = process.workpiece_delay_s;
    let mut s = C64::new(0.0, 2.0 * PI * f_hz);
    for _ in 0..5 {
        let p = process.pass_transfer(s);
        let k = ((s.im * tau - p.arg()) / (2.0 * PI)).round();
        s = C64::new(p.norm().ln(), p.arg() + 2.0 * PI * k) / tau;
    }
    let (s, residual) = newton(|s| process.characteristic(s), s);
    if !(s.is_finite() && residual < 1e-6) {
        return Err(StabilityError::Orbit(format!(
            "no characteristic root near {f_hz} Hz"
        )));
    }
    Ok(Root {
        re: s.re,
        im: s.im,
        frequency_hz: s.im / (2.0 * PI),
        residual,
    })
}

/// The largest gain per pass of the LTI process and where it lies.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Peak {
    pub gain: f64,
    pub frequency_hz: f64,
}

/// The largest |P(iω)|: the grid's maximum, refined by golden-section search within
/// one grid step on each side.
pub fn lti(process: &Process, grid: &[Receptances]) -> Peak {
    lti_scaled(process, grid, 1.0, true)
}

fn lti_scaled(process: &Process, grid: &[Receptances], scale: f64, refine: bool) -> Peak {
    let freqs = process.grid_hz();
    let gain_at = |f: f64, r: Receptances| {
        process
            .pass_transfer_with(C64::new(0.0, 2.0 * PI * f), r, scale)
            .norm()
    };
    let (mut best_f, mut best) = (freqs[0], f64::NEG_INFINITY);
    for (&f, &r) in freqs.iter().zip(grid) {
        let g = gain_at(f, r);
        if g > best {
            (best_f, best) = (f, g);
        }
    }
    if !refine {
        return Peak {
            gain: best,
            frequency_hz: best_f,
        };
    }
    let (f, g) = golden_max(best_f - GRID_STEP_HZ, best_f + GRID_STEP_HZ, |f| {
        gain_at(f, process.receptances(C64::new(0.0, 2.0 * PI * f)))
    });
    if g > best {
        Peak {
            gain: g,
            frequency_hz: f,
        }
    } else {
        Peak {
            gain: best,
            frequency_hz: best_f,
        }
    }
}

/// Golden-section search for the maximum of `f` on `[a, b]`: `(x, f(x))`.
pub fn golden_max(mut a: f64, mut b: f64, f: impl Fn(f64) -> f64) -> (f64, f64) {
    let r = 0.5 * (5f64.sqrt() - 1.0);
    let (mut c, mut d) = (b - r * (b - a), a + r * (b - a));
    let (mut fc, mut fd) = (f(c), f(d));
    for _ in 0..40 {
        if fc > fd {
            b = d;
            (d, fd) = (c, fc);
            c = b - r * (b - a);
            fc = f(c);
        } else {
            a = c;
            (c, fc) = (d, fd);
            d = a + r * (b - a);
            fd = f(d);
        }
    }
    if fc > fd { (c, fc) } else { (d, fd) }
}

/// The factor on the cutting coefficient at which the largest gain per pass on the
/// grid reaches 1 (bisection in log scale between 1e-6 and 1e6); `None` if none does.
fn limit(process: &Process, grid: &[Receptances]) -> Option<f64> {
    let unstable = |scale: f64| lti_scaled(process, grid, scale, true).gain > 1.0;
    let (mut lo, mut hi) = (1e-6f64, 1e6f64);
    if !unstable(hi) {
        return None;
    }
    if unstable(lo) {
        return Some(lo);
    }
    for _ in 0..60 {
        let mid = (lo * hi).sqrt();
        if unstable(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Some((lo * hi).sqrt())
}

/// Newton's method on `d` from `s0` with a central-difference derivative.
fn newton(d: impl Fn(C64) -> C64, s0: C64) -> (C64, f64) {
    let mut s = s0;
    for _ in 0..50 {
        let h = 1e-6 * s.norm().max(1.0);
        let ds = (d(s + h) - d(s - h)) / (2.0 * h);
        let step = d(s) / ds;
        if !step.is_finite() {
            break;
        }
        s -= step;
        if step.norm() < 1e-12 * s.norm().max(1.0) {
            break;
        }
    }
    (s, d(s).norm())
}

/// The workpiece-loop roots next to the chatter frequency: the root nearest each of
/// the branch frequencies k/τ_p around it ([`root_near`]), fastest first.
fn roots(process: &Process, chatter_hz: f64) -> Vec<Root> {
    let tau = process.workpiece_delay_s;
    let k0 = (chatter_hz * tau).round() as i64;
    let mut out: Vec<Root> = (k0 - 4..=k0 + 4)
        .filter(|&k| k > 0)
        .filter_map(|k| root_near(process, k as f64 / tau).ok())
        .collect();
    out.sort_by(|a, b| b.re.total_cmp(&a.re));
    out.dedup_by(|a, b| (a.im - b.im).abs() < 1e-6 * b.im.abs().max(1.0));
    out
}

/// The roots near the wheel's harmonics s = 2πin/τ_s below the spectrum's top,
/// where the wear of the wheel profile regenerates (slow: O(λ·k_p/τ_s)).
fn wheel_roots(process: &Process) -> Vec<Root> {
    if process.wear_m_per_n == 0.0 {
        return Vec::new();
    }
    let tau = process.wheel_delay_s;
    let n_max = (process.to_hz * tau).floor() as i64;
    (1..=n_max)
        .filter_map(|n| {
            let s0 = C64::new(0.0, 2.0 * PI * n as f64 / tau);
            let (s, residual) = newton(|s| process.characteristic_wheel(s), s0);
            // Keep the root that belongs to this harmonic, not a workpiece root the
            // iteration wandered to.
            ((s - s0).norm() < PI / process.workpiece_delay_s && s.is_finite()).then_some(Root {
                re: s.re,
                im: s.im,
                frequency_hz: s.im / (2.0 * PI),
                residual,
            })
        })
        .collect()
}

/// 1 / |1 − P(iω_e)·e^{−iω_eτ_p}| at the exciter frequency (docs/model.md §8.5).
pub fn build_up(process: &Process) -> f64 {
    let w = 2.0 * PI * process.exciter_frequency_hz;
    let s = C64::new(0.0, w);
    let p = process.pass_transfer(s);
    1.0 / (1.0 - p * (-s * process.workpiece_delay_s).exp()).norm()
}
