//! The recording's names, each written once: the time line, and the entities that one
//! file logs and another lays out or reads (the views' origins, the blueprint's
//! contents). An entity only one file knows keeps its name there.

use crate::scene::Mode;

/// The time line every run is logged on (simulated seconds, as a duration).
pub const TIMELINE: &str = "sim_time";

/// The events of a run: pass starts and ends, changes, warnings (a text log).
pub const EVENTS: &str = "events";
/// The scene's parameters and, at the end, the results (markdown).
pub const INFO: &str = "info";
/// A lesson's captions, each from its time on (markdown).
pub const LESSON: &str = "lesson";
/// Each pass's verdict, a lane per mode.
pub const VERDICT: &str = "verdict";
/// The controllable parameters, plotted as steps.
pub const CONTROLS: &str = "controls";
/// The plotted series.
pub const PLOTS: &str = "plots";
/// The machines in 3D.
pub const MACHINE: &str = "machine";
/// What the spectra's marks are.
pub const SPECTRUM_KEY: &str = "spectrum/key";

/// Under a machine: the workpiece's top face, where the relief lies, its colour
/// legend, and the contact close-up's frame.
pub const SURFACE: &str = "table/osc/surface";
pub const SURFACE_LEGEND: &str = "table/osc/surface/legend";
pub const CONTACT: &str = "contact";

/// The root of one mode's machine.
pub fn machine(mode: Mode) -> String {
    format!("{MACHINE}/{}", mode.name())
}

/// One mode's verdict lane.
pub fn verdict(mode: Mode) -> String {
    format!("{VERDICT}/{}", mode.name())
}

/// One mode's plot of a control.
pub fn control(entity: &str, mode: Mode) -> String {
    format!("{CONTROLS}/{entity}/{}", mode.name())
}

/// A view's origin or contents for an entity path: rooted, `/path`.
pub fn rooted(path: &str) -> String {
    format!("/{path}")
}
