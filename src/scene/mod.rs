//! Scene files: TOML → merged table (following `extends`) → [`Scene`] → validated.
//!
//! Every key carries its unit in its name. A scene must give every key, either
//! itself or through the file it `extends`; there are no hidden defaults in code, so
//! the shipped `scenes/paper-conventional.toml` is the one place where the paper's
//! values and our additions live. The only optional keys are those that choose
//! between alternatives or add to a run: `process.overrun_mm` (with a reciprocating
//! table), one of `exciter.force_amplitude_n` and `exciter.displacement_amplitude_um`,
//! `solver.preset`, `view` (the tab a lesson opens on), the `[[structure_modes]]` of a
//! machine given by its modes, and the
//! `[[events]]` and `[[captions]]`. Errors name the file,
//! the line and the key.

pub mod catalogue;
mod control;
pub mod limits;
mod validate;

pub use control::{CONTROLS, Control, ControlRow, ControlState, Event, Kind, Plot, recorded_scene};

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Conventional grinding (oscillating table bolted: k2, c2) or vibratory grinding
/// (table on its guideways: k2*, c2*, driven by the exciter force F_w2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    Conventional,
    Vibratory,
}

impl std::fmt::Display for Mode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl Mode {
    pub fn name(self) -> &'static str {
        match self {
            Mode::Conventional => "conventional",
            Mode::Vibratory => "vibratory",
        }
    }
}

/// Grinder table m1 on its hydraulic drive (eq. 1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Table {
    pub m1_kg: f64,
    pub k1_n_per_m: f64,
    pub c1_ns_per_m: f64,
    /// Viscous coefficient of the guideway friction F_d = c_d·ẋ1 (not in the paper).
    pub friction_ns_per_m: f64,
}

/// Oscillating table m2 with the workpiece (eqs. 2, 5, 8).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OscillatingTable {
    pub m2_kg: f64,
    pub b2y_kg_m2: f64,
    pub k2_blocked_n_per_m: f64,
    pub c2_blocked_ns_per_m: f64,
    pub k2_unblocked_n_per_m: f64,
    pub c2_unblocked_ns_per_m: f64,
    pub k6_n_per_m: f64,
    /// Damping of the vertical support k6 (eqs. 5 and 8 print none).
    pub c6_ns_per_m: f64,
    /// Lever of F_n and of the support k6 about the tilt axis.
    pub l1_m: f64,
    /// Lever of F_t and of the exciter force about the tilt axis.
    pub l2_m: f64,
}

/// Spindle unit on its two bearings (eqs. 4, 7, 9, 10).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spindle {
    pub mz_kg: f64,
    pub bz_kg_m2: f64,
    pub k4x_n_per_m: f64,
    pub k5x_n_per_m: f64,
    pub c4x_ns_per_m: f64,
    pub c5x_ns_per_m: f64,
    pub k4z_n_per_m: f64,
    pub k5z_n_per_m: f64,
    pub c4z_ns_per_m: f64,
    pub c5z_ns_per_m: f64,
    /// Distance of each bearing from the centre of gravity.
    pub l3_m: f64,
    /// Distance of the wheel from the centre of gravity.
    pub l4_m: f64,
    /// Distance of the pulley from the centre of gravity (geometry only).
    pub l5_m: f64,
    /// Whether the gyroscopic forces (eqs. 19–22) act.
    pub gyroscopic: bool,
    /// Their form: the paper's forces at the wheel from the wheel-centre velocities
    /// (`paper`), or the moments of a rigid rotor on the tilt rates only
    /// (`rigid_rotor`; docs/model.md §9.3).
    pub gyroscopic_form: GyroscopicForm,
}

/// Which side of the contact a mode of the structure moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    /// The wheel head: the wheel's periphery at the contact.
    Wheel,
    /// The table side: the workpiece's surface at the contact.
    Workpiece,
}

/// The most modes a machine given by its modes may have: the coordinates the lumped
/// spindle and the oscillating table's support and tilt use (docs/model.md §2a).
pub const MAX_STRUCTURE_MODES: usize = 6;

/// One mode of the machine's structure as an impact test gives it (docs/model.md
/// §2a). With `[[structure_modes]]` the scene's structure at the contact is these
/// modes: they replace the spindle on its bearings and the oscillating table's
/// vertical support and tilt, while the table drive, the oscillating table's feed
/// support (k2, c2) and the exciter keep their lumped meaning.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StructureMode {
    pub side: Side,
    /// Undamped natural frequency.
    pub frequency_hz: f64,
    /// ζ of the mode's viscous damping.
    pub damping_ratio: f64,
    /// Modal stiffness along the shape: a static force F along it moves the
    /// contact point of its side by F/k. Give this or `mass_kg` (k = m·ω²).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stiffness_n_per_m: Option<f64>,
    /// Modal mass along the shape.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass_kg: Option<f64>,
    /// The direction in which the mode moves its side's contact point, x along the
    /// feed and z up (scaled to unit length by the model).
    pub shape_x: f64,
    pub shape_z: f64,
}

