//! `vibrogrind check`: a scene's effective parameters, delays, forces and modes.

use std::path::{Path, PathBuf};

use anyhow::Result;

use vibrogrind::model::{Model, Structure};
use vibrogrind::scene::{Control, Mode};

use super::load;

#[derive(clap::Args)]
pub(super) struct CheckArgs {
    scene: PathBuf,
    /// Print the derived figures and the modes as one JSON object instead.
    #[arg(long)]
    json: bool,
}

impl CheckArgs {
    pub(super) fn run(&self) -> Result<()> {
        if self.json {
            check_json(&self.scene)
        } else {
            check(&self.scene)
        }
    }
}

/// The derived figures of [`check`], and each mode's frequency and energy shares by
/// coordinate, with the table blocked and released.
fn check_json(path: &Path) -> Result<()> {
    let scene = load(path)?;
    let model = Model::new(&scene, scene.mode);
    let modes = |mode: Mode| -> Vec<serde_json::Value> {
        let structure = Structure::new(&scene, mode);
        structure
            .modes()
            .iter()
            .map(|m| {
                let shares: serde_json::Map<String, serde_json::Value> = m
                    .shares
                    .iter()
                    .map(|&(i, s)| (structure.coordinate_words(i), s.into()))
                    .collect();
                // JSON has no infinity: a mode that does not move the contact in a
                // direction has no stiffness there (null).
                let finite = |k: f64| k.is_finite().then_some(k);
                serde_json::json!({
                    "frequency_hz": m.frequency_hz,
                    "damping_ratio": m.damping_ratio,
                    "contact_stiffness_x_n_per_m": finite(m.contact_stiffness_n_per_m[0]),
                    "contact_stiffness_z_n_per_m": finite(m.contact_stiffness_n_per_m[1]),
                    "shares": shares,
                })
            })
            .collect()
    };
    let v = serde_json::json!({
        "scene": path.display().to_string(),
        "workpiece_delay_s": model.workpiece_delay_s(),
        "wheel_delay_s": model.wheel_delay_s(),
        "omega0_rad_per_s": model.omega0_rad_per_s(),
        "unbalance_n": model.unbalance_n(),
        "exciter_n": Model::new(&scene, Mode::Vibratory).exciter_n(),
        "modes_table_blocked": modes(Mode::Conventional),
        "modes_table_released": modes(Mode::Vibratory),
    });
    say!("{}", serde_json::to_string_pretty(&v)?)?;
    Ok(())
}

fn check(path: &Path) -> Result<()> {
    let scene = load(path)?;
    let model = Model::new(&scene, scene.mode);
    say!("# {} is valid. Effective parameters:", path.display())?;
    say_raw!("{}", scene.to_toml())?;
    say!()?;
    say!("# Derived")?;
    say!(
        "# workpiece delay tau_p = {:.6} s",
        model.workpiece_delay_s()
    )?;
    say!("# wheel delay tau_s = {:.6} s", model.wheel_delay_s())?;
    say!(
        "# wheel speed omega0 = {:.2} rad/s",
        model.omega0_rad_per_s()
    )?;
    say!("# unbalance force A1 = {:.4} N", model.unbalance_n())?;
    // The exciter's force in the mode that runs it, whatever mode the run starts in.
    let exciting = Model::new(&scene, Mode::Vibratory);
    say!(
        "# exciter force A2 = {:.4} N for {} µm at {} Hz ({})",
        exciting.exciter_n(),
        scene
            .exciter
            .displacement_amplitude_um
            .map_or_else(|| "the force given".into(), |a| a.to_string()),
        scene.exciter.frequency_hz,
        match (scene.mode, scene.compare) {
            (_, true) => "the vibratory run of the compare scene",
            (Mode::Vibratory, false) => "vibratory mode, from the start",
            (Mode::Conventional, false)
                if scene.events.iter().any(|e| e.vibration == Some(true)) =>
            {
                "conventional at the start; an event switches it on"
            }
            (Mode::Conventional, false) => "not used: the scene runs conventional",
        }
    )?;
    if scene.events.is_empty() {
        say!("# events: none")?;
    } else {
        say!("# events, in time order:")?;
        let mut events: Vec<_> = scene.events.iter().collect();
        events.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
        for e in events {
            let changes: Vec<String> = e.controls().iter().map(Control::describe).collect();
            say!("#   t = {} s: {}", e.t_s, changes.join("; "))?;
        }
    }
    for (mode, title) in [
        (Mode::Conventional, "table blocked (conventional)"),
        (Mode::Vibratory, "table on its guideways (vibratory)"),
    ] {
        say!(
            "# natural modes, {title}, not spinning: frequency (undamped), damping ratio, modal stiffness between wheel and workpiece along x and z, and the coordinates that carry the mode:"
        )?;
        let structure = Structure::new(&scene, mode);
        for m in structure.modes() {
            let parts: Vec<String> = m
                .shares
                .iter()
                .map(|&(i, s)| format!("{} {:.0} %", structure.coordinate_words(i), 100.0 * s))
                .collect();
            // A stiffness above 1e12 N/m is a mode that all but misses the contact.
            let k = |k: f64| {
                if k < 1e12 {
                    format!("{k:.3e}")
                } else {
                    "-".into()
                }
            };
            say!(
                "#   {:>7.1} Hz  ζ = {:.4}  k_x = {:>9}  k_z = {:>9} N/m: {}",
                m.frequency_hz,
                m.damping_ratio,
                k(m.contact_stiffness_n_per_m[0]),
                k(m.contact_stiffness_n_per_m[1]),
                parts.join(", ")
            )?;
        }
    }
    Ok(())
}
