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

#[derive(Debug, Clone, Error, PartialEq)]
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
        let depth_m =
            depth_m.unwrap_or_else(|| model.steady_infeed(scene.process.depth_of_cut_mm * 1e-3).0);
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

    /// `D_w(s)·g(s)`, `g(s) = det Z(s)·(1 + c_v·s·H_x(s))`: D_w's poles are the zeros
    /// of g (the structure's poles and those of k̂), so the product is entire and its
    /// zeros are the characteristic roots (docs/model.md §8.4, the argument count).
    fn counting_function(&self, s: C64) -> C64 {
        let (x, det) = self.structure.response_and_determinant(s, &self.force);
        let dot = |out: &Vec8| -> C64 { out.iter().zip(x.iter()).map(|(&o, &xi)| xi * o).sum() };
        let r = Receptances {
            normal: dot(&self.normal),
            feed: dot(&self.feed),
        };
        let p = self.point;
        let feed_loop = 1.0 + p.speed_coefficient_ns_per_m * s * r.feed;
        self.characteristic_wheel_with(s, r) * det * feed_loop
    }

    /// `D(s)` multiplied by `1 − e^{−sτ_s}`, which removes the poles of the wear term
    /// at the wheel's harmonics and leaves the wheel-regeneration roots near them.
    fn characteristic_wheel(&self, s: C64) -> C64 {
        self.characteristic_wheel_with(s, self.receptances(s))
    }

    fn characteristic_wheel_with(&self, s: C64, r: Receptances) -> C64 {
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

/// The largest value of a spectrum and where it lies.
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct Maximum {
    pub value: f64,
    pub frequency_hz: f64,
}

/// The proof that no root was missed: the argument principle over the rectangle
/// right of the rightmost root (docs/model.md §8.4). The zeros of the entire
/// function `D_w(s)·g(s)` in the rectangle are counted by the winding of its phase
/// along the boundary; they are the characteristic roots there, of which only the
/// wheel-regeneration roots may lie right of the reported one.
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct RootCheck {
    /// The rectangle: Re s from `from_per_s` (just right of the rightmost root) to
    /// `to_per_s` (beyond which |P(s)| < e^{Re s·τ_p} rules roots out), frequencies
    /// from `from_hz` to `to_hz` (the spectrum's band).
    pub from_per_s: f64,
    pub to_per_s: f64,
    pub from_hz: f64,
    pub to_hz: f64,
    /// Roots counted in it, and the wheel-regeneration roots found in it.
    pub roots_counted: i64,
    pub wheel_roots_inside: i64,
    /// Phase samples along the boundary.
    pub evaluations: usize,
    /// No workpiece-loop root lies right of the reported one in the band.
    pub confirmed: bool,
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
    /// e^{σ·τ_p} of the rightmost root s = σ + iω (the rightmost Floquet root for
    /// the vibratory process): a waviness at its frequency comes back one pass
    /// later multiplied by this. What twin runs of the simulator measure.
    pub gain_per_pass: f64,
    /// The rightmost root's frequency: where chatter grows.
    pub chatter_frequency_hz: f64,
    /// σ, the rightmost root's real part: positive when a waviness grows.
    pub growth_rate_per_s: f64,
    /// The rightmost root itself.
    pub rightmost_root: Root,
    /// The largest |P(iω)| of the LTI loop over the band and where it lies: a
    /// picture of the loop (the roots' multipliers lie below it), not a growth.
    pub max_pass_transfer: Maximum,
    /// k_lim / k_p: the factor on the cutting coefficient (k_p and c_v together) at
    /// which the largest |P(iω)| reaches 1. Above 1 every waviness decays, whatever
    /// the delay; `None` if no cutting coefficient makes the loop unstable.
    pub margin: Option<f64>,
    /// The process stiffness at which the largest |P(iω)| would be 1.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub limit_stiffness_n_per_m: Option<f64>,
    /// The fastest workpiece-loop roots of D(s), one per branch, fastest first
    /// (the LTI loop; the vibratory process's Floquet root is `rightmost_root`).
    pub roots: Vec<Root>,
    /// The roots near the wheel's harmonics 2πn/τ_s, slow and reported apart.
    pub wheel_roots: Vec<Root>,
    /// That no workpiece-loop root of the LTI loop lies right of `roots[0]`.
    pub root_check: RootCheck,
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

/// Options of one analysis.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Options {
    /// The operating depth a0 (m); steady infeed when `None`.
    pub depth_m: Option<f64>,
}

/// The loop's roots at one operating point, with the receptance grid they were
/// found beside: what every analysis of it starts from.
pub(super) struct Loop<'a> {
    process: &'a Process,
    grid: &'a [Receptances],
    wheel_roots: Vec<Root>,
    /// Workpiece-loop roots, fastest first.
    roots: Vec<Root>,
}

