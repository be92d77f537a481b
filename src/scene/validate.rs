//! Physical plausibility of a scene: every value is checked before the model sees it.
//! What needs the model (the step against the delays and the fastest mode) is checked
//! by `model::check`, through [`Scene::load_checked`].

use super::limits::LIMITS;
use super::{Origins, Scene, SceneError};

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
}