impl StructureMode {
    /// (k, m): the modal stiffness and mass along the unit shape.
    pub fn stiffness_and_mass(&self) -> (f64, f64) {
        let w2 = (2.0 * std::f64::consts::PI * self.frequency_hz).powi(2);
        match (self.stiffness_n_per_m, self.mass_kg) {
            (Some(k), _) => (k, k / w2),
            (None, Some(m)) => (m * w2, m),
            (None, None) => (f64::NAN, f64::NAN),
        }
    }

    /// The shape scaled to unit length, (x, z).
    pub fn unit_shape(&self) -> [f64; 2] {
        let n = self.shape_x.hypot(self.shape_z);
        [self.shape_x / n, self.shape_z / n]
    }
}

/// The grinding wheel.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Wheel {
    pub diameter_mm: f64,
    /// Grinding width b_D.
    pub width_mm: f64,
    /// Surface speed v_s; 0 means a non-rotating spindle.
    pub speed_m_per_s: f64,
    pub mass_kg: f64,
    /// Polar moment of inertia J (eqs. 19–22).
    pub polar_inertia_kg_m2: f64,
    /// A_0: eccentricity of the wheel's centre of mass, so m_d·r = mass·A_0 (eq. 11).
    pub eccentricity_um: f64,
    /// Archard-type wear: wheel volume lost per newton of F_n and metre of sliding.
    pub wear_coefficient_mm3_per_n_m: f64,
    /// Spacing of successive cutting edges along one track of the periphery: the
    /// grit kinematics only (Fig. 5; `analysis::kinematics`), not the force law.
    pub grit_spacing_mm: f64,
}

/// The contact law between wheel and workpiece.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ContactLaw {
    /// F = k3·δ.
    Constant,
    /// δ ∝ F^ρ (eq. 17), with tangent stiffness k3 at the reference force (eq. 18).
    Hertz,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Contact {
    pub k3_n_per_m: f64,
    pub law: ContactLaw,
    /// ρ in δ ∝ F^ρ, used by the Hertz law.
    pub hertz_exponent: f64,
    /// Force at which the Hertz law's tangent stiffness equals k3.
    pub hertz_reference_force_n: f64,
    /// How the wheel meets the surface left one pass back: at the contact point only
    /// (`none`, the paper), or averaged over the geometric contact length
    /// l_c = √(a·d_s) (`uniform`; docs/model.md §9.1).
    pub filter: ContactFilter,
}

/// The model options of docs/model.md §9, as `summary --json` reports them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ModelOptions {
    pub surface: SurfaceIndex,
    pub passes: PassPattern,
    /// With `passes = "reciprocating"`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub overrun_mm: Option<f64>,
    pub contact_filter: ContactFilter,
    pub exciter_reaction_on_table: bool,
    pub gyroscopic_form: GyroscopicForm,
}

/// The form of the gyroscopic term (docs/model.md §9.3).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GyroscopicForm {
    /// Eqs. (21, 22): F_gx = g·ż_w, F_gz = −g·ẋ_w at the wheel, g = J·ω0/l4².
    #[default]
    Paper,
    /// M = J·ω0 on the tilt rates alone, as for a rigid rotor.
    RigidRotor,
}

/// How the surface left by earlier passes is indexed (docs/model.md §9.4).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SurfaceIndex {
    /// ζ(t − τ_p): the surface one pass period back in time, as the paper's eq. (14).
    #[default]
    Time,
    /// A profile over the workpiece's own length, read and cut where the wheel is.
    Position,
}

impl SurfaceIndex {
    pub fn name(self) -> &'static str {
        match self {
            SurfaceIndex::Time => "time",
            SurfaceIndex::Position => "position",
        }
    }
}

/// The tab the viewer's main area opens on for a scene (`view`; `run --view`
/// overrides it): a lesson opens where its captions point.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum View {
    /// The two machines in 3D.
    #[default]
    Machine,
    /// The contact close-up of each machine.
    Contact,
    /// The ground surface of each workpiece, from above.
    Surface,
    /// One grit's path and chip in each run (Fig. 5).
    Grit,
    /// The spectra of the relative motion, each pass's and the last moments', with
    /// the lines a reader looks for marked.
    Spectrum,
}

impl View {
    /// The main area's tabs in order (the spectra's tabs, one per signal, last).
    pub const ALL: [View; 5] = [
        View::Machine,
        View::Contact,
        View::Surface,
        View::Grit,
        View::Spectrum,
    ];

