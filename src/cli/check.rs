//! `vibrogrind check`: a scene's effective parameters, delays, forces and modes.

use std::path::Path;

use anyhow::Result;

use vibrogrind::model::Model;

use super::load;

pub(super) fn check(path: &Path) -> Result<()> {
    let scene = load(path)?;
    let model = Model::new(&scene, scene.mode);
    let freqs: Vec<String> = model
        .structure()
        .natural_frequencies_hz()
        .iter()
        .map(|f| format!("{f:.1}"))
        .collect();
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
    say!(
        "# exciter force A2 = {:.4} N ({} mode)",
        model.exciter_n(),
        scene.mode.name()
    )?;
    say!("# undamped natural frequencies (Hz): {}", freqs.join(", "))?;
    Ok(())
}
