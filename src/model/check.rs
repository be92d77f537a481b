//! The model's own checks of a scene whose values are each plausible alone: the
//! machine's natural frequencies, what the step must resolve, and what must hold
//! between keys.

use std::f64::consts::PI;

use super::{Structure, wheel_delay_s, workpiece_delay_s};
use crate::scene::{ContactFilter, Issue, Mode, PassPattern, Scene, SurfaceIndex};

/// The largest `h·ω` allowed for the fastest natural mode: about six steps per period,
/// where DOPRI5's amplitude and phase errors per step are below 1e-3.
pub const MAX_STEP_TIMES_OMEGA: f64 = 1.0;

/// Fewer steps per pass than this cannot follow the surface of one pass.
pub const MIN_STEPS_PER_PASS: f64 = 10.0;
/// More steps than this in one run is a mistake, not a study (3600 s at 1e-4 s is
/// 3.6e7).
pub const MAX_STEPS_PER_RUN: f64 = 1e8;
/// The wheel in contact must run at least this many times faster than the work
/// (the speed ratio q = v_s/v_w): eq. (13)'s force grows as (v_w/v_s)^(2ε−1) and is
/// unbounded as the wheel stops, and grinding practice runs at q = 60–200 (Malkin &
/// Guo, *Grinding Technology*, ch. 1), creep feed higher still.
pub const MIN_SPEED_RATIO: f64 = 10.0;

/// The model's own checks of a scene whose values are each plausible: the machine
/// must have positive, finite natural frequencies; the step must resolve the wheel
/// delay (aux values are sampled at step ends), the machine's fastest mode, the
/// exciter and a pass; and a run must not take more than [`MAX_STEPS_PER_RUN`] steps.
pub fn check(scene: &Scene) -> Result<(), Issue> {
    options_agree(scene)?;
    run_and_wheel(scene)?;
    let f_max = natural_frequencies(scene)?;
    step_resolves(scene, f_max)
}

fn issue(key: &str, message: String) -> Issue {
    Issue {
        key: key.into(),
        message,
    }
}

/// The model options that need each other.
fn options_agree(scene: &Scene) -> Result<(), Issue> {
    if scene.process.surface == SurfaceIndex::Position
        && scene.contact.filter != ContactFilter::None
    {
        return Err(issue(
            "contact.filter",
            "the contact-length filter reads the surface by time; with process.surface = \"position\" it must be \"none\"".into(),
        ));
    }
    if scene.process.passes == PassPattern::Reciprocating
        && scene.process.surface != SurfaceIndex::Position
    {
        return Err(issue(
            "process.passes",
            "a reciprocating table meets the last pass at the same place, not after one pass period; set process.surface = \"position\"".into(),
        ));
    }
    Ok(())
}

/// A run of at least one step, and a wheel in contact that outruns the work.
fn run_and_wheel(scene: &Scene) -> Result<(), Issue> {
    let step_s = scene.solver.step_s;
    let shown = crate::scene::limits::shown;
    if scene.t_end_s < step_s {
        return Err(issue(
            "t_end_s",
            format!(
                "{} s is shorter than one step of solver.step_s = {} s: a run needs at least one step",
                shown(scene.t_end_s),
                shown(step_s)
            ),
        ));
    }
    if scene.process.in_contact {
        // The scene's own speeds, and every event's (a feed waits for the next pass):
        // the slowest wheel against the fastest feed, blamed on the key that sets it.
        let (mut key, mut slowest) = ("wheel.speed_m_per_s".to_string(), scene.wheel.speed_m_per_s);
        for (i, e) in scene.events.iter().enumerate() {
            if let Some(v) = e.wheel_speed_m_per_s.filter(|&v| v < slowest) {
                (key, slowest) = (format!("events[{i}].wheel_speed_m_per_s"), v);
            }
        }
        let fastest_feed = scene
            .events
            .iter()
            .filter_map(|e| e.feed_m_per_min)
            .fold(scene.process.feed_m_per_min, f64::max);
        let needed = MIN_SPEED_RATIO * fastest_feed / 60.0;
        if slowest < needed {
            return Err(issue(
                &key,
                format!(
                    "{} m/s with process.in_contact = true and process.feed_m_per_min = {} m/min: a wheel in contact must run {MIN_SPEED_RATIO}× faster than the work, at least {needed:.3} m/s (eq. 13's force is unbounded as it stops)",
                    shown(slowest),
                    shown(fastest_feed),
                ),
            ));
        }
    }
    Ok(())
}

