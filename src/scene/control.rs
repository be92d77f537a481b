//! Changes to a running simulation: the typed controls (edits of the scene's
//! parameters), the ranges they may take, and the timed `[[events]]` of a scene.

use serde::{Deserialize, Serialize};

use super::{Mode, Scene};

/// One change of the process. Live controls and scene events are the same thing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Control {
    /// On: vibratory mode (table on its guideways, exciter running); off: conventional.
    Vibration(bool),
    ExciterFrequencyHz(f64),
    /// Target displacement amplitude of the oscillating table.
    ExciterAmplitudeUm(f64),
    /// Set depth of the grinding passes, from now on.
    DepthOfCutMm(f64),
    /// Table feed; a real grinder changes it at a table reversal, so it takes effect
    /// at the next pass start.
    FeedMPerMin(f64),
    WheelSpeedMPerS(f64),
}

/// Allowed ranges `(lo, hi]` of the numeric controls: what the exciter (50 µm) and a
/// surface grinder's drives can do, and what the solver's step resolves.
pub const FREQUENCY_HZ: (f64, f64) = (0.0, 2000.0);
pub const AMPLITUDE_UM: (f64, f64) = (-1e-12, 50.0);
pub const DEPTH_MM: (f64, f64) = (-1e-12, 0.1);
pub const FEED_M_PER_MIN: (f64, f64) = (1.0, 30.0);
pub const WHEEL_SPEED_M_PER_S: (f64, f64) = (5.0, 60.0);

fn within(name: &str, unit: &str, v: f64, (lo, hi): (f64, f64)) -> Result<(), String> {
    if v.is_finite() && v > lo && v <= hi {
        Ok(())
    } else {
        Err(format!(
            "{name} {v} {unit} is outside {} … {hi} {unit}",
            lo.max(0.0)
        ))
    }
}

impl Control {
    /// Refuses a value outside its range, with a message for the user.
    pub fn check(&self) -> Result<(), String> {
        match *self {
            Control::Vibration(_) => Ok(()),
            Control::ExciterFrequencyHz(v) => within("vibration frequency", "Hz", v, FREQUENCY_HZ),
            Control::ExciterAmplitudeUm(v) => within("vibration amplitude", "µm", v, AMPLITUDE_UM),
            Control::DepthOfCutMm(v) => within("depth of cut", "mm", v, DEPTH_MM),
            Control::FeedMPerMin(v) => within("table feed", "m/min", v, FEED_M_PER_MIN),
            Control::WheelSpeedMPerS(v) => within("wheel speed", "m/s", v, WHEEL_SPEED_M_PER_S),
        }
    }

    /// Writes the change into the scene and mode a run is using.
    pub fn apply(&self, scene: &mut Scene, mode: &mut Mode) {
        match *self {
            Control::Vibration(on) => {
                *mode = if on {
                    Mode::Vibratory
                } else {
                    Mode::Conventional
                };
            }
            Control::ExciterFrequencyHz(v) => scene.exciter.frequency_hz = v,
            Control::ExciterAmplitudeUm(v) => {
                scene.exciter.displacement_amplitude_um = Some(v);
                scene.exciter.force_amplitude_n = None;
            }
            Control::DepthOfCutMm(v) => scene.process.depth_of_cut_mm = v,
            Control::FeedMPerMin(v) => scene.process.feed_m_per_min = v,
            Control::WheelSpeedMPerS(v) => scene.wheel.speed_m_per_s = v,
        }
    }

    pub fn describe(&self) -> String {
        match *self {
            Control::Vibration(true) => "vibration on (vibratory mode)".into(),
            Control::Vibration(false) => "vibration off (conventional mode)".into(),
            Control::ExciterFrequencyHz(v) => format!("vibration frequency {v} Hz"),
            Control::ExciterAmplitudeUm(v) => format!("vibration amplitude {v} µm"),
            Control::DepthOfCutMm(v) => format!("depth of cut {v} mm"),
            Control::FeedMPerMin(v) => format!("table feed {v} m/min (from the next pass)"),
            Control::WheelSpeedMPerS(v) => format!("wheel speed {v} m/s"),
        }
    }
}