    /// As scene files and `run --view` write it.
    pub fn name(self) -> &'static str {
        match self {
            View::Machine => "machine",
            View::Contact => "contact",
            View::Surface => "surface",
            View::Grit => "grit",
            View::Spectrum => "spectrum",
        }
    }

    fn is_default(&self) -> bool {
        *self == View::default()
    }
}

/// How a run begins (docs/model.md §4, "The start").
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Start {
    /// The paper's start: the machine at rest under the guideway friction, the wheel
    /// meeting flat stock at the full set depth at t = 0 (a plunge).
    #[default]
    Plunge,
    /// Already in the steady cut at the set depth: the structure deflected by the
    /// steady force, and the surface of the pass before cut so that the first pass
    /// cuts the steady infeed's depth, the operating point of the stability analysis.
    SteadyCut,
}

/// How the table carries the workpiece past the wheel (docs/model.md §9.5).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PassPattern {
    /// Pass after pass in one direction at the feed, the wheel never leaving the
    /// work (the paper's pass clock: plunge grinding with period τ_p).
    #[default]
    Continuous,
    /// The table reverses in an overrun past each end: the wheel leaves the work,
    /// the table decelerates, stands, re-accelerates, and the next pass cuts the
    /// other way.
    Reciprocating,
}

/// The contact-length filter of the regenerative surface (docs/model.md §9.1).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ContactFilter {
    /// The surface at the contact point, as the paper's eq. (14).
    #[default]
    None,
    /// The mean of the surface over the arc of contact ahead of the contact point.
    Uniform,
}

impl ContactFilter {
    pub fn name(self) -> &'static str {
        match self {
            ContactFilter::None => "none",
            ContactFilter::Uniform => "uniform",
        }
    }
}

/// The grinding process (eqs. 13–15) and its passes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Process {
    /// False: the wheel stands clear of the workpiece (idle machine).
    pub in_contact: bool,
    /// Table feed v0.
    pub feed_m_per_min: f64,
    /// Set depth a_n per grinding pass.
    pub depth_of_cut_mm: f64,
    /// K·C_st1^γ of eq. (13), with b_D, a and d_s in mm and F_n in N.
    pub force_coefficient_n_per_mm2: f64,
    /// ε of eq. (13).
    pub epsilon: f64,
    /// μ = F_t / F_n.
    pub force_ratio: f64,
    /// Ground length; τ_p = length / v0 is the time between passes over a point.
    pub workpiece_length_mm: f64,
    /// Passes at the set depth; later passes are spark-out (no further infeed).
    pub grinding_passes: u32,
    /// A plunge onto flat stock (`plunge`, the paper) or already in the steady cut
    /// at the set depth (`steady_cut`).
    pub start: Start,
    /// Eq. (14): the depth depends on the surface left one pass earlier.
    pub workpiece_regeneration: bool,
    /// Eq. (15): the wheel profile, worn one revolution earlier, shapes the depth.
    pub wheel_regeneration: bool,
    /// The surface met one pass back at the same time in the pass (`time`, the
    /// paper), or at the same place on the workpiece (`position`; docs/model.md §9.4).
    pub surface: SurfaceIndex,
    /// One way without a gap (`continuous`, the paper), or a reciprocating table
    /// that runs past each end of the workpiece by `overrun_mm` and reverses there
    /// (`reciprocating`; docs/model.md §9.5).
    pub passes: PassPattern,
    /// How far the table runs past each end of the workpiece before it stands still
    /// and reverses; read with `passes = "reciprocating"` only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub overrun_mm: Option<f64>,
}

/// The exciter of the oscillating table (eq. 12); acts only in vibratory mode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Exciter {
    pub frequency_hz: f64,
    /// Amplitude A2 of F_w2. Give this or `displacement_amplitude_um`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub force_amplitude_n: Option<f64>,
    /// Target amplitude of the oscillating table relative to the grinder table, from
    /// which A2 is computed with the idle machine's receptance.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub displacement_amplitude_um: Option<f64>,
    /// The exciter, mounted on the grinder table, pushes it back with −F_w2
    /// (momentum conserved); the paper's eq. (1) has no such term (false;
    /// docs/model.md §9.2).
    pub reaction_on_table: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    Fixed,
    Adaptive,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Solver {
    pub method: Method,
    /// The fixed step, or the largest adaptive step.
    pub step_s: f64,
    pub rtol: f64,
    /// Absolute tolerance, in SI units of each state (m, rad, m/s, rad/s).
    pub atol: f64,
}

