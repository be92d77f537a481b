//! vibrogrind: surface grinding with and without a superimposed oscillation of the
//! workpiece, after "A Model and Application of Vibratory Surface Grinding".
//!
//! The flow: [`scene`] (file → validated parameters) → [`model`] (the grinder as a
//! delay system, on top of [`solver`]: Dormand–Prince with dense output and a delay
//! history that knows its discontinuities) → [`sim`] (passes, samples, metrics,
//! spectra) → [`session`] (the simulation thread: the stream of plain frames, with
//! everything a run shows computed once, each pass's report, the live figures, the
//! grits' chips and the captions) → `viz` (feature `viewer`, the only module that
//! imports rerun; it draws what it is sent and computes nothing). Beside `sim`:
//! [`jobs`] (independent jobs on all cores), [`analysis`] (frequency response, dynamic
//! relief, refinement studies, stability, grit kinematics; the session reports with
//! them), [`sweep`] (parameter studies in shards), [`reproduce`] (the paper's cases)
//! and [`report`] (their markdown, SVG and CSV, and the figures the viewer draws of
//! them). [`parts`] draws the machine's parts for the viewer (the generator of
//! `assets/`).
//!
//! Layers, lowest first (a module imports only those before it; `tests/layers.rs`
//! checks every `crate::` path against this line):
//! scene, solver, model, sim, jobs, analysis, session, sweep, reproduce, report, parts, viz

pub mod analysis;
pub mod jobs;
pub mod model;
pub mod parts;
pub mod report;
pub mod reproduce;
pub mod scene;
pub mod session;
pub mod sim;
pub mod solver;
pub mod sweep;
#[cfg(feature = "viewer")]
pub mod viz;