impl<'a> Loop<'a> {
    pub(super) fn new(
        process: &'a Process,
        grid: &'a [Receptances],
    ) -> Result<Self, StabilityError> {
        let wheel_roots = wheel_roots(process);
        let roots = pass_roots(process, &wheel_roots);
        if roots.is_empty() {
            return Err(StabilityError::Orbit(
                "no characteristic root of the pass loop converged".into(),
            ));
        }
        Ok(Self {
            process,
            grid,
            wheel_roots,
            roots,
        })
    }

    /// The rightmost root of the process in its mode: the LTI root, or for the
    /// vibratory process with its exciter on the Floquet root continued from the
    /// fastest LTI roots, with as much of the harmonic map as `detail` asks for.
    pub(super) fn rightmost(
        &self,
        detail: Detail,
    ) -> Result<(Root, Option<harmonic::Harmonic>), StabilityError> {
        let p = self.process;
        if !(p.mode == Mode::Vibratory && p.exciter_n != 0.0) {
            return Ok((self.roots[0], None));
        }
        let seeds = &self.roots[..self.roots.len().min(FLOQUET_SEEDS)];
        let resolution = harmonic::Resolution::for_process(p);
        if detail != Detail::Root {
            let count = detail == Detail::Counted;
            let h = harmonic::analyse_with(p, self.grid, seeds, resolution, count)?;
            Ok((h.rightmost_root, Some(h)))
        } else {
            let seeds: Vec<f64> = seeds.iter().map(|r| r.frequency_hz).collect();
            let root = harmonic::Floquet::new(p, resolution)?.rightmost_root(&seeds)?;
            Ok((root, None))
        }
    }
}

/// How much of the harmonic map a vibratory analysis works out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Detail {
    /// The Floquet root alone.
    Root,
    /// The map whole: its spectral radius over the band, whose peak also seeds the
    /// search (ten times the cost of the root alone).
    Map,
    /// And the argument count that no Floquet root was missed (ten times more again:
    /// for the single analysis, not for each point of a chart).
    Counted,
}

/// The fastest LTI roots the Floquet search of the vibratory process starts from.
const FLOQUET_SEEDS: usize = 5;