impl Solver {
    /// The named settings a scene may ask for with `solver.preset` (docs/model.md,
    /// "Solver presets"): the paper's fixed step, and the cheapest settings of the
    /// paper runs' work-precision diagram (`bench --work-precision`,
    /// docs/work-precision/) that keep z_rel within 1e-4 µm (`accurate`) and within
    /// 1e-7 µm (`reference`) of a run at a 5e-6 s step.
    pub const PRESETS: [(&'static str, Solver); 3] = [
        ("paper", Self::PAPER),
        ("accurate", Self::ACCURATE),
        ("reference", Self::REFERENCE),
    ];

    /// The paper's fixed 1e-4 s step (§4 of the paper): its own runs are reproduced
    /// at it.
    pub const PAPER: Solver = Self::fixed(1e-4);

    /// The setting of the runs whose purpose it meets (docs/model.md §5, "Which runs
    /// use which"): the twin runs, `reproduce`'s frequency response, and the shipped
    /// sweeps that name it.
    pub const ACCURATE: Solver = Self::fixed(1.5e-4);

    pub const REFERENCE: Solver = Self::fixed(4e-5);

    /// Fixed steps of `step_s` (the tolerances are not read).
    pub const fn fixed(step_s: f64) -> Solver {
        Solver {
            method: Method::Fixed,
            step_s,
            rtol: 1e-6,
            atol: 1e-12,
        }
    }

    /// The preset called `name`, if there is one.
    pub fn named(name: &str) -> Option<Solver> {
        Self::PRESETS
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, settings)| settings.clone())
    }

    /// The preset names as a scene or a plan would write them, for messages.
    pub fn preset_names() -> String {
        Self::PRESETS
            .map(|(name, _)| format!("\"{name}\""))
            .join(", ")
    }
}

impl Solver {
    /// The preset this setting is, if it is one: for fixed steps the method and the
    /// step decide (the tolerances are not read), for adaptive ones all four.
    pub fn preset_name(&self) -> Option<&'static str> {
        Self::PRESETS
            .iter()
            .find(|(_, p)| {
                p.method == self.method
                    && p.step_s == self.step_s
                    && (self.method == Method::Fixed
                        || (p.rtol == self.rtol && p.atol == self.atol))
            })
            .map(|(name, _)| *name)
    }

    /// The setting in words, as every output that runs the model states it: "fixed
    /// 1e-4 s steps (preset paper)", "adaptive steps up to 6e-4 s, rtol 1e-5, atol
    /// 1e-11".
    pub fn describe(&self) -> String {
        let setting = match self.method {
            Method::Fixed => format!("fixed {:e} s steps", self.step_s),
            Method::Adaptive => format!(
                "adaptive steps up to {:e} s, rtol {:e}, atol {:e}",
                self.step_s, self.rtol, self.atol
            ),
        };
        match self.preset_name() {
            Some(name) => format!("{setting} (preset {name})"),
            None => setting,
        }
    }
}

/// A complete, merged scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    pub mode: Mode,
    /// `vibrogrind run` shows both modes side by side unless told otherwise.
    pub compare: bool,
    /// The tab the viewer opens on (optional; `machine`).
    #[serde(default, skip_serializing_if = "View::is_default")]
    pub view: View,
    pub t_end_s: f64,
    pub table: Table,
    pub oscillating_table: OscillatingTable,
    pub spindle: Spindle,
    pub wheel: Wheel,
    pub contact: Contact,
    pub process: Process,
    pub exciter: Exciter,
    pub solver: Solver,
    /// The structure given by its modes (optional; docs/model.md §2a): when set, the
    /// spindle's bearings and masses and the oscillating table's vertical support,
    /// tilt inertia and levers are not used by the dynamics.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub structure_modes: Vec<StructureMode>,
    /// Timed changes (optional): `[[events]]` with `t_s` and the values they set.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub events: Vec<Event>,
    /// A lesson's captions (optional): `[[captions]]` with `t_s` and markdown `text`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub captions: Vec<Caption>,
}

/// A caption of a lesson, shown from `t_s` on: markdown that may quote the run's own
/// figures by name, `{gain_per_pass}` ([`PLACEHOLDERS`]), so that it never goes stale.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Caption {
    pub t_s: f64,
    pub text: String,
}

/// The figures a caption may quote, and what each is. Each is the run's own at the
/// caption's time: of the last pass finished by then (one ending then included), of
/// the exciter period that ends then, or running. In a compare run each gives both
/// runs' values.
pub const PLACEHOLDERS: [(&str, &str); 12] = [
    (
        "pass",
        "the pass under way, counted from 0 as in the events",
    ),
    (
        "depth_um",
        "the last finished pass's mean depth of cut (µm)",
    ),
    (
        "dominant_frequency_hz",
        "the last finished pass's dominant frequency of z_rel (Hz)",
    ),
    (
        "gain_per_pass",
        "the gain per pass at the last finished pass's own depth (its rightmost root)",
    ),
    ("chatter_frequency_hz", "that root's frequency (Hz)"),
    ("rms_z_rel_um", "the last finished pass's RMS of z_rel (µm)"),
    ("mean_fn_n", "the last finished pass's mean F_n (N)"),
    (
        "control_rms_z_rel_um",
        "the same of the control run, the scene without its changes (µm)",
    ),
    (
        "control_mean_fn_n",
        "the control run's last finished pass's mean F_n (N)",
    ),
    ("beta", "the running dynamic relief β (compare runs)"),
    (
        "max_chip_thickness_um",
        "the largest chip of all the grits over the exciter period that ends at the caption's time, or as long (µm; the \"one grit\" view)",
    ),
    (
        "chipless_share",
        "the share of that period's grits that find no material (%)",
    ),
];

