//! vibrogrind: surface grinding with and without a superimposed oscillation of the
//! workpiece, after "A Model and Application of Vibratory Surface Grinding".
//!
//! The flow: [`scene`] (file → validated parameters) → [`model`] (the grinder as a
//! delay system, on top of [`solver`]: Dormand–Prince with dense output and a delay
//! history that knows its discontinuities) → [`sim`] (passes, samples, metrics, the
//! stream of plain frames) → [`session`] (the simulation thread feeding a consumer)
//! → `viz` (feature `viewer`, the only module that imports rerun: the 3D machine,
//! plots and text). Beside `sim`: [`analysis`] (frequency response, dynamic relief,
//! refinement studies, the paper's reproduction), [`report`] (its markdown, SVG and
//! CSV) and [`sweep`] (independent jobs on all cores). No module imports one that
//! comes after it.

pub mod analysis;
pub mod model;
pub mod report;
pub mod scene;
pub mod session;
pub mod sim;
pub mod solver;
pub mod sweep;
#[cfg(feature = "viewer")]
pub mod viz;
