//! The surface grinder as a delay system: the linear structure (M, C, K, G) derived
//! from energies, and the nonlinear, delayed grinding force at the massless contact.
//!
//! Generalised coordinates `q` (see [`dof`]): the table and oscillating-table feed
//! coordinates are integrated as deviations from the drive, `u = x − v0·t`, so that
//! error control sees micrometres, not metres. The state is `y = [q, q̇]`.
//! The massless contact point (x3, z3) is not a state: eqs. (3) and (6) are solved in
//! every right-hand-side evaluation. See `docs/model.md` for the derivation.

//!
//! Files by concern: [`structure`] (M, C, K, G and receptances), [`passes`] (the
//! drive's motion and the pass clock), [`force`] (eq. 13 and the contact law),
//! [`filter`] (the contact-length filter), [`profile`] (the surface by position),
//! [`system`] (the grinder as a delay system) and [`check`] (what must hold between
//! a scene's keys).

mod check;
mod filter;
mod force;
mod passes;
mod profile;
mod structure;
mod system;

pub use check::{MAX_STEP_TIMES_OMEGA, MAX_STEPS_PER_RUN, MIN_STEPS_PER_PASS, check};
pub use filter::contact_window_s;
pub use force::{ContactSolution, GrindingLaw, Guess};
pub use passes::{PassClock, Phase, PreviousPass, Segment, StagePhases, Stroke, StrokePhase};
pub use profile::Profile;
pub use structure::{COORDINATE_WORDS, MODAL_SLOTS, NaturalMode, Slot, Structure};
pub use system::{Axis, Forces, Model, TestForce, Waviness};

use std::f64::consts::PI;

use nalgebra::{SMatrix, SVector};

use crate::scene::Scene;

/// Aux jumps up to this size (m) are not followed as breaking points
/// ([`DelaySystem::aux_jump_tolerance`]).
pub const AUX_JUMP_TOLERANCE_M: f64 = 1e-15;

/// Number of generalised coordinates.
pub const NQ: usize = 8;
/// Length of the state `[q, q̇]`.
pub const NY: usize = 2 * NQ;
pub type Mat8 = SMatrix<f64, NQ, NQ>;
pub type Vec8 = SVector<f64, NQ>;

/// Indices of the generalised coordinates.
pub mod dof {
    /// Grinder table, `x1 − v0·t`.
    pub const U1: usize = 0;
    /// Oscillating table with workpiece, `x2 − v0·t`.
    pub const U2: usize = 1;
    /// Oscillating table, vertical.
    pub const Z2: usize = 2;
    /// Oscillating table tilt α2y.
    pub const A2Y: usize = 3;
    /// Spindle centre of gravity, x.
    pub const X4: usize = 4;
    /// Spindle centre of gravity, z.
    pub const Z4: usize = 5;
    /// Spindle tilt α4z (moves the wheel along x).
    pub const A4Z: usize = 6;
    /// Spindle tilt α4x (moves the wheel along z).
    pub const A4X: usize = 7;
    pub const NAMES: [&str; super::NQ] = ["u1", "u2", "z2", "a2y", "x4", "z4", "a4z", "a4x"];
}

/// Indices of the aux values kept in the history.
pub mod aux {
    /// ζ: height of the surface left at the contact, relative to the pass's nominal
    /// cut, in the workpiece's frame (m).
    pub const SURFACE: usize = 0;
    /// W: radial wear of the wheel at the angle now in contact (m).
    pub const WHEEL_WEAR: usize = 1;
    /// ∫ζ dt from t = 0 (m·s), kept by the history with the contact filter only: the
    /// filter's mean over the contact length is the difference of two reads of it.
    pub const SURFACE_INTEGRAL: usize = 2;
}

/// ω0 = 2·v_s / d_s, the wheel's angular speed (eq. 11).
pub fn wheel_speed_rad_per_s(scene: &Scene) -> f64 {
    2.0 * scene.wheel.speed_m_per_s / (scene.wheel.diameter_mm * 1e-3)
}

/// The wheel's rotation frequency ω0/2π (Hz): its unbalance line and harmonics.
pub fn wheel_frequency_hz(scene: &Scene) -> f64 {
    wheel_speed_rad_per_s(scene) / (2.0 * PI)
}

/// τ_s = π·d_s / v_s, one wheel revolution (eq. 15).
pub fn wheel_delay_s(scene: &Scene) -> f64 {
    PI * scene.wheel.diameter_mm * 1e-3 / scene.wheel.speed_m_per_s
}

/// τ_p = L / v0, the time between two passes over the same point (eq. 14).
pub fn workpiece_delay_s(scene: &Scene) -> f64 {
    scene.process.workpiece_length_mm * 1e-3 / (scene.process.feed_m_per_min / 60.0)
}

/// One way of a reciprocating table, `(L + 3o)/v0`: cruising over the work and half
/// of each overrun, and reversing over the outer halves at `a = v0²/o`
/// (docs/model.md §9.5); `None` for continuous passes.
pub fn stroke_s(scene: &Scene) -> Option<f64> {
    let p = &scene.process;
    match (p.passes, p.overrun_mm) {
        (crate::scene::PassPattern::Reciprocating, Some(o)) => Some(passes::one_way_s(
            p.feed_m_per_min / 60.0,
            p.workpiece_length_mm * 1e-3,
            o * 1e-3,
        )),
        _ => None,
    }
}