impl Caption {
    /// The names quoted in the text: what stands between `{` and `}` (a `{` not
    /// closed on its line is text).
    pub fn placeholders(&self) -> impl Iterator<Item = &str> {
        self.text.split('{').skip(1).filter_map(|rest| {
            let (name, _) = rest.split_once('}')?;
            (!name.contains('\n')).then_some(name)
        })
    }
}

/// Where a key was set: file and 1-based line.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Origin {
    pub file: PathBuf,
    pub line: usize,
}

/// A scene error, printed as one line that names the file, line and key.
#[derive(Debug, Error)]
pub enum SceneError {
    #[error("{file}: cannot read the scene: {cause}", file = .file.display())]
    Read {
        file: PathBuf,
        cause: std::io::Error,
    },
    #[error("{file}:{line}: {message}", file = .file.display())]
    Syntax {
        file: PathBuf,
        line: usize,
        message: String,
    },
    #[error("{file}:{line}: `extends` chain comes back to {again}", file = .file.display(), again = .again.display())]
    ExtendsCycle {
        file: PathBuf,
        line: usize,
        again: PathBuf,
    },
    #[error("{location}key `{key}`: {message}")]
    Key {
        location: String,
        key: String,
        message: String,
    },
}

/// A value that a later stage finds wrong: the key to blame and why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Issue {
    pub key: String,
    pub message: String,
}

/// Key paths (`section.key`) to where they were last set.
#[derive(Debug, Clone, Default)]
pub struct Origins {
    map: BTreeMap<String, Origin>,
    /// The file that was loaded (the top of the `extends` chain).
    top: Option<PathBuf>,
}

impl Origins {
    /// "file:line: " for a key, or the top file if the key was never set.
    fn location(&self, key: &str) -> String {
        match (self.map.get(key), &self.top) {
            (Some(o), _) => format!("{}:{}: ", o.file.display(), o.line),
            (None, Some(top)) => format!("{}: ", top.display()),
            (None, None) => String::new(),
        }
    }

    /// Where `file` was read, for errors about keys that it does not set.
    pub(crate) fn of_file(file: &Path) -> Self {
        Self {
            top: Some(file.to_path_buf()),
            ..Self::default()
        }
    }

    pub(crate) fn key_error(&self, key: &str, message: impl Into<String>) -> SceneError {
        SceneError::Key {
            location: self.location(key),
            key: shorten_to(key, MAX_KEY_CHARS),
            message: shorten(&message.into()),
        }
    }
}

impl Scene {
    /// Reads, merges, deserializes and validates a scene file.
    pub fn load(path: &Path) -> Result<Scene, SceneError> {
        let (table, origins) = load_merged(path)?;
        let scene = deserialize(table, &origins)?;
        scene.validate_with(&origins)?;
        Ok(scene)
    }

    /// Validates a scene built or edited in code (errors carry no file position).
    pub fn validate(&self) -> Result<(), SceneError> {
        self.validate_with(&Origins::default())
    }

    /// [`Scene::load`], then `check` (a later stage's own checks, such as the
    /// model's); an issue it finds names the file and line of its key.
    pub fn load_checked(
        path: &Path,
        check: impl FnOnce(&Scene) -> Result<(), Issue>,
    ) -> Result<Scene, SceneError> {
        let (table, origins) = load_merged(path)?;
        let scene = deserialize(table, &origins)?;
        scene.validate_with(&origins)?;
        check(&scene).map_err(|i| origins.key_error(&i.key, i.message))?;
        Ok(scene)
    }

    /// [`Scene::validate`], then `check`.
    pub fn validate_checked(
        &self,
        check: impl FnOnce(&Scene) -> Result<(), Issue>,
    ) -> Result<(), SceneError> {
        self.validate()?;
        check(self).map_err(|i| Origins::default().key_error(&i.key, i.message))
    }

