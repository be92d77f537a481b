//! Analyses built on the model, solver and simulation: the frequency response of
//! the idle machine, the dynamic relief between the two modes, refinement studies of
//! the solver settings, and the reproduction of the paper's cases (written by
//! [`crate::report`]).

pub mod convergence;
pub mod frf;
pub mod relief;
pub mod reproduce;
pub mod stability;