/// Analyses `scene` in its own mode.
pub fn analyse(scene: &Scene, opts: &Options) -> Result<Stability, StabilityError> {
    let process = Process::new(scene, scene.mode, opts.depth_m)?;
    let grid = process.receptance_grid();
    let lp = Loop::new(&process, &grid)?;
    let (root, harmonic) = lp.rightmost(Detail::Counted)?;
    let (process, grid) = (&process, &grid);
    let max_pass_transfer = lti(process, grid);
    let limit = limit(process, grid);
    let root_check = check_roots(
        process,
        lp.roots[0],
        max_pass_transfer.value,
        &lp.wheel_roots,
    );
    let p = process.point;
    let spectrum: Vec<GainPoint> = process
        .grid_hz()
        .iter()
        .zip(grid)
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
    let tau_p = process.workpiece_delay_s;
    Ok(Stability {
        mode: scene.mode,
        operating_depth_um: p.depth_m * 1e6,
        operating_force_n: p.force_n,
        process_stiffness_n_per_m: p.process_stiffness_n_per_m,
        speed_coefficient_ns_per_m: p.speed_coefficient_ns_per_m,
        workpiece_delay_s: tau_p,
        wheel_delay_s: process.wheel_delay_s,
        gain_per_pass: (root.re * tau_p).exp(),
        chatter_frequency_hz: root.frequency_hz,
        growth_rate_per_s: root.re,
        rightmost_root: root,
        max_pass_transfer,
        margin: limit,
        limit_stiffness_n_per_m: limit.map(|scale| scale * p.process_stiffness_n_per_m),
        roots: lp.roots.iter().take(REPORTED_ROOTS).copied().collect(),
        wheel_roots: lp.wheel_roots.clone(),
        root_check,
        exciter_frequency_hz: process.exciter_frequency_hz,
        exciter_cycles_per_pass: process.exciter_frequency_hz * tau_p,
        contact_length_mm: (process.contact_window_s > 0.0)
            .then_some(process.contact_window_s * p.workpiece_speed_m_per_s * 1e3),
        build_up: build_up(process),
        harmonic: harmonic.map(|h| h.summary()),
        spectrum,
    })
}

/// Workpiece-loop roots listed in [`Stability::roots`].
const REPORTED_ROOTS: usize = 9;

/// The figures of the rightmost root at one operating depth: what `stability`
/// reports for each pass of a run, and what the recording marks.
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct RootFigures {
    pub depth_um: f64,
    /// e^{σ·τ_p} of the rightmost root (Floquet root for the vibratory process).
    pub gain_per_pass: f64,
    pub chatter_frequency_hz: f64,
    pub growth_rate_per_s: f64,
}

/// The rightmost root of `scene` in `mode` at the operating depth `depth_m`.
pub fn at_depth(scene: &Scene, mode: Mode, depth_m: f64) -> Result<RootFigures, StabilityError> {
    let process = Process::new(scene, mode, Some(depth_m))?;
    let (root, _) = Loop::new(&process, &[])?.rightmost(Detail::Root)?;
    let tau_p = process.workpiece_delay_s;
    Ok(RootFigures {
        depth_um: depth_m * 1e6,
        gain_per_pass: (root.re * tau_p).exp(),
        chatter_frequency_hz: root.frequency_hz,
        growth_rate_per_s: root.re,
    })
}

/// The characteristic root nearest `f_hz`: of D(s) for the LTI process, or the
/// Floquet root of the harmonic map for the vibratory process with its exciter on.
pub fn root_near(process: &Process, f_hz: f64) -> Result<Root, StabilityError> {
    if process.mode == Mode::Vibratory && process.exciter_n != 0.0 {
        return harmonic::root_near(process, f_hz);
    }
    refine(process, estimate(process, f_hz))
        .ok_or_else(|| StabilityError::Orbit(format!("no characteristic root near {f_hz} Hz")))
}

/// Five steps of the fixed point `s = (ln P(s) + i(arg P(s) + 2πk))/τ_p` from
/// s = 2πi·f, k the branch nearest the current frequency: the root of that branch
/// to about 1e-3 (P varies slowly over a branch, so the map contracts by about
/// |P′/P|/τ_p ≈ 0.2 per step).
fn estimate(process: &Process, f_hz: f64) -> C64 {
    let tau = process.workpiece_delay_s;
    let mut s = C64::new(0.0, 2.0 * PI * f_hz);
    for _ in 0..5 {
        let p = process.pass_transfer(s);
        let k = ((s.im * tau - p.arg()) / (2.0 * PI)).round();
        s = C64::new(p.norm().ln(), p.arg() + 2.0 * PI * k) / tau;
    }
    s
}

/// Newton on D(s) from `s`: the root, if it converges (|D| < 1e-6).
fn refine(process: &Process, s: C64) -> Option<Root> {
    let (s, residual) = newton(|s| process.characteristic(s), s);
    (s.is_finite() && residual < 1e-6).then_some(Root {
        re: s.re,
        im: s.im,
        frequency_hz: s.im / (2.0 * PI),
        residual,
    })
}