    /// The scene as TOML, as `vibrogrind check` prints it.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_else(|e| format!("# cannot print the scene: {e}\n"))
    }

    /// The scene with the number at `path` set to `value`, validated. `path` names a
    /// key as scene files write it (`exciter.frequency_hz`,
    /// `structure_modes[0].frequency_hz`), or several joined by `+`, which all take the
    /// value (tied keys: `spindle.k4z_n_per_m+spindle.k5z_n_per_m`). An integer key
    /// takes an integral value only. Each path must name a number the scene has.
    pub fn with_value(&self, path: &str, value: f64) -> Result<Scene, SceneError> {
        let origins = Origins::default();
        let mut table = toml::Table::try_from(self)
            .map_err(|e| origins.key_error(path, format!("cannot set it: {e}")))?;
        for one in path.split('+').map(str::trim) {
            let slot = number_slot(&mut table, one)
                .ok_or_else(|| origins.key_error(one, "is not a parameter of the scene"))?;
            *slot = match slot {
                toml::Value::Float(_) => toml::Value::Float(value),
                toml::Value::Integer(_) if value.fract() == 0.0 && value.abs() < 9e15 => {
                    toml::Value::Integer(value as i64)
                }
                toml::Value::Integer(_) => {
                    return Err(origins.key_error(
                        one,
                        format!("takes whole numbers, got {}", limits::shown(value)),
                    ));
                }
                _ => return Err(origins.key_error(one, "is not a number")),
            };
        }
        let scene = deserialize(table, &origins)?;
        scene.validate()?;
        Ok(scene)
    }

    /// The number at `path` ([`Scene::with_value`]'s paths; of tied keys, the
    /// first's), if the scene has one there.
    pub fn value_at(&self, path: &str) -> Option<f64> {
        let mut table = toml::Table::try_from(self).ok()?;
        let first = path.split('+').next()?.trim();
        match number_slot(&mut table, first)? {
            toml::Value::Float(v) => Some(*v),
            toml::Value::Integer(i) => Some(*i as f64),
            _ => None,
        }
    }

    /// Which of the model options (docs/model.md §9) the scene sets.
    pub fn model_options(&self) -> ModelOptions {
        let reciprocating = self.process.passes == PassPattern::Reciprocating;
        ModelOptions {
            surface: self.process.surface,
            passes: self.process.passes,
            overrun_mm: self.process.overrun_mm.filter(|_| reciprocating),
            contact_filter: self.contact.filter,
            exciter_reaction_on_table: self.exciter.reaction_on_table,
            gyroscopic_form: self.spindle.gyroscopic_form,
        }
    }

    /// The same scene in the other mode.
    pub fn with_mode(&self, mode: Mode) -> Scene {
        Scene {
            mode,
            ..self.clone()
        }
    }
}

/// The largest scene file read (1 MiB): the shipped scenes are a few kilobytes.
pub const MAX_SCENE_BYTES: u64 = 1 << 20;
/// The longest `extends` chain followed.
pub const MAX_EXTENDS_DEPTH: usize = 16;
/// Keys are shortened to this many characters in errors, and messages (which may
/// quote a key, or list the keys expected) to four times as many.
const MAX_KEY_CHARS: usize = 100;

/// `s`, cut to `max` characters with an ellipsis: a hostile file's megabyte key is
/// not echoed back.
pub(super) fn shorten_to(s: &str, max: usize) -> String {
    match s.char_indices().nth(max) {
        Some((at, _)) => format!("{}… ({} characters)", &s[..at], s.chars().count()),
        None => s.to_string(),
    }
}

fn shorten(s: &str) -> String {
    shorten_to(s, 4 * MAX_KEY_CHARS)
}

/// The value at a dotted `path` of `table`, with `name[i]` for the i-th table of an
/// array of tables (`structure_modes[0].frequency_hz`).
fn number_slot<'a>(table: &'a mut toml::Table, path: &str) -> Option<&'a mut toml::Value> {
    let (part, rest) = match path.split_once('.') {
        Some((part, rest)) => (part, Some(rest)),
        None => (path, None),
    };
    let (name, index) = match part.split_once('[') {
        Some((name, i)) => (name, Some(i.strip_suffix(']')?.parse::<usize>().ok()?)),
        None => (part, None),
    };
    let mut value = table.get_mut(name)?;
    if let Some(i) = index {
        value = value.as_array_mut()?.get_mut(i)?;
    }
    match rest {
        None => Some(value),
        Some(rest) => number_slot(value.as_table_mut()?, rest),
    }
}

/// The start offset of every line, for line numbers in linear time.
struct Lines(Vec<usize>);

impl Lines {
    fn new(text: &str) -> Self {
        let mut starts = vec![0];
        starts.extend(text.match_indices('\n').map(|(i, _)| i + 1));
        Self(starts)
    }
    /// The 1-based line that holds `offset`.
    fn of(&self, offset: usize) -> usize {
        self.0.partition_point(|&start| start <= offset).max(1)
    }
}

