//! Analyses built on the model, solver and simulation: the frequency response of
//! the idle machine and the dynamic relief between the two modes.

pub mod frf;
pub mod relief;
