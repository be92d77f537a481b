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
    println!("# {} is valid. Effective parameters:", path.display());
    print!("{}", scene.to_toml());
    println!();
    println!("# Derived");
    println!(
        "# workpiece delay tau_p = {:.6} s",
        model.workpiece_delay_s()
    );
    println!("# wheel delay tau_s = {:.6} s", model.wheel_delay_s());
    println!(
        "# wheel speed omega0 = {:.2} rad/s",
        model.omega0_rad_per_s()
    );
    println!("# unbalance force A1 = {:.4} N", model.unbalance_n());
    println!(
        "# exciter force A2 = {:.4} N ({} mode)",
        model.exciter_n(),
        scene.mode.name()
    );
    println!("# undamped natural frequencies (Hz): {}", freqs.join(", "));
    Ok(())
}
