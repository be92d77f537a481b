//! Dynamic relief β: the mean force of the vibratory run over that of the
//! conventional run of an otherwise identical scene.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use serde::Serialize;

use crate::scene::{Mode, Scene};
use crate::sim::{Progress, RunMetrics, SimError, dynamic_relief, run_with_progress};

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
pub fn compare(scene: &Scene, progress: Option<&Progress>) -> Result<Comparison, SimError> {
    // Each run tells its own simulated time; the caller hears their sum, of twice
    // the run's length.
    let reached = Arc::new([AtomicU64::new(0), AtomicU64::new(0)]);
    let part = |i: usize| {
        progress.map(|p| {
            let (p, reached) = (p.clone(), Arc::clone(&reached));
            Progress::new(move |done, total| {
                reached[i].store(done.to_bits(), Ordering::Relaxed);
                let other = f64::from_bits(reached[1 - i].load(Ordering::Relaxed));
                p.report(done + other, 2.0 * total);
            })
        })
    };
    let (conv_progress, vib_progress) = (part(0), part(1));
    let (conventional, vibratory) = std::thread::scope(|s| {
        let vib = s.spawn(|| {
            run_with_progress(
                scene,
                Mode::Vibratory,
                usize::MAX,
                vib_progress.as_ref(),
                |_| {},
            )
        });
        let conv = run_with_progress(
            scene,
            Mode::Conventional,
            usize::MAX,
            conv_progress.as_ref(),
            |_| {},
        );
        (conv, vib.join())
    });
    let conventional = conventional?;
    let vibratory = match vibratory {
        Ok(result) => result?,
        Err(panic) => std::panic::resume_unwind(panic),
    };
    Ok(Comparison::of(conventional, vibratory))
}

impl Comparison {
    /// β over the whole run and pass by pass, of two runs of one scene.
    pub fn of(conventional: RunMetrics, vibratory: RunMetrics) -> Self {
        let ratio = |v: f64, c: f64| dynamic_relief(v, c).unwrap_or(f64::NAN);
        Self {
            beta: ratio(vibratory.mean_fn_n, conventional.mean_fn_n),
            beta_per_pass: conventional
                .passes
                .iter()
                .zip(&vibratory.passes)
                .map(|(c, v)| ratio(v.mean_fn_n, c.mean_fn_n))
                .collect(),
            conventional,
            vibratory,
        }
    }
}
