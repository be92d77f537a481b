//! Changes to a running simulation, each defined once: the table of [`CONTROLS`]
//! (`controls!` below) gives every control its variant of [`Control`], its field of a
//! scene's `[[events]]` ([`Event`]) and of [`ControlState`], its label, unit, scene
//! key and limit, its keys and step on the control panel, its plot in the recording,
//! its wording in the events, and its effect on the scene. The panel, the viewer, the
//! events and the stability charts read this table; adding a control is one row.

use serde::{Deserialize, Serialize};

use super::{Mode, Scene, limits};

/// What a control is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Kind {
    /// An on/off switch, toggled by `key`, with the words for each state.
    Switch {
        key: char,
        on: &'static str,
        off: &'static str,
    },
    /// A number in `unit` that must lie in the limit of `scene_key` (and be positive
    /// if `positive`), stepped by `step` with the panel's keys (lower, raise); one
    /// that `waits_for_next_pass` takes effect at the next pass start, as a real
    /// grinder's feed changes at a table reversal.
    Number {
        unit: &'static str,
        scene_key: &'static str,
        keys: (char, char),
        step: f64,
        positive: bool,
        waits_for_next_pass: bool,
    },
}

/// How a control is plotted in the recording (as steps): its entity under
/// `controls/`, its legend with the unit shown, and the factor from its unit to that.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plot {
    pub entity: &'static str,
    pub legend: &'static str,
    pub factor: f64,
}

/// One row of the table of controls.
#[derive(Debug, Clone, Copy)]
pub struct ControlRow {
    /// Its field in a scene's events and in [`ControlState`].
    pub name: &'static str,
    /// Its name for people.
    pub label: &'static str,
    pub kind: Kind,
    pub plot: Plot,
    /// The control that sets it to a value (a switch: on from 0.5).
    pub set: fn(f64) -> Control,
    /// Its value in a state (a switch: 1 on, 0 off).
    pub get: fn(&ControlState) -> f64,
}

impl ControlRow {
    /// The row of the control that sets `name`.
    pub fn named(name: &str) -> Option<&'static ControlRow> {
        CONTROLS.iter().find(|r| r.name == name)
    }

    /// Its value in `state` as people read it: "on", "140 Hz".
    pub fn shown(&self, state: &ControlState) -> String {
        let v = (self.get)(state);
        match self.kind {
            Kind::Switch { .. } => (if v >= 0.5 { "on" } else { "off" }).into(),
            Kind::Number { unit, .. } => with_unit(v, unit),
        }
    }

    /// What its keys do, for the panel's help: "v vibration on/off",
    /// "f/F vibration frequency -/+10 Hz".
    pub fn help(&self) -> String {
        match self.kind {
            Kind::Switch { key, .. } => format!("{key} {} on/off", self.label),
            Kind::Number {
                keys: (lower, raise),
                step,
                unit,
                ..
            } => format!(
                "{lower}/{raise} {} -/+{}",
                self.label,
                with_unit(step, unit)
            ),
        }
    }

    /// The change a panel key asks for in `state`, if the key is this control's.
    pub fn on_key(&self, key: char, state: &ControlState) -> Option<Control> {
        let v = (self.get)(state);
        match self.kind {
            Kind::Switch { key: k, .. } if k == key => Some((self.set)(1.0 - v)),
            Kind::Number {
                keys: (lower, raise),
                step,
                ..
            } if key == lower || key == raise => {
                Some((self.set)(if key == raise { v + step } else { v - step }))
            }
            _ => None,
        }
    }
}

/// A value with its unit as people write it: "140 Hz", "0.4" (no unit).
fn with_unit(v: f64, unit: &str) -> String {
    if unit.is_empty() {
        limits::shown(v)
    } else {
        format!("{} {unit}", limits::shown(v))
    }
}

/// A control's value: a number or a switch, as a number where one is needed.
trait Value: Copy {
    fn from_f64(v: f64) -> Self;
    fn to_f64(self) -> f64;
}

impl Value for f64 {
    fn from_f64(v: f64) -> Self {
        v
    }
    fn to_f64(self) -> f64 {
        self
    }
}

impl Value for bool {
    fn from_f64(v: f64) -> Self {
        v >= 0.5
    }
    fn to_f64(self) -> f64 {
        f64::from(u8::from(self))
    }
}