/// Branch estimates refined by Newton, at most: the fastest estimates are within
/// 1e-3 of their roots, so refining a few more than are reported cannot change
/// which is rightmost.
const REFINED_ROOTS: usize = 12;

/// The workpiece-loop roots, fastest first: one estimate per branch k/τ_p across
/// the whole band ([`estimate`]), the fastest [`REFINED_ROOTS`] refined by Newton
/// on D(s). A root that lands on a wheel-regeneration root (`wheel`) is left to
/// that list.
fn pass_roots(process: &Process, wheel: &[Root]) -> Vec<Root> {
    let tau = process.workpiece_delay_s;
    let first = (GRID_FROM_HZ * tau).ceil().max(1.0) as i64;
    let last = (process.to_hz * tau).floor() as i64;
    let mut estimates: Vec<C64> = (first..=last)
        .map(|k| estimate(process, k as f64 / tau))
        .filter(|s| s.is_finite() && s.im > 0.0)
        .collect();
    estimates.sort_by(|a, b| b.re.total_cmp(&a.re));
    let same = |a: &Root, b: &Root| (a.im - b.im).abs() < 1e-6 * b.im.abs().max(1.0);
    let mut out: Vec<Root> = Vec::new();
    for s in estimates {
        if out.len() >= REFINED_ROOTS {
            break;
        }
        if let Some(r) = refine(process, s)
            && !out.iter().any(|o| same(o, &r))
            && !wheel.iter().any(|w| {
                (C64::new(w.re, w.im) - C64::new(r.re, r.im)).norm() < 1e-6 * w.im.abs().max(1.0)
            })
        {
            out.push(r);
        }
    }
    out.sort_by(|a, b| b.re.total_cmp(&a.re));
    out
}

/// The largest |P(iω)|: the grid's maximum, refined by golden-section search within
/// one grid step on each side.
pub fn lti(process: &Process, grid: &[Receptances]) -> Maximum {
    lti_scaled(process, grid, 1.0, true)
}

