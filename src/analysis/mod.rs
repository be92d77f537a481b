//! Analyses built on the model, solver and simulation: the frequency response of
//! the idle machine, modes fitted to a measured one, the dynamic relief between the
//! two modes, refinement studies of the solver settings and the linear stability of
//! the regenerative loop.

pub mod contour;
pub mod convergence;
pub mod frf;
pub mod kinematics;
pub mod modal_fit;
pub mod relief;
pub mod stability;
pub mod work_precision;