/// A timed change in a scene file:
///
/// ```toml
/// [[events]]
/// t_s = 0.5
/// vibration = true
/// ```
///
/// It applies at the first step boundary at or after `t_s`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Event {
    pub t_s: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vibration: Option<bool>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub exciter_frequency_hz: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub exciter_amplitude_um: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub depth_of_cut_mm: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub feed_m_per_min: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wheel_speed_m_per_s: Option<f64>,
}

impl Event {
    /// The controls this event applies, in a fixed order.
    pub fn controls(&self) -> Vec<Control> {
        let mut c = Vec::new();
        c.extend(self.vibration.map(Control::Vibration));
        c.extend(self.exciter_frequency_hz.map(Control::ExciterFrequencyHz));
        c.extend(self.exciter_amplitude_um.map(Control::ExciterAmplitudeUm));
        c.extend(self.depth_of_cut_mm.map(Control::DepthOfCutMm));
        c.extend(self.feed_m_per_min.map(Control::FeedMPerMin));
        c.extend(self.wheel_speed_m_per_s.map(Control::WheelSpeedMPerS));
        c
    }

    /// The event that applies `control` at `t_s`.
    pub fn from_control(t_s: f64, control: Control) -> Self {
        let mut e = Event {
            t_s,
            ..Event::default()
        };
        match control {
            Control::Vibration(v) => e.vibration = Some(v),
            Control::ExciterFrequencyHz(v) => e.exciter_frequency_hz = Some(v),
            Control::ExciterAmplitudeUm(v) => e.exciter_amplitude_um = Some(v),
            Control::DepthOfCutMm(v) => e.depth_of_cut_mm = Some(v),
            Control::FeedMPerMin(v) => e.feed_m_per_min = Some(v),
            Control::WheelSpeedMPerS(v) => e.wheel_speed_m_per_s = Some(v),
        }
        e
    }
}

/// The values the controls act on, as plotted in the recording.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlState {
    pub vibration: bool,
    pub exciter_frequency_hz: f64,
    pub exciter_amplitude_um: f64,
    pub depth_of_cut_mm: f64,
    pub feed_m_per_min: f64,
    pub wheel_speed_m_per_s: f64,
}

impl ControlState {
    /// The state once `control` is applied (what a panel shows before the next report).
    pub fn with(mut self, control: Control) -> Self {
        match control {
            Control::Vibration(v) => self.vibration = v,
            Control::ExciterFrequencyHz(v) => self.exciter_frequency_hz = v,
            Control::ExciterAmplitudeUm(v) => self.exciter_amplitude_um = v,
            Control::DepthOfCutMm(v) => self.depth_of_cut_mm = v,
            Control::FeedMPerMin(v) => self.feed_m_per_min = v,
            Control::WheelSpeedMPerS(v) => self.wheel_speed_m_per_s = v,
        }
        self
    }

    pub fn of(scene: &Scene, mode: Mode) -> Self {
        Self {
            vibration: mode == Mode::Vibratory,
            exciter_frequency_hz: scene.exciter.frequency_hz,
            exciter_amplitude_um: scene.exciter.displacement_amplitude_um.unwrap_or(f64::NAN),
            depth_of_cut_mm: scene.process.depth_of_cut_mm,
            feed_m_per_min: scene.process.feed_m_per_min,
            wheel_speed_m_per_s: scene.wheel.speed_m_per_s,
        }
    }
}

/// A scene that replays a live run: the scene it started from plus every change made,
/// as `[[events]]` at the times they took effect.
pub fn recorded_scene(
    base_file: &std::path::Path,
    events: &[Event],
) -> Result<String, toml::ser::Error> {
    #[derive(Serialize)]
    struct Recorded<'a> {
        extends: String,
        events: &'a [Event],
    }
    let text = toml::to_string(&Recorded {
        extends: base_file.display().to_string(),
        events,
    })?;
    Ok(format!(
        "# Recorded by `vibrogrind run --record-controls`: replays the live run exactly.\n{text}"
    ))
}
