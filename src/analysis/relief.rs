//! Dynamic relief β: the mean force of the vibratory run over that of the
//! conventional run of an otherwise identical scene.

use serde::Serialize;

use crate::scene::{Mode, Scene};
use crate::sim::{RunMetrics, SimError, dynamic_relief, run};

/// Both modes of one scene and the relief between them.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Comparison {
    pub conventional: RunMetrics,
    pub vibratory: RunMetrics,
    /// Mean F_n (vibratory) / mean F_n (conventional), over the whole run.
    pub beta: f64,
    /// The same ratio pass by pass.
    pub beta_per_pass: Vec<f64>,
}

/// Runs the scene in both modes, one thread each.
pub fn compare(scene: &Scene) -> Result<Comparison, SimError> {
    let (conventional, vibratory) = std::thread::scope(|s| {
        let vib = s.spawn(|| run(scene, Mode::Vibratory, usize::MAX, |_| {}));
        let conv = run(scene, Mode::Conventional, usize::MAX, |_| {});
        (conv, vib.join())
    });
    let conventional = conventional?;
    let vibratory = match vibratory {
        Ok(result) => result?,
        Err(panic) => std::panic::resume_unwind(panic),
    };
    let ratio = |v: f64, c: f64| dynamic_relief(v, c).unwrap_or(f64::NAN);
    Ok(Comparison {
        beta: ratio(vibratory.mean_fn_n, conventional.mean_fn_n),
        beta_per_pass: conventional
            .passes
            .iter()
            .zip(&vibratory.passes)
            .map(|(c, v)| ratio(v.mean_fn_n, c.mean_fn_n))
            .collect(),
        conventional,
        vibratory,
    })
}