/// Reads a scene file: a regular file (not a FIFO or a device, which could block or
/// never end) of at most [`MAX_SCENE_BYTES`].
pub(crate) fn read_scene(file: &Path) -> Result<String, SceneError> {
    use std::io::Read;
    let read_error = |cause: std::io::Error| SceneError::Read {
        file: file.to_path_buf(),
        cause,
    };
    let meta = std::fs::metadata(file).map_err(read_error)?;
    if !meta.is_file() {
        return Err(read_error(std::io::Error::other(
            "not a regular file (a scene is a TOML file)",
        )));
    }
    if meta.len() > MAX_SCENE_BYTES {
        return Err(read_error(std::io::Error::other(format!(
            "{} bytes, more than the {MAX_SCENE_BYTES} a scene may have",
            meta.len()
        ))));
    }
    let mut text = String::new();
    std::fs::File::open(file)
        .map_err(read_error)?
        .take(MAX_SCENE_BYTES + 1)
        .read_to_string(&mut text)
        .map_err(read_error)?;
    if text.len() as u64 > MAX_SCENE_BYTES {
        return Err(read_error(std::io::Error::other(format!(
            "more than the {MAX_SCENE_BYTES} bytes a scene may have"
        ))));
    }
    Ok(text)
}

/// Records the line of every `section.key` in one file.
pub(crate) fn record_origins(
    file: &Path,
    text: &str,
    origins: &mut Origins,
) -> Result<(), SceneError> {
    use toml::de::{DeTable, DeValue};
    let lines = Lines::new(text);
    let doc = DeTable::parse(text).map_err(|e| SceneError::Syntax {
        file: file.to_path_buf(),
        line: e.span().map_or(1, |s| lines.of(s.start)),
        message: shorten(e.message().trim()),
    })?;
    fn walk(prefix: &str, table: &DeTable<'_>, file: &Path, lines: &Lines, origins: &mut Origins) {
        for (key, value) in table {
            let path = if prefix.is_empty() {
                key.get_ref().to_string()
            } else {
                format!("{prefix}.{}", key.get_ref())
            };
            origins.map.insert(
                path.clone(),
                Origin {
                    file: file.to_path_buf(),
                    line: lines.of(key.span().start),
                },
            );
            match value.get_ref() {
                DeValue::Table(inner) => walk(&path, inner, file, lines, origins),
                // `[[events]]` and `[[axes]]`: `events[0].t_s`, as serde names them.
                DeValue::Array(items) => {
                    for (i, item) in items.iter().enumerate() {
                        if let DeValue::Table(inner) = item.get_ref() {
                            walk(&format!("{path}[{i}]"), inner, file, lines, origins);
                        }
                    }
                }
                _ => {}
            }
        }
    }
    walk("", doc.get_ref(), file, &lines, origins);
    Ok(())
}

/// Loads `path` and the files it extends, then overlays them, base first.
fn load_merged(path: &Path) -> Result<(toml::Table, Origins), SceneError> {
    let mut chain: Vec<(toml::Table, Origins, PathBuf)> = Vec::new();
    let mut seen: Vec<PathBuf> = Vec::new();
    let mut next = Some(path.to_path_buf());
    while let Some(file) = next.take() {
        let text = read_scene(&file)?;
        let mut origins = Origins::default();
        record_origins(&file, &text, &mut origins)?;
        let mut table: toml::Table = toml::from_str(&text).map_err(|e| SceneError::Syntax {
            file: file.clone(),
            line: e.span().map_or(1, |s| Lines::new(&text).of(s.start)),
            message: shorten(e.message().trim()),
        })?;
        // Cycles are found by canonical path, so that `../dir/a.toml` and `a.toml` are
        // the same file.
        seen.push(std::fs::canonicalize(&file).unwrap_or_else(|_| file.clone()));
        if let Some(base) = table.remove("extends") {
            let line = origins.map.remove("extends").map_or(1, |o| o.line);
            let bad = |message: &str| SceneError::Key {
                location: format!("{}:{line}: ", file.display()),
                key: "extends".into(),
                message: message.into(),
            };
            let Some(base) = base.as_str() else {
                return Err(bad("must be a file name (a string)"));
            };
            if base.trim().is_empty() {
                return Err(bad("must name a file, got an empty string"));
            }
            if seen.len() >= MAX_EXTENDS_DEPTH {
                return Err(bad(&format!(
                    "the chain of `extends` is longer than {MAX_EXTENDS_DEPTH} files"
                )));
            }
            let base = file.parent().unwrap_or(Path::new(".")).join(base);
            let canonical = std::fs::canonicalize(&base).unwrap_or_else(|_| base.clone());
            if seen.contains(&canonical) {
                return Err(SceneError::ExtendsCycle {
                    file,
                    line,
                    again: base,
                });
            }
            next = Some(base);
        }
        chain.push((table, origins, file));
    }

    let mut merged = toml::Table::new();
    let mut origins = Origins {
        top: Some(path.to_path_buf()),
        ..Origins::default()
    };
    let files: Vec<PathBuf> = chain.iter().map(|(_, _, file)| file.clone()).collect();
    for (table, file_origins, _) in chain.into_iter().rev() {
        overlay(&mut merged, table);
        origins.map.extend(file_origins.map);
    }
    apply_preset(&mut merged, &origins, &files)?;
    Ok((merged, origins))
}

