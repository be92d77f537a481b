//! vibrogrind: surface grinding with and without a superimposed oscillation of the
//! workpiece, after "A Model and Application of Vibratory Surface Grinding".
//!
//! The flow: [`scene`] (file → validated parameters) → [`model`] (the grinder as a
//! delay system) → [`solver`] (Dormand–Prince with dense output and delay history) →
//! [`sim`] (passes and samples). [`analysis`] holds the frequency response and the
//! dynamic relief. [`viz`] is the only module that imports rerun: it turns the
//! simulation thread's plain frames into the 3D machine, plots and text.

pub mod analysis;
pub mod model;
pub mod report;
pub mod scene;
pub mod sim;
pub mod solver;
pub mod sweep;
#[cfg(feature = "viewer")]
pub mod viz;