/// Defines the controls from their rows: the [`Control`] variants (serialised by
/// their field names, `{"exciter_frequency_hz": 140.0}`), the [`Event`] fields, the
/// [`ControlState`] fields, the table [`CONTROLS`] and what reads a row's value from
/// a scene or writes it into one.
macro_rules! controls {
    ($(
        $(#[doc = $doc:literal])*
        $variant:ident($ty:ty) => $field:ident {
            label: $label:literal,
            kind: $kind:expr,
            plot: ($entity:literal, $legend:literal, $factor:expr),
            of: |$gs:ident, $gm:ident| $get:expr,
            apply: |$ss:ident, $sm:ident, $sv:ident| $set:expr $(,)?
        }
    ),* $(,)?) => {
        /// One change of the process. Live controls and scene events are the same
        /// thing.
        #[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
        #[serde(rename_all = "snake_case")]
        pub enum Control {
            $($(#[doc = $doc])* $variant($ty),)*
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
            $(
                $(#[doc = $doc])*
                #[serde(default, skip_serializing_if = "Option::is_none")]
                pub $field: Option<$ty>,
            )*
        }

        /// The values the controls act on, as plotted in the recording.
        #[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
        pub struct ControlState {
            $($(#[doc = $doc])* pub $field: $ty,)*
        }

        /// Every control, in the order of the panel and the plots.
        pub const CONTROLS: &[ControlRow] = &[$(
            ControlRow {
                name: stringify!($field),
                label: $label,
                kind: $kind,
                plot: Plot { entity: $entity, legend: $legend, factor: $factor },
                set: |v| Control::$variant(<$ty as Value>::from_f64(v)),
                get: |s| s.$field.to_f64(),
            },
        )*];

        impl Control {
            /// The field it sets.
            pub fn name(&self) -> &'static str {
                match self {
                    $(Control::$variant(_) => stringify!($field),)*
                }
            }

            /// Its value (a switch: 1 on, 0 off).
            pub fn value(&self) -> f64 {
                match *self {
                    $(Control::$variant(v) => v.to_f64(),)*
                }
            }

            /// Writes the change into the scene and mode a run is using.
            pub fn apply(&self, scene: &mut Scene, mode: &mut Mode) {
                match *self {
                    $(Control::$variant(v) => {
                        let ($ss, $sm, $sv) = (scene, mode, v);
                        $set;
                    })*
                }
            }
        }

        impl Event {
            /// The controls this event applies, in the table's order.
            pub fn controls(&self) -> Vec<Control> {
                let mut c = Vec::new();
                $(c.extend(self.$field.map(Control::$variant));)*
                c
            }

            /// The event that applies `control` at `t_s`.
            pub fn from_control(t_s: f64, control: Control) -> Self {
                let mut e = Event { t_s, ..Event::default() };
                match control {
                    $(Control::$variant(v) => e.$field = Some(v),)*
                }
                e
            }
        }

        impl ControlState {
            /// The state once `control` is applied (what a panel shows before the
            /// next report).
            pub fn with(mut self, control: Control) -> Self {
                match control {
                    $(Control::$variant(v) => self.$field = v,)*
                }
                self
            }

            /// The values in force in a run of `scene` on `mode`'s machine.
            pub fn of(scene: &Scene, mode: Mode) -> Self {
                Self {
                    $($field: { let ($gs, $gm) = (scene, mode); $get },)*
                }
            }
        }
    };
}

controls! {
    /// On: vibratory mode (table on its guideways, exciter running); off:
    /// conventional.
    Vibration(bool) => vibration {
        label: "vibration",
        kind: Kind::Switch {
            key: 'v',
            on: "vibration on (vibratory mode)",
            off: "vibration off (conventional mode)",
        },
        plot: ("vibration", "vibration on (1) / off (0)", 1.0),
        of: |_scene, mode| mode == Mode::Vibratory,
        apply: |_scene, mode, on| *mode = if on { Mode::Vibratory } else { Mode::Conventional },
    },
    /// The exciter's frequency (Hz).
    ExciterFrequencyHz(f64) => exciter_frequency_hz {
        label: "vibration frequency",
        kind: Kind::Number {
            unit: "Hz",
            scene_key: "exciter.frequency_hz",
            keys: ('f', 'F'),
            step: 10.0,
            positive: false,
            waits_for_next_pass: false,
        },
        plot: ("exciter_frequency", "vibration frequency (Hz)", 1.0),
        of: |scene, _mode| scene.exciter.frequency_hz,
        apply: |scene, _mode, v| scene.exciter.frequency_hz = v,
    },
    /// Target displacement amplitude of the oscillating table (µm).
    ExciterAmplitudeUm(f64) => exciter_amplitude_um {
        label: "vibration amplitude",
        kind: Kind::Number {
            unit: "µm",
            scene_key: "exciter.displacement_amplitude_um",
            keys: ('a', 'A'),
            step: 1.0,
            positive: false,
            waits_for_next_pass: false,
        },
        plot: ("exciter_amplitude", "vibration amplitude (µm)", 1.0),
        of: |scene, _mode| scene.exciter.displacement_amplitude_um.unwrap_or(f64::NAN),
        apply: |scene, _mode, v| {
            scene.exciter.displacement_amplitude_um = Some(v);
            scene.exciter.force_amplitude_n = None;
        },
    },
    /// Set depth of the grinding passes, from now on (mm).
    DepthOfCutMm(f64) => depth_of_cut_mm {
        label: "depth of cut",
        kind: Kind::Number {
            unit: "mm",
            scene_key: "process.depth_of_cut_mm",
            keys: ('d', 'D'),
            step: 0.001,
            positive: false,
            waits_for_next_pass: false,
        },
        plot: ("depth_of_cut", "set depth of cut (µm)", 1e3),
        of: |scene, _mode| scene.process.depth_of_cut_mm,
        apply: |scene, _mode, v| scene.process.depth_of_cut_mm = v,
    },
    /// Table feed (m/min); a real grinder changes it at a table reversal, so it
    /// takes effect at the next pass start.
    FeedMPerMin(f64) => feed_m_per_min {
        label: "table feed",
        kind: Kind::Number {
            unit: "m/min",
            scene_key: "process.feed_m_per_min",
            keys: ('e', 'E'),
            step: 1.0,
            positive: false,
            waits_for_next_pass: true,
        },
        plot: ("feed", "table feed (m/min)", 1.0),
        of: |scene, _mode| scene.process.feed_m_per_min,
        apply: |scene, _mode, v| scene.process.feed_m_per_min = v,
    },
    /// The wheel's surface speed (m/s); it must turn while grinding.
    WheelSpeedMPerS(f64) => wheel_speed_m_per_s {
        label: "wheel speed",
        kind: Kind::Number {
            unit: "m/s",
            scene_key: "wheel.speed_m_per_s",
            keys: ('w', 'W'),
            step: 1.0,
            positive: true,
            waits_for_next_pass: false,
        },
        plot: ("wheel_speed", "wheel speed (m/s)", 1.0),
        of: |scene, _mode| scene.wheel.speed_m_per_s,
        apply: |scene, _mode, v| scene.wheel.speed_m_per_s = v,
    },
}

impl Control {
    /// Its row in [`CONTROLS`].
    pub fn row(&self) -> &'static ControlRow {
        let name = self.name();
        CONTROLS
            .iter()
            .find(|r| r.name == name)
            .unwrap_or(&CONTROLS[0])
    }

    /// Refuses a value outside its range, with a message for the user.
    pub fn check(&self) -> Result<(), String> {
        let row = self.row();
        let Kind::Number {
            unit,
            scene_key,
            positive,
            ..
        } = row.kind
        else {
            return Ok(());
        };
        let v = self.value();
        let limit = limits::limit(scene_key).ok_or_else(|| format!("{scene_key} has no limit"))?;
        if !limit.contains(v) {
            return Err(format!(
                "{} {} is outside {} ({})",
                row.label,
                with_unit(v, unit),
                limit.describe(),
                limit.reason
            ));
        }
        // A control changes a running, grinding process: some must stay positive.
        if positive && v <= 0.0 {
            return Err(format!(
                "{} must be > 0 while grinding, got {}",
                row.label,
                with_unit(v, unit)
            ));
        }
        Ok(())
    }

    /// The change in words, as the events and the panel give it.
    pub fn describe(&self) -> String {
        match self.row().kind {
            Kind::Switch { on, off, .. } => (if self.value() >= 0.5 { on } else { off }).into(),
            Kind::Number {
                unit,
                waits_for_next_pass,
                ..
            } => format!(
                "{} {}{}",
                self.row().label,
                with_unit(self.value(), unit),
                if waits_for_next_pass {
                    " (from the next pass)"
                } else {
                    ""
                }
            ),
        }
    }

    /// Whether it takes effect at the next pass start only.
    pub fn waits_for_next_pass(&self) -> bool {
        matches!(
            self.row().kind,
            Kind::Number {
                waits_for_next_pass: true,
                ..
            }
        )
    }
}

/// A scene that replays a live run: the scene it started from plus every change made,
/// as `[[events]]` at the times they took effect. It is to be written at
/// `recorded_file`, and extends `base_file` by a path relative to the recorded file's
/// folder, so that both can move together ([`relative_path`]).
pub fn recorded_scene(
    base_file: &std::path::Path,
    recorded_file: &std::path::Path,
    events: &[Event],
) -> Result<String, toml::ser::Error> {
    #[derive(Serialize)]
    struct Recorded<'a> {
        extends: String,
        events: &'a [Event],
    }
    let folder = recorded_file
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(std::path::Path::new("."));
    let text = toml::to_string(&Recorded {
        extends: relative_path(base_file, folder).display().to_string(),
        events,
    })?;
    Ok(format!(
        "# Recorded by `vibrogrind run --record-controls`: replays the live run exactly.\n{text}"
    ))
}

/// `target` as seen from the folder `from`: relative (`../scenes/x.toml`) when both
/// resolve on the same filesystem, so that the two can move together; absolute
/// across filesystems (or where either cannot be resolved), where no relative path
/// survives a move of one of them.
pub fn relative_path(target: &std::path::Path, from: &std::path::Path) -> std::path::PathBuf {
    use std::path::{Component, PathBuf};
    let (Ok(target), Ok(from)) = (std::fs::canonicalize(target), std::fs::canonicalize(from))
    else {
        return target.to_path_buf();
    };
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt as _;
        let device = |p: &std::path::Path| std::fs::metadata(p).map(|m| m.dev()).ok();
        if device(&target) != device(&from) {
            return target;
        }
    }
    let (t, f): (Vec<Component<'_>>, Vec<Component<'_>>) =
        (target.components().collect(), from.components().collect());
    let common = t.iter().zip(&f).take_while(|(a, b)| a == b).count();
    let mut out = PathBuf::new();
    for _ in common..f.len() {
        out.push("..");
    }
    for c in &t[common..] {
        out.push(c);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_row_is_one_control_throughout() {
        for row in CONTROLS {
            let control = (row.set)(1.5);
            assert_eq!(control.row().name, row.name);
            let v = control.value();
            assert!(
                v == 1.5 || matches!(row.kind, Kind::Switch { .. }),
                "{}",
                row.name
            );
            let state = ControlState::default().with(control);
            assert_eq!((row.get)(&state), v, "{}", row.name);
            assert_eq!(Event::from_control(0.1, control).controls(), vec![control]);
            // Serialised by its field's name, as in a scene's events.
            let json = serde_json::to_value(control).unwrap();
            assert!(json.get(row.name).is_some(), "{json}");
        }
        let keys: Vec<char> = CONTROLS
            .iter()
            .flat_map(|r| match r.kind {
                Kind::Switch { key, .. } => vec![key],
                Kind::Number { keys, .. } => vec![keys.0, keys.1],
            })
            .collect();
        let mut unique = keys.clone();
        unique.sort_unstable();
        unique.dedup();
        assert_eq!(unique.len(), keys.len(), "panel keys collide: {keys:?}");
    }

    #[test]
    fn a_panel_key_steps_its_control() {
        let state = ControlState {
            exciter_frequency_hz: 140.0,
            ..ControlState::default()
        };
        let found: Vec<Control> = CONTROLS
            .iter()
            .filter_map(|r| r.on_key('F', &state))
            .collect();
        assert_eq!(found, vec![Control::ExciterFrequencyHz(150.0)]);
        let on: Vec<Control> = CONTROLS
            .iter()
            .filter_map(|r| r.on_key('v', &state))
            .collect();
        assert_eq!(on, vec![Control::Vibration(true)]);
        assert_eq!(
            Control::Vibration(false).describe(),
            "vibration off (conventional mode)"
        );
        assert_eq!(
            Control::FeedMPerMin(5.0).describe(),
            "table feed 5 m/min (from the next pass)"
        );
    }
}
