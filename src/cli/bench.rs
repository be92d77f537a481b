//! `vibrogrind bench`: the simulation alone, timed.

use std::path::Path;
use std::time::Instant;

use anyhow::Result;

use vibrogrind::analysis::stability::chart::{self, ChartAxis};
use vibrogrind::analysis::stability::{self, twin};
use vibrogrind::scene::Mode;
use vibrogrind::sim::Simulation;

use super::load;

pub(super) fn bench(path: &Path, repeat: u32, stability: bool) -> Result<()> {
    let scene = load(path)?;
    if stability {
        return bench_stability(&scene);
    }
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
    say!("scene = {}", path.display())?;
    say!("mode = {}", scene.mode.name())?;
    say!("steps = {steps}")?;
    say!("sim_time_s = {}", scene.t_end_s)?;
    say!("wall_s = {best:.6}")?;
    say!("realtime_factor = {:.1}", scene.t_end_s / best)?;
    say!("history_values = {history}")?;
    Ok(())
}

/// The stability analysis' figures: a 100 × 100 conventional chart, a 20 × 20
/// vibratory chart and the twin-run validation, on the scene (both modes).
fn bench_stability(scene: &vibrogrind::scene::Scene) -> Result<()> {
    let axis = |s: &str| -> Result<ChartAxis> { s.parse().map_err(anyhow::Error::msg) };
    let mut conventional = scene.clone();
    conventional.mode = Mode::Conventional;
    let mut vibratory = scene.clone();
    vibratory.mode = Mode::Vibratory;
    let start = Instant::now();
    let c = chart::chart(
        &conventional,
        &axis("depth_um=1:20:100")?,
        &axis("work_speed_m_per_min=1:20:100")?,
        None,
    )?;
    say!("conventional_chart_points = {}", c.points.len())?;
    say!(
        "conventional_chart_wall_s = {:.3}",
        start.elapsed().as_secs_f64()
    )?;
    let start = Instant::now();
    let v = chart::chart(
        &vibratory,
        &axis("exciter_frequency_hz=50:400:20")?,
        &axis("exciter_amplitude_um=0:30:20")?,
        None,
    )?;
    say!("vibratory_chart_points = {}", v.points.len())?;
    say!(
        "vibratory_chart_wall_s = {:.3}",
        start.elapsed().as_secs_f64()
    )?;
    let start = Instant::now();
    for s in [&conventional, &vibratory] {
        let a = stability::analyse(s, &stability::Options::default())?;
        let f = a
            .rightmost_root
            .map_or(a.chatter_frequency_hz, |r| r.frequency_hz);
        twin::measure(s, s.mode, &[f], twin::SEED_M, twin::PASSES, twin::SKIP)?;
    }
    say!(
        "twin_validation_both_modes_wall_s = {:.3}",
        start.elapsed().as_secs_f64()
    )?;
    Ok(())
}