/// The solver keys a preset sets.
const PRESET_KEYS: [&str; 4] = ["method", "step_s", "rtol", "atol"];

/// `solver.preset` names a whole solver setting ([`Solver::preset`]): it sets
/// `method`, `step_s`, `rtol` and `atol` over what the files it extends give. A file
/// nearer the top of the `extends` chain may still set one of them; the file that
/// names the preset may not (one of the two would be ignored). `files` is the chain,
/// top first.
fn apply_preset(
    merged: &mut toml::Table,
    origins: &Origins,
    files: &[PathBuf],
) -> Result<(), SceneError> {
    let Some(toml::Value::Table(solver)) = merged.get_mut("solver") else {
        return Ok(());
    };
    let Some(preset) = solver.remove("preset") else {
        return Ok(());
    };
    let Some(settings) = preset.as_str().and_then(Solver::named) else {
        return Err(origins.key_error(
            "solver.preset",
            format!("must be one of {}", Solver::preset_names()),
        ));
    };
    // The preset's values as the scene file writes them.
    let values = match toml::Value::try_from(&settings) {
        Ok(toml::Value::Table(values)) => values,
        _ => return Err(origins.key_error("solver.preset", "cannot be written as keys")),
    };
    let rank = |key: &str| {
        origins
            .map
            .get(key)
            .and_then(|o| files.iter().position(|f| *f == o.file))
    };
    let preset_rank = rank("solver.preset");
    for key in PRESET_KEYS {
        let full = format!("solver.{key}");
        match (rank(&full), preset_rank) {
            (Some(k), Some(p)) if k == p => {
                return Err(origins.key_error(
                    &full,
                    "is set by `solver.preset` in the same file; keep one of the two",
                ));
            }
            // Set nearer the top than the preset: it stays.
            (Some(k), Some(p)) if k < p => {}
            _ => {
                if let Some(value) = values.get(key) {
                    solver.insert(key.into(), value.clone());
                }
            }
        }
    }
    Ok(())
}

fn overlay(base: &mut toml::Table, top: toml::Table) {
    for (key, value) in top {
        match (base.get_mut(&key), value) {
            (Some(toml::Value::Table(b)), toml::Value::Table(t)) => overlay(b, t),
            (_, value) => {
                base.insert(key, value);
            }
        }
    }
}

fn deserialize(table: toml::Table, origins: &Origins) -> Result<Scene, SceneError> {
    serde_path_to_error::deserialize(toml::Value::Table(table)).map_err(|e| {
        let key = e.path().to_string();
        let inner = e.into_inner().message().trim().to_string();
        let message = if inner.starts_with("missing field") {
            format!("{inner}; every key must be set here or in the file this one extends")
        } else if let Some(unknown) = unknown_field(&inner) {
            unknown
        } else {
            inner
        };
        origins.key_error(&key, message)
    })
}

/// serde's "unknown field `x`, expected one of `a`, `b`, …" as one short line: the
/// key nearest the one written (by edit distance), not the whole list.
fn unknown_field(message: &str) -> Option<String> {
    let rest = message.strip_prefix("unknown field `")?;
    let (written, expected) = rest.split_once('`')?;
    let candidates: Vec<&str> = expected.split('`').skip(1).step_by(2).collect();
    let nearest = candidates
        .iter()
        .min_by_key(|c| edit_distance(written, c))
        .filter(|c| edit_distance(written, c) <= written.chars().count().max(3) / 2);
    Some(match nearest {
        Some(c) => format!(
            "unknown key `{}`; did you mean `{c}`? (scenes/paper-conventional.toml lists every key)",
            shorten_to(written, MAX_KEY_CHARS)
        ),
        None => format!(
            "unknown key `{}` (scenes/paper-conventional.toml lists every key)",
            shorten_to(written, MAX_KEY_CHARS)
        ),
    })
}

/// Levenshtein distance, in characters.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut diagonal = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let above = row[j + 1];
            row[j + 1] = (diagonal + usize::from(ca != cb))
                .min(row[j] + 1)
                .min(above + 1);
            diagonal = above;
        }
    }
    row[b.len()]
}
