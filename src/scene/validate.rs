//! Physical plausibility of a scene: every value is checked before the model sees it.
//! What needs the model (the step against the delays and the fastest mode) is checked
//! by `model::check`, through [`Scene::load_checked`].

use super::limits::LIMITS;
use super::{MAX_STRUCTURE_MODES, Origins, Scene, SceneError};

impl Scene {
    pub(super) fn validate_with(&self, origins: &Origins) -> Result<(), SceneError> {
        // Every numeric key against its range (`scene::limits`).
        for l in LIMITS {
            if let Some(v) = (l.value)(self) {
                l.check(v).map_err(|m| origins.key_error(l.key, m))?;
            }
        }
        let (w, p) = (&self.wheel, &self.process);
        if p.in_contact && w.speed_m_per_s <= 0.0 {
            return Err(origins.key_error(
                "wheel.speed_m_per_s",
                "must be > 0 while process.in_contact = true (a wheel that stands still cannot grind)",
            ));
        }
        if p.start == super::Start::SteadyCut
            && (!p.in_contact || p.passes == super::PassPattern::Reciprocating)
        {
            return Err(origins.key_error(
                "process.start",
                "\"steady_cut\" needs process.in_contact = true and passes = \"continuous\": the steady cut is the wheel grinding pass after pass without leaving the work",
            ));
        }
        if p.passes == super::PassPattern::Reciprocating && p.overrun_mm.is_none() {
            return Err(origins.key_error(
                "process.overrun_mm",
                "is needed with process.passes = \"reciprocating\": how far the table runs past each end of the workpiece before it reverses",
            ));
        }

        let e = &self.exciter;
        if e.force_amplitude_n.is_some() == e.displacement_amplitude_um.is_some() {
            return Err(origins.key_error(
                "exciter",
                "give exactly one of force_amplitude_n and displacement_amplitude_um",
            ));
        }
        self.validate_structure_modes(origins)?;
        for (i, e) in self.events.iter().enumerate() {
            let key = format!("events[{i}]");
            if !(e.t_s.is_finite() && e.t_s >= 0.0 && e.t_s <= self.t_end_s) {
                return Err(origins.key_error(
                    &format!("{key}.t_s"),
                    format!(
                        "must lie in 0 … t_end_s = {} s, got {}",
                        super::limits::shown(self.t_end_s),
                        super::limits::shown(e.t_s)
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
        for (i, c) in self.captions.iter().enumerate() {
            let key = format!("captions[{i}]");
            // A caption after the end is never shown (a shorter run of a lesson).
            if !(c.t_s.is_finite() && c.t_s >= 0.0) {
                return Err(origins.key_error(
                    &format!("{key}.t_s"),
                    format!("must be a time ≥ 0 s, got {}", super::limits::shown(c.t_s)),
                ));
            }
            if let Some(name) = c
                .placeholders()
                .find(|n| !super::PLACEHOLDERS.iter().any(|(known, _)| known == n))
            {
                let known: Vec<&str> = super::PLACEHOLDERS.iter().map(|(n, _)| *n).collect();
                return Err(origins.key_error(
                    &format!("{key}.text"),
                    format!(
                        "unknown placeholder `{{{}}}`; known: {}",
                        super::shorten_to(name, 40),
                        known.join(", ")
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Each of `[[structure_modes]]` against its ranges: at most
    /// [`MAX_STRUCTURE_MODES`], each with exactly one of stiffness and mass, and a
    /// shape that moves the contact.
    fn validate_structure_modes(&self, origins: &Origins) -> Result<(), SceneError> {
        if self.structure_modes.len() > MAX_STRUCTURE_MODES {
            return Err(origins.key_error(
                "structure_modes",
                format!(
                    "{} modes given; a machine given by its modes takes at most {MAX_STRUCTURE_MODES}",
                    self.structure_modes.len()
                ),
            ));
        }
        let range = |key: &str, v: f64, lo: f64, hi: f64, why: &str| -> Result<(), SceneError> {
            if v.is_finite() && v > lo && v <= hi {
                Ok(())
            } else {
                Err(origins.key_error(
                    key,
                    format!(
                        "must lie in ({lo:e}, {hi:e}] ({why}), got {}",
                        super::limits::shown(v)
                    ),
                ))
            }
        };
        for (i, m) in self.structure_modes.iter().enumerate() {
            let key = |name: &str| format!("structure_modes[{i}].{name}");
            range(
                &key("frequency_hz"),
                m.frequency_hz,
                0.0,
                1e4,
                "an impact test's band, up to 10 kHz",
            )?;
            if !(m.damping_ratio > 0.0 && m.damping_ratio < 1.0) {
                return Err(origins.key_error(
                    &key("damping_ratio"),
                    format!(
                        "must lie in (0, 1) (a damped mode that still oscillates), got {}",
                        super::limits::shown(m.damping_ratio)
                    ),
                ));
            }
            match (m.stiffness_n_per_m, m.mass_kg) {
                (Some(k), None) => range(
                    &key("stiffness_n_per_m"),
                    k,
                    1e3,
                    1e12,
                    "from a soft drive to a rigid steel structure",
                )?,
                (None, Some(mass)) => range(
                    &key("mass_kg"),
                    mass,
                    1e-3,
                    1e5,
                    "a gram to a hundred tonnes of modal mass",
                )?,
                _ => {
                    return Err(origins.key_error(
                        &format!("structure_modes[{i}]"),
                        "give exactly one of stiffness_n_per_m and mass_kg",
                    ));
                }
            }
            for (name, v) in [("shape_x", m.shape_x), ("shape_z", m.shape_z)] {
                if !(v.is_finite() && v.abs() <= 1e6) {
                    return Err(origins.key_error(
                        &key(name),
                        format!("must be a finite share, got {}", super::limits::shown(v)),
                    ));
                }
            }
            if m.shape_x.hypot(m.shape_z) == 0.0 {
                return Err(origins.key_error(
                    &key("shape_z"),
                    "shape_x and shape_z are both 0: the mode would not move the contact",
                ));
            }
        }
        Ok(())
    }
}
