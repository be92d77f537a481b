//! Analyses built on the model, solver and simulation: the frequency response of
//! the idle machine, the dynamic relief between the two modes, refinement studies of
//! the solver settings and the linear stability of the regenerative loop.

pub mod contour;
pub mod convergence;
pub mod frf;
pub mod kinematics;
pub mod relief;
pub mod stability;
