//! `vibrogrind kinematics`: one grit's path and chip at a time of the run (the
//! paper's Fig. 5), per mode, beside the textbook's up-grinding formulas.

use std::path::PathBuf;

use anyhow::{Context, Result};

use vibrogrind::analysis::kinematics::{self, Kinematics};
use vibrogrind::model::workpiece_delay_s;
use vibrogrind::scene::Mode;

use super::load;

#[derive(clap::Args)]
pub(super) struct KinematicsArgs {
    scene: PathBuf,
    /// The time (s); default: the middle of the first pass.
    #[arg(long = "t")]
    t_s: Option<f64>,
    /// Both modes (a compare scene gives both anyway).
    #[arg(long)]
    compare: bool,
    /// Print one JSON object per mode, one per line.
    #[arg(long)]
    json: bool,
}

impl KinematicsArgs {
    pub(super) fn run(&self) -> Result<()> {
        let scene = load(&self.scene)?;
        let t_s = self.t_s.unwrap_or(0.5 * workpiece_delay_s(&scene));
        let modes = if self.compare || scene.compare {
            vec![Mode::Conventional, Mode::Vibratory]
        } else {
            vec![scene.mode]
        };
        for mode in modes {
            let k = kinematics::at(&scene, mode, t_s)
                .with_context(|| format!("{}: {} run", self.scene.display(), mode.name()))?;
            if self.json {
                say!("{}", serde_json::to_string(&k)?)?;
            } else {
                print_table(&k)?;
            }
        }
        Ok(())
    }
}

fn print_table(k: &Kinematics) -> Result<()> {
    let tb = &k.textbook;
    say!(
        "{} at t = {:.6} s (one grit, up-grinding; the textbook: Malkin & Guo)",
        k.mode,
        k.t_s
    )?;
    say!(
        "  depth {:.4} µm, wheel {:.1} m/s, ⌀ {} mm, grits {} mm apart, work {:.4} m/min",
        k.depth_um,
        k.wheel_speed_m_per_s,
        k.wheel_diameter_mm,
        k.grit_spacing_mm,
        k.work_speed_m_per_min
    )?;
    say!("  {:<28}{:>14}{:>14}", "", "this grit", "textbook")?;
    say!(
        "  {:<28}{:>14.5}{:>14.5}",
        "contact length (mm)",
        k.contact_length_mm,
        tb.contact_length_mm
    )?;
    say!(
        "  {:<28}{:>14.5}{:>14.5}",
        "max chip thickness (µm)",
        k.max_chip_thickness_um,
        tb.max_chip_thickness_um
    )?;
    say!(
        "  {:<28}{:>14.5}{:>14.5}",
        "mean chip thickness (µm)",
        k.mean_chip_thickness_um,
        tb.mean_chip_thickness_um
    )?;
    let angle = k
        .profile_angle_deg
        .map_or_else(|| "no chip".to_string(), |a| format!("{a:.4}"));
    say!(
        "  profile line against n: {angle}° (n: the {:.1} Hz mode, {:.1}° from vertical)",
        k.main_mode_hz,
        k.main_mode_angle_deg
    )?;
    if let Some(ranges) = &k.over_exciter_period {
        say!("  over one exciter period centred on t:")?;
        for (key, r) in ranges {
            say!("    {key:<28}{:>12.5} … {:.5}", r.min, r.max)?;
        }
    }
    if let Some(sh) = &k.share_of_exciter_period {
        say!(
            "  of the period: {:.1} % running backwards under the wheel, {:.1} % of the grits without a chip",
            100.0 * sh.running_backwards,
            100.0 * sh.without_chip
        )?;
    }
    Ok(())
}
