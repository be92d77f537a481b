//! The physical range of every numeric parameter, with its reason: one table, read by
//! scene validation, the live controls and the scene events alike. The ranges are
//! wide (a bench grinder to a large machine, a soft drive to a rigid steel
//! structure) so that what-if studies fit, and narrow enough that a typing slip
//! (1e308, 5e-324) or a nonsense value (a 1 m exciter stroke) is refused before it
//! reaches the model. README.md links this table as the scene's limits.

use super::Scene;

/// A parameter's range: `lo < v ≤ hi`, or `lo ≤ v ≤ hi` with `lo_inclusive`.
#[derive(Debug, Clone, Copy)]
pub struct Limit {
    pub key: &'static str,
    pub unit: &'static str,
    pub lo: f64,
    pub lo_inclusive: bool,
    pub hi: f64,
    pub reason: &'static str,
    /// Its value in a scene (`None` where it is not set, an optional key).
    pub value: fn(&Scene) -> Option<f64>,
}

impl Limit {
    /// The range as people write it: `(0, 2000] Hz`.
    pub fn describe(&self) -> String {
        let open = if self.lo_inclusive { '[' } else { '(' };
        let unit = if self.unit.is_empty() {
            String::new()
        } else {
            format!(" {}", self.unit)
        };
        format!("{open}{}, {}]{unit}", number(self.lo), number(self.hi))
    }

    pub fn contains(&self, v: f64) -> bool {
        v.is_finite() && (v > self.lo || (self.lo_inclusive && v == self.lo)) && v <= self.hi
    }

    /// Refuses a value outside the range, saying the range and why.
    pub fn check(&self, v: f64) -> Result<(), String> {
        if self.contains(v) {
            Ok(())
        } else {
            Err(format!(
                "must lie in {} ({}), got {}",
                self.describe(),
                self.reason,
                shown(v)
            ))
        }
    }
}

/// A value as a message echoes it: the shortest form that reads back as the same
/// number (`1e308`, `1.7e308`, `5e-324`, `0.005`, `2000`), where `{}` would write
/// out every digit of 1e308.
pub fn shown(v: f64) -> String {
    let s = format!("{v:?}");
    s.strip_suffix(".0")
        .map_or_else(|| s.clone(), str::to_string)
}

/// A bound as people read it: `2000`, `0.5`, `1e11`, `1e-7`.
fn number(v: f64) -> String {
    if v != 0.0 && (v.abs() >= 1e5 || v.abs() < 1e-3) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// The limit of `key`, if it has one.
pub fn limit(key: &str) -> Option<&'static Limit> {
    LIMITS.iter().find(|l| l.key == key)
}

const MASS: &str = "from a bench grinder's parts to a large machine's";
const INERTIA: &str = "of parts of a few grams to a few tonnes";
const STIFFNESS: &str = "from a soft drive to a rigid steel structure";
const DAMPING: &str = "from none to a heavily damped joint";
const LEVER: &str = "lever arms of a machine, a millimetre to two metres";

macro_rules! limit {
    ($key:literal, $unit:literal, $lo:expr, $incl:expr, $hi:expr, $reason:expr, |$s:ident| $get:expr) => {
        Limit {
            key: $key,
            unit: $unit,
            lo: $lo,
            lo_inclusive: $incl,
            hi: $hi,
            reason: $reason,
            value: |$s: &Scene| $get,
        }
    };
}