fn lti_scaled(process: &Process, grid: &[Receptances], scale: f64, refine: bool) -> Maximum {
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
        return Maximum {
            value: best,
            frequency_hz: best_f,
        };
    }
    // Within one grid step on each side, and within the band.
    let (lo, hi) = (
        (best_f - GRID_STEP_HZ).max(freqs[0]),
        (best_f + GRID_STEP_HZ).min(freqs[freqs.len() - 1]),
    );
    let (f, g) = golden_max(lo, hi, |f| {
        gain_at(f, process.receptances(C64::new(0.0, 2.0 * PI * f)))
    });
    if g > best {
        Maximum {
            value: g,
            frequency_hz: f,
        }
    } else {
        Maximum {
            value: best,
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
    let unstable = |scale: f64| lti_scaled(process, grid, scale, true).value > 1.0;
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

/// Phase steps along the check's contour are halved until each turns the phase
/// by less than this.
const MAX_PHASE_STEP_RAD: f64 = 0.5;

/// Counts the characteristic roots right of `rightmost` in the band (the argument
/// principle, [`RootCheck`]). `max_gain` is the largest |P(iω)|, which sets how far
/// right the rectangle must reach.
pub fn check_roots(process: &Process, rightmost: Root, max_gain: f64, wheel: &[Root]) -> RootCheck {
    let tau = process.workpiece_delay_s;
    let from_per_s = rightmost.re + 1e-3 * rightmost.re.abs().max(1.0);
    // Roots satisfy |P(s)| = e^{Re s·τ_p}; P is bounded right of the axis (its poles,
    // the wheel loop's own roots, lie within 1e-2 1/s of it), so beyond a line where
    // |P| < e^{σ·τ_p} there are none. A quarter of e^{σ·τ_p} leaves room for |P| to
    // rise off the axis; the right edge checks it.
    let to_per_s = (4.0 * max_gain.max(1.0)).ln() / tau + from_per_s.max(0.0);
    let (w_lo, w_hi) = (2.0 * PI * GRID_FROM_HZ, 2.0 * PI * process.to_hz);
    let w = winding(
        [from_per_s, to_per_s, w_lo, w_hi],
        tau,
        |z| process.counting_function(z),
        |z| process.pass_transfer(z).norm() < (z.re * tau).exp(),
    );
    let inside = |r: &Root| r.re > from_per_s && r.re < to_per_s && r.im > w_lo && r.im < w_hi;
    let wheel_roots_inside = wheel.iter().filter(|r| inside(r)).count() as i64;
    RootCheck {
        from_per_s,
        to_per_s,
        from_hz: GRID_FROM_HZ,
        to_hz: process.to_hz,
        roots_counted: w.roots,
        wheel_roots_inside,
        evaluations: w.evaluations,
        confirmed: w.reliable && w.right_edge_holds && w.roots == wheel_roots_inside,
    }
}

/// What the argument principle found along a rectangle's boundary.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Winding {
    /// The zeros inside (less the poles): the phase's turns, rounded.
    pub roots: i64,
    pub evaluations: usize,
    /// Every phase step was finite and the turns came out whole.
    pub reliable: bool,
    /// `right_edge` held at every sample of the right edge.
    pub right_edge_holds: bool,
}

/// The winding of `f`'s phase along the rectangle `[re_lo, re_hi] × [im_lo, im_hi]`
/// (1/s, rad/s), counter-clockwise, sampled about 32 times per turn of e^{−sτ} along
/// the vertical edges and refined until no step turns the phase by more than
/// [`MAX_PHASE_STEP_RAD`]; `right_edge` is tested at each sample of the right edge.
pub(crate) fn winding(
    [re_lo, re_hi, im_lo, im_hi]: [f64; 4],
    tau: f64,
    f: impl Fn(C64) -> C64,
    right_edge: impl Fn(C64) -> bool,
) -> Winding {
    let corners = [
        C64::new(re_lo, im_lo),
        C64::new(re_hi, im_lo),
        C64::new(re_hi, im_hi),
        C64::new(re_lo, im_hi),
    ];
    let mut evaluations = 0usize;
    let mut turns = 0.0;
    let mut right_edge_holds = true;
    let mut reliable = true;
    for edge in 0..4 {
        let (a, b) = (corners[edge], corners[(edge + 1) % 4]);
        let steps0 = (((b - a).norm() * tau / (2.0 * PI)) * 32.0)
            .ceil()
            .max(16.0);
        let mut t = 0.0;
        let mut dt = 1.0 / steps0;
        let mut prev = f(a);
        evaluations += 1;
        while t < 1.0 {
            let t1 = (t + dt).min(1.0);
            let z = a + (b - a) * t1;
            let next = f(z);
            evaluations += 1;
            let turn = (next / prev).arg();
            if !turn.is_finite() {
                reliable = false;
                break;
            }
            if turn.abs() > MAX_PHASE_STEP_RAD && dt > 1e-12 {
                dt *= 0.5;
                continue;
            }
            if edge == 1 {
                right_edge_holds &= right_edge(z);
            }
            turns += turn;
            prev = next;
            t = t1;
            dt = (dt * 2.0).min(1.0 / steps0);
        }
    }
    let counted = turns / (2.0 * PI);
    Winding {
        roots: counted.round() as i64,
        evaluations,
        reliable: reliable && (counted - counted.round()).abs() < 0.05,
        right_edge_holds,
    }
}

/// 1 / |1 − P(iω_e)·e^{−iω_eτ_p}| at the exciter frequency (docs/model.md §8.5).
pub fn build_up(process: &Process) -> f64 {
    let w = 2.0 * PI * process.exciter_frequency_hz;
    let s = C64::new(0.0, w);
    let p = process.pass_transfer(s);
    1.0 / (1.0 - p * (-s * process.workpiece_delay_s).exp()).norm()
}
