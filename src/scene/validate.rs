//! Physical plausibility of a scene: every value is checked before the model sees it.
//! What needs the model (the step against the delays and the fastest mode) is checked
//! by `model::check`, through [`Scene::load_checked`].

use super::{Origins, Scene, SceneError};

struct Check<'a> {
    origins: &'a Origins,
}

impl Check<'_> {
    fn finite(&self, key: &str, v: f64) -> Result<(), SceneError> {
        if v.is_finite() {
            Ok(())
        } else {
            Err(self
                .origins
                .key_error(key, format!("must be a finite number, got {v}")))
        }
    }
    fn positive(&self, key: &str, v: f64) -> Result<(), SceneError> {
        self.finite(key, v)?;
        if v > 0.0 {
            Ok(())
        } else {
            Err(self.origins.key_error(key, format!("must be > 0, got {v}")))
        }
    }
    fn non_negative(&self, key: &str, v: f64) -> Result<(), SceneError> {
        self.finite(key, v)?;
        if v >= 0.0 {
            Ok(())
        } else {
            Err(self.origins.key_error(key, format!("must be ≥ 0, got {v}")))
        }
    }
    /// `lo < v ≤ hi`.
    fn in_range(&self, key: &str, v: f64, lo: f64, hi: f64) -> Result<(), SceneError> {
        self.finite(key, v)?;
        if v > lo && v <= hi {
            Ok(())
        } else {
            Err(self
                .origins
                .key_error(key, format!("must be in ({lo}, {hi}], got {v}")))
        }
    }
}

impl Scene {
    pub(super) fn validate_with(&self, origins: &Origins) -> Result<(), SceneError> {
        let c = Check { origins };
        c.in_range("t_end_s", self.t_end_s, 0.0, 3600.0)?;

        let t = &self.table;
        c.positive("table.m1_kg", t.m1_kg)?;
        c.positive("table.k1_n_per_m", t.k1_n_per_m)?;
        c.non_negative("table.c1_ns_per_m", t.c1_ns_per_m)?;
        c.non_negative("table.friction_ns_per_m", t.friction_ns_per_m)?;

        let o = &self.oscillating_table;
        c.positive("oscillating_table.m2_kg", o.m2_kg)?;
        c.positive("oscillating_table.b2y_kg_m2", o.b2y_kg_m2)?;
        c.positive("oscillating_table.k2_blocked_n_per_m", o.k2_blocked_n_per_m)?;
        c.non_negative(
            "oscillating_table.c2_blocked_ns_per_m",
            o.c2_blocked_ns_per_m,
        )?;
        c.positive(
            "oscillating_table.k2_unblocked_n_per_m",
            o.k2_unblocked_n_per_m,
        )?;
        c.non_negative(
            "oscillating_table.c2_unblocked_ns_per_m",
            o.c2_unblocked_ns_per_m,
        )?;
        c.positive("oscillating_table.k6_n_per_m", o.k6_n_per_m)?;
        c.non_negative("oscillating_table.c6_ns_per_m", o.c6_ns_per_m)?;
        c.positive("oscillating_table.l1_m", o.l1_m)?;
        c.positive("oscillating_table.l2_m", o.l2_m)?;

        let s = &self.spindle;
        c.positive("spindle.mz_kg", s.mz_kg)?;
        c.positive("spindle.bz_kg_m2", s.bz_kg_m2)?;
        c.positive("spindle.k4x_n_per_m", s.k4x_n_per_m)?;
        c.positive("spindle.k5x_n_per_m", s.k5x_n_per_m)?;
        c.non_negative("spindle.c4x_ns_per_m", s.c4x_ns_per_m)?;
        c.non_negative("spindle.c5x_ns_per_m", s.c5x_ns_per_m)?;
        c.positive("spindle.k4z_n_per_m", s.k4z_n_per_m)?;
        c.positive("spindle.k5z_n_per_m", s.k5z_n_per_m)?;
        c.non_negative("spindle.c4z_ns_per_m", s.c4z_ns_per_m)?;
        c.non_negative("spindle.c5z_ns_per_m", s.c5z_ns_per_m)?;
        c.positive("spindle.l3_m", s.l3_m)?;
        c.positive("spindle.l4_m", s.l4_m)?;
        c.positive("spindle.l5_m", s.l5_m)?;

        let w = &self.wheel;
        c.positive("wheel.diameter_mm", w.diameter_mm)?;
        c.positive("wheel.width_mm", w.width_mm)?;
        c.non_negative("wheel.speed_m_per_s", w.speed_m_per_s)?;
        c.non_negative("wheel.mass_kg", w.mass_kg)?;
        c.non_negative("wheel.polar_inertia_kg_m2", w.polar_inertia_kg_m2)?;
        c.non_negative("wheel.eccentricity_um", w.eccentricity_um)?;
        c.non_negative(
            "wheel.wear_coefficient_mm3_per_n_m",
            w.wear_coefficient_mm3_per_n_m,
        )?;

        let k = &self.contact;
        c.positive("contact.k3_n_per_m", k.k3_n_per_m)?;
        c.in_range("contact.hertz_exponent", k.hertz_exponent, 0.0, 1.0)?;
        c.positive("contact.hertz_reference_force_n", k.hertz_reference_force_n)?;

        let p = &self.process;
        c.positive("process.feed_m_per_min", p.feed_m_per_min)?;
        c.non_negative("process.depth_of_cut_mm", p.depth_of_cut_mm)?;
        c.positive(
            "process.force_coefficient_n_per_mm2",
            p.force_coefficient_n_per_mm2,
        )?;
        c.in_range("process.epsilon", p.epsilon, 0.0, 1.0)?;
        c.non_negative("process.force_ratio", p.force_ratio)?;
        c.positive("process.workpiece_length_mm", p.workpiece_length_mm)?;
        if p.in_contact && w.speed_m_per_s <= 0.0 {
            return Err(origins.key_error(
                "wheel.speed_m_per_s",
                "must be > 0 while process.in_contact = true (a wheel that stands still cannot grind)",
            ));
        }

        let e = &self.exciter;
        c.positive("exciter.frequency_hz", e.frequency_hz)?;
        match (e.force_amplitude_n, e.displacement_amplitude_um) {
            (Some(a), None) => c.non_negative("exciter.force_amplitude_n", a)?,
            (None, Some(a)) => c.non_negative("exciter.displacement_amplitude_um", a)?,
            _ => {
                return Err(origins.key_error(
                    "exciter",
                    "give exactly one of force_amplitude_n and displacement_amplitude_um",
                ));
            }
        }

        let v = &self.solver;
        c.positive("solver.step_s", v.step_s)?;
        c.positive("solver.rtol", v.rtol)?;
        c.positive("solver.atol", v.atol)?;
        for (i, e) in self.events.iter().enumerate() {
            let key = format!("events[{i}]");
            if !(e.t_s.is_finite() && e.t_s >= 0.0 && e.t_s <= self.t_end_s) {
                return Err(origins.key_error(
                    &format!("{key}.t_s"),
                    format!(
                        "must lie in 0 … t_end_s = {} s, got {}",
                        self.t_end_s, e.t_s
                    ),
                ));
            }
            if e.controls().is_empty() {
                return Err(
                    origins.key_error(&key, "sets nothing; give at least one value besides t_s")
                );
            }
            for c in e.controls() {
                c.check().map_err(|m| origins.key_error(&key, m))?;
            }
            if self.compare && e.vibration.is_some() {
                return Err(origins.key_error(
                    &format!("{key}.vibration"),
                    "a compare scene runs both modes; switching the vibration needs compare = false",
                ));
            }
        }
        Ok(())
    }
}
