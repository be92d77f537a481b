//! `vibrogrind bench`: the simulation alone, timed.

use std::path::Path;
use std::time::Instant;

use anyhow::Result;

use vibrogrind::sim::Simulation;

use super::load;

pub(super) fn bench(path: &Path, repeat: u32) -> Result<()> {
    let scene = load(path)?;
    let mut best = f64::INFINITY;
    let mut steps = 0;
    let mut history = 0;
    for _ in 0..repeat.max(1) {
        let start = Instant::now();
        let mut sim = Simulation::new(&scene, scene.mode)?;
        while !sim.done() {
            sim.advance()?;
        }
        best = best.min(start.elapsed().as_secs_f64());
        steps = sim.stats().accepted_steps;
        history = sim.history_len();
    }
    println!("scene = {}", path.display());
    println!("mode = {}", scene.mode.name());
    println!("steps = {steps}");
    println!("sim_time_s = {}", scene.t_end_s);
    println!("wall_s = {best:.6}");
    println!("realtime_factor = {:.1}", scene.t_end_s / best);
    println!("history_values = {history}");
    Ok(())
}