/// The machine's natural frequencies in both modes, each positive and finite; the
/// fastest.
fn natural_frequencies(scene: &Scene) -> Result<f64, Issue> {
    let mut f_max: f64 = 0.0;
    for mode in [Mode::Conventional, Mode::Vibratory] {
        let structure = Structure::new(scene, mode);
        let freqs = structure.natural_frequencies_hz();
        if let Some((i, f)) = freqs
            .iter()
            .enumerate()
            .find(|(_, f)| !(f.is_finite() && **f > 0.0))
        {
            let section = structure.weakest_section(i);
            return Err(issue(
                section,
                format!(
                    "the masses and stiffnesses give the machine a natural frequency of {f} Hz (mode {} of {}, {} mode); each must be positive and finite",
                    i + 1,
                    freqs.len(),
                    mode.name()
                ),
            ));
        }
        f_max = freqs.into_iter().fold(f_max, f64::max);
    }
    Ok(f_max)
}

/// The step resolves the wheel delay, the fastest mode `f_max` (Hz), the exciter and
/// a pass, and a run takes at most [`MAX_STEPS_PER_RUN`] steps.
fn step_resolves(scene: &Scene, f_max: f64) -> Result<(), Issue> {
    let step_s = scene.solver.step_s;
    let shown = crate::scene::limits::shown;
    let tau_s = wheel_delay_s(scene);
    if scene.process.in_contact && step_s > tau_s {
        return Err(issue(
            "solver.step_s",
            format!(
                "{} s is longer than the wheel delay τ_s = {tau_s:.6} s",
                shown(step_s)
            ),
        ));
    }
    let h_max = MAX_STEP_TIMES_OMEGA / (2.0 * PI * f_max);
    if step_s > h_max {
        return Err(issue(
            "solver.step_s",
            format!(
                "{} s is too long for the fastest mode of the machine ({f_max:.0} Hz); use at most {h_max:.2e} s",
                shown(step_s)
            ),
        ));
    }
    // The exciter runs in vibratory mode, in compare scenes and after an event that
    // switches the vibration on; its fastest frequency must be resolved too.
    let vibrates = scene.mode == Mode::Vibratory
        || scene.compare
        || scene.events.iter().any(|e| e.vibration == Some(true));
    if vibrates {
        let f_exc = scene
            .events
            .iter()
            .filter_map(|e| e.exciter_frequency_hz)
            .fold(scene.exciter.frequency_hz, f64::max);
        let h_exc = MAX_STEP_TIMES_OMEGA / (2.0 * PI * f_exc);
        if step_s > h_exc {
            return Err(issue(
                "exciter.frequency_hz",
                format!(
                    "{} Hz is too fast for solver.step_s = {} s (h·2πf must be ≤ {MAX_STEP_TIMES_OMEGA}); use a step of at most {h_exc:.2e} s",
                    shown(f_exc),
                    shown(step_s)
                ),
            ));
        }
    }
    let tau_p = workpiece_delay_s(scene);
    if scene.process.in_contact && tau_p < MIN_STEPS_PER_PASS * step_s {
        return Err(issue(
            "process.feed_m_per_min",
            format!(
                "a pass of {tau_p:.3e} s (workpiece_length_mm / feed) is shorter than {MIN_STEPS_PER_PASS} steps of {} s",
                shown(step_s)
            ),
        ));
    }
    let steps = scene.t_end_s / step_s;
    if steps > MAX_STEPS_PER_RUN {
        return Err(issue(
            "solver.step_s",
            format!(
                "{} s over t_end_s = {} s makes {steps:.2e} steps, more than {MAX_STEPS_PER_RUN:.0e}",
                shown(step_s),
                shown(scene.t_end_s)
            ),
        ));
    }
    Ok(())
}