/// Every numeric key of a scene.
pub const LIMITS: &[Limit] = &[
    limit!(
        "t_end_s",
        "s",
        0.0,
        false,
        3600.0,
        "an hour of simulated time; longer studies are sweeps",
        |s| Some(s.t_end_s)
    ),
    limit!("table.m1_kg", "kg", 0.1, false, 1e5, MASS, |s| Some(
        s.table.m1_kg
    )),
    limit!(
        "table.k1_n_per_m",
        "N/m",
        1e3,
        false,
        1e11,
        STIFFNESS,
        |s| Some(s.table.k1_n_per_m)
    ),
    limit!(
        "table.c1_ns_per_m",
        "N·s/m",
        0.0,
        true,
        1e7,
        DAMPING,
        |s| Some(s.table.c1_ns_per_m)
    ),
    limit!(
        "table.friction_ns_per_m",
        "N·s/m",
        0.0,
        true,
        1e6,
        "the oil film of the guideways, none to very viscous",
        |s| Some(s.table.friction_ns_per_m)
    ),
    limit!(
        "oscillating_table.m2_kg",
        "kg",
        0.1,
        false,
        1e4,
        MASS,
        |s| Some(s.oscillating_table.m2_kg)
    ),
    limit!(
        "oscillating_table.b2y_kg_m2",
        "kg·m²",
        1e-5,
        false,
        1e3,
        INERTIA,
        |s| Some(s.oscillating_table.b2y_kg_m2)
    ),
    limit!(
        "oscillating_table.k2_blocked_n_per_m",
        "N/m",
        1e3,
        false,
        1e11,
        STIFFNESS,
        |s| Some(s.oscillating_table.k2_blocked_n_per_m)
    ),
    limit!(
        "oscillating_table.c2_blocked_ns_per_m",
        "N·s/m",
        0.0,
        true,
        1e7,
        DAMPING,
        |s| Some(s.oscillating_table.c2_blocked_ns_per_m)
    ),
    limit!(
        "oscillating_table.k2_unblocked_n_per_m",
        "N/m",
        1e3,
        false,
        1e11,
        STIFFNESS,
        |s| Some(s.oscillating_table.k2_unblocked_n_per_m)
    ),
    limit!(
        "oscillating_table.c2_unblocked_ns_per_m",
        "N·s/m",
        0.0,
        true,
        1e7,
        DAMPING,
        |s| Some(s.oscillating_table.c2_unblocked_ns_per_m)
    ),
    limit!(
        "oscillating_table.k6_n_per_m",
        "N/m",
        1e3,
        false,
        1e11,
        STIFFNESS,
        |s| Some(s.oscillating_table.k6_n_per_m)
    ),
    limit!(
        "oscillating_table.c6_ns_per_m",
        "N·s/m",
        0.0,
        true,
        1e7,
        DAMPING,
        |s| Some(s.oscillating_table.c6_ns_per_m)
    ),
    limit!(
        "oscillating_table.l1_m",
        "m",
        1e-3,
        false,
        2.0,
        LEVER,
        |s| Some(s.oscillating_table.l1_m)
    ),
    limit!(
        "oscillating_table.l2_m",
        "m",
        1e-3,
        false,
        2.0,
        LEVER,
        |s| Some(s.oscillating_table.l2_m)
    ),
    limit!("spindle.mz_kg", "kg", 0.1, false, 1e4, MASS, |s| Some(
        s.spindle.mz_kg
    )),
    limit!(
        "spindle.bz_kg_m2",
        "kg·m²",
        1e-5,
        false,
        1e3,
        INERTIA,
        |s| Some(s.spindle.bz_kg_m2)
    ),
    limit!(
        "spindle.k4x_n_per_m",
        "N/m",
        1e3,
        false,
        1e11,
        STIFFNESS,
        |s| Some(s.spindle.k4x_n_per_m)
    ),
    limit!(
        "spindle.k5x_n_per_m",
        "N/m",
        1e3,
        false,
        1e11,
        STIFFNESS,
        |s| Some(s.spindle.k5x_n_per_m)
    ),
    limit!(
        "spindle.c4x_ns_per_m",
        "N·s/m",
        0.0,
        true,
        1e7,
        DAMPING,
        |s| Some(s.spindle.c4x_ns_per_m)
    ),
    limit!(
        "spindle.c5x_ns_per_m",
        "N·s/m",
        0.0,
        true,
        1e7,
        DAMPING,
        |s| Some(s.spindle.c5x_ns_per_m)
    ),
    limit!(
        "spindle.k4z_n_per_m",
        "N/m",
        1e3,
        false,
        1e11,
        STIFFNESS,
        |s| Some(s.spindle.k4z_n_per_m)
    ),
    limit!(
        "spindle.k5z_n_per_m",
        "N/m",
        1e3,
        false,
        1e11,
        STIFFNESS,
        |s| Some(s.spindle.k5z_n_per_m)
    ),
    limit!(
        "spindle.c4z_ns_per_m",
        "N·s/m",
        0.0,
        true,
        1e7,
        DAMPING,
        |s| Some(s.spindle.c4z_ns_per_m)
    ),
    limit!(
        "spindle.c5z_ns_per_m",
        "N·s/m",
        0.0,
        true,
        1e7,
        DAMPING,
        |s| Some(s.spindle.c5z_ns_per_m)
    ),
    limit!("spindle.l3_m", "m", 1e-3, false, 2.0, LEVER, |s| Some(
        s.spindle.l3_m
    )),
    limit!("spindle.l4_m", "m", 1e-3, false, 2.0, LEVER, |s| Some(
        s.spindle.l4_m
    )),
    limit!("spindle.l5_m", "m", 1e-3, false, 2.0, LEVER, |s| Some(
        s.spindle.l5_m
    )),
    limit!(
        "wheel.diameter_mm",
        "mm",
        10.0,
        false,
        2000.0,
        "from a mounted point to a large surface-grinding wheel",
        |s| Some(s.wheel.diameter_mm)
    ),
    limit!(
        "wheel.width_mm",
        "mm",
        1.0,
        false,
        500.0,
        "the grinding width b_D of a wheel",
        |s| Some(s.wheel.width_mm)
    ),
    limit!(
        "wheel.speed_m_per_s",
        "m/s",
        0.0,
        true,
        200.0,
        "0 for a standing spindle; 200 m/s is beyond high-speed CBN grinding",
        |s| Some(s.wheel.speed_m_per_s)
    ),
    limit!("wheel.mass_kg", "kg", 0.0, true, 1000.0, MASS, |s| Some(
        s.wheel.mass_kg
    )),
    limit!(
        "wheel.polar_inertia_kg_m2",
        "kg·m²",
        0.0,
        true,
        1e3,
        INERTIA,
        |s| Some(s.wheel.polar_inertia_kg_m2)
    ),
    limit!(
        "wheel.eccentricity_um",
        "µm",
        0.0,
        true,
        1000.0,
        "a wheel's mass eccentricity, balanced to a millimetre off",
        |s| Some(s.wheel.eccentricity_um)
    ),
    limit!(
        "wheel.wear_coefficient_mm3_per_n_m",
        "mm³/(N·m)",
        0.0,
        true,
        1.0,
        "Archard wear, from none to a wheel that wears a thousand times faster than alumina on steel",
        |s| Some(s.wheel.wear_coefficient_mm3_per_n_m)
    ),
    limit!(
        "wheel.grit_spacing_mm",
        "mm",
        0.01,
        false,
        100.0,
        "successive cutting edges in one track, from touching grains of a fine wheel to a few per revolution",
        |s| Some(s.wheel.grit_spacing_mm)
    ),
    limit!(
        "contact.k3_n_per_m",
        "N/m",
        1e3,
        false,
        1e11,
        STIFFNESS,
        |s| Some(s.contact.k3_n_per_m)
    ),
    limit!(
        "contact.hertz_exponent",
        "",
        0.5,
        true,
        1.0,
        "ρ of eq. 17, δ ∝ F^ρ: 1/2 for rough surfaces (Greenwood & Williamson 1966), 2/3 for Hertz's point contact (Johnson 1985), 1 for a linear spring",
        |s| Some(s.contact.hertz_exponent)
    ),
    limit!(
        "contact.hertz_reference_force_n",
        "N",
        0.0,
        false,
        1e5,
        "a grinding force",
        |s| Some(s.contact.hertz_reference_force_n)
    ),
    limit!(
        "process.feed_m_per_min",
        "m/min",
        0.01,
        false,
        60.0,
        "creep-feed to fast reciprocating grinding",
        |s| Some(s.process.feed_m_per_min)
    ),
    limit!(
        "process.depth_of_cut_mm",
        "mm",
        0.0,
        true,
        1.0,
        "spark-out to a deep creep-feed cut",
        |s| Some(s.process.depth_of_cut_mm)
    ),
    limit!(
        "process.force_coefficient_n_per_mm2",
        "N/mm²",
        0.0,
        false,
        1e6,
        "K·C_st1^γ of eq. 13; 1505 for hardened steel",
        |s| Some(s.process.force_coefficient_n_per_mm2)
    ),
    limit!(
        "process.epsilon",
        "",
        0.1,
        false,
        1.0,
        "the depth exponent of eq. 13; Werner's lies in 0.5 … 1",
        |s| Some(s.process.epsilon)
    ),
    limit!(
        "process.force_ratio",
        "",
        0.0,
        true,
        1.5,
        "μ = F_t/F_n; 0.2 … 0.6 for alumina on steel",
        |s| Some(s.process.force_ratio)
    ),
    limit!(
        "process.workpiece_length_mm",
        "mm",
        0.1,
        false,
        1e4,
        "the ground length, up to ten metres",
        |s| Some(s.process.workpiece_length_mm)
    ),
    limit!(
        "process.overrun_mm",
        "mm",
        1.0,
        true,
        1000.0,
        "a table's run past the end of the work, where it reverses",
        |s| s.process.overrun_mm
    ),
    limit!(
        "exciter.frequency_hz",
        "Hz",
        0.0,
        false,
        2000.0,
        "what an oscillating table's exciter drives",
        |s| Some(s.exciter.frequency_hz)
    ),
    limit!(
        "exciter.force_amplitude_n",
        "N",
        0.0,
        true,
        1e4,
        "an exciter's force",
        |s| s.exciter.force_amplitude_n
    ),
    limit!(
        "exciter.displacement_amplitude_um",
        "µm",
        0.0,
        true,
        100.0,
        "an exciter's stroke",
        |s| s.exciter.displacement_amplitude_um
    ),
    limit!(
        "solver.step_s",
        "s",
        1e-7,
        true,
        1e-2,
        "below 1e-7 s a run takes millions of steps per second simulated",
        |s| Some(s.solver.step_s)
    ),
    limit!(
        "solver.rtol",
        "",
        1e-13,
        true,
        0.1,
        "near double precision to a rough 10 %",
        |s| Some(s.solver.rtol)
    ),
    limit!(
        "solver.atol",
        "",
        1e-20,
        true,
        1e-3,
        "in SI units of each state, metres and radians",
        |s| Some(s.solver.atol)
    ),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_limit_has_one_row_and_contains_the_paper_scene() {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper-conventional.toml");
        let scene = Scene::load(&path).unwrap();
        for (i, l) in LIMITS.iter().enumerate() {
            assert!(
                LIMITS[..i].iter().all(|o| o.key != l.key),
                "{} twice",
                l.key
            );
            if let Some(v) = (l.value)(&scene) {
                assert!(l.contains(v), "{} = {v} outside {}", l.key, l.describe());
            }
            assert!(!l.contains(f64::NAN) && !l.contains(f64::INFINITY));
        }
        let f = limit("exciter.frequency_hz").unwrap();
        assert_eq!(f.describe(), "(0, 2000] Hz");
        assert_eq!(limit("solver.step_s").unwrap().describe(), "[1e-7, 0.01] s");
        assert_eq!(
            limit("table.k1_n_per_m").unwrap().describe(),
            "(1000, 1e11] N/m"
        );
        assert!(f.check(0.0).unwrap_err().contains("(0, 2000] Hz"));
        assert!(limit("wheel.speed_m_per_s").unwrap().contains(0.0));
    }
}
