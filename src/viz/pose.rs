//! Where each part of one machine stands: the layout the scene sets (once), and at
//! each frame the poses of the moving parts and the force arrows, from a sample and
//! the exaggerations. Pure geometry, apart from logging (`viz::machine` logs it), as
//! rapier's debug renderer and rerun's examples keep computing apart from drawing.
//!
//! Frames: the lane's (x along the feed, y along the spindle towards the wheel, z up,
//! metres; the wheel touches the workpiece at x = y = 0), the table's (moving along x
//! with the feed), the oscillating table's (origin on its tilt axis) and the
//! spindle's (origin at its centre of gravity, on the axis).

use glam::{DQuat, DVec3};

use crate::model::{NQ, dof};
use crate::parts::nominal;
use crate::scene::{Mode, Scene};
use crate::session::Exaggeration;
use crate::sim::Sample;

/// Force arrows in the machine view and in the contact close-up: one scale each, for
/// every force (m per N).
pub const MACHINE_FORCE_SCALE_M_PER_N: f64 = 2e-3;
pub const CONTACT_FORCE_SCALE_M_PER_N: f64 = 0.5e-3;
/// The close-up is drawn this many times its true size in its own frame: the same
/// picture as a camera 10× nearer, which the viewer's 1 cm near plane would clip.
/// What is drawn under `contact/` is in that frame (its transform scales it back).
pub const CLOSE_UP_MAGNIFICATION: f64 = 10.0;
/// Arrows are drawn between these lengths: a shorter one is magnified by a power of
/// ten (its label says by how much), a longer one shortened (its label keeps the
/// true value).
pub const MIN_ARROW_M: f64 = 0.008;
pub const MAX_ARROW_M: f64 = 0.20;

/// A part placed in its parent's frame: the entity (under the lane), the part's file
/// name, and the translation and scale (machine axes) the scene sets.
#[derive(Debug, Clone, PartialEq)]
pub struct Placement {
    pub path: &'static str,
    pub part: &'static str,
    pub translation: DVec3,
    pub scale: DVec3,
}

/// What the scene sets of the drawing: sizes, lever arms and the parts' places.
#[derive(Debug, Clone)]
pub struct Layout {
    pub wheel_radius_m: f64,
    pub wheel_width_m: f64,
    pub workpiece_length_m: f64,
    pub l2_m: f64,
    pub l4_m: f64,
    /// Height of the spindle axis: the wheel's radius over the workpiece's top.
    pub spindle_z_m: f64,
    /// The oscillating table's tilt axis, in the table's frame (where the unit is
    /// bolted; the contact is l1 along x and l2 up from it).
    pub pivot_m: DVec3,
    /// The workpiece's top face centre, in the oscillating table's frame.
    pub work_top_m: DVec3,
    pub placements: Vec<Placement>,
}

fn placed(path: &'static str, part: &'static str, translation: DVec3, scale: DVec3) -> Placement {
    Placement {
        path,
        part,
        translation,
        scale,
    }
}

impl Layout {
    pub fn new(scene: &Scene) -> Self {
        let (l1, l2) = (scene.oscillating_table.l1_m, scene.oscillating_table.l2_m);
        let s = &scene.spindle;
        let (l3, l4, l5) = (s.l3_m, s.l4_m, s.l5_m);
        let d = scene.wheel.diameter_mm * 1e-3;
        let b = scene.wheel.width_mm * 1e-3;
        let length = scene.process.workpiece_length_mm * 1e-3;
        let r = 0.5 * d;
        let zc = nominal::CONTACT_Z_M;
        let zs = zc + r;
        let pulley = -l4 - l5;
        let pivot = DVec3::new(nominal::WORKPIECE_X_M - nominal::L1_M, 0.0, zc - l2);
        let one = DVec3::ONE;
        let wheel_scale = DVec3::new(
            d / nominal::WHEEL_DIAMETER_M,
            b / nominal::WHEEL_WIDTH_M,
            d / nominal::WHEEL_DIAMETER_M,
        );
        // The plate reaches from behind the tilt axis to past the workpiece's far end.
        let plate = (l1 + 0.5 * length + 0.0525) / (nominal::L1_M + 0.0125 + 0.0525);
        let shaft = l4 + l5 + 2.0 * nominal::SHAFT_END_M;
        let placements = vec![
            placed("bed", "bed", DVec3::ZERO, one),
            placed(
                "column",
                "column",
                DVec3::new(0.0, pulley - nominal::COLUMN_BEHIND_PULLEY_M, 0.0),
                one,
            ),
            placed("wheel_head", "wheel_head", DVec3::new(0.0, pulley, zs), one),
            placed(
                "spindle_housing",
                "spindle_housing",
                DVec3::new(0.0, -l4, zs),
                DVec3::new(1.0, l3 / nominal::L3_M, 1.0),
            ),
            placed(
                "bearing_front",
                "bearing_housing",
                DVec3::new(0.0, -l4 + l3, zs),
                one,
            ),
            placed(
                "bearing_rear",
                "bearing_housing",
                DVec3::new(0.0, -l4 - l3, zs),
                one,
            ),
            placed("belt_guard", "belt_guard", DVec3::new(0.0, pulley, zs), one),
            placed(
                "wheel_guard",
                "wheel_guard",
                DVec3::new(0.0, 0.0, zs),
                wheel_scale,
            ),
            placed("table/body", "table", DVec3::ZERO, one),
            placed("table/guideways", "guideways", pivot, one),
            placed(
                "table/exciter",
                "exciter",
                pivot + DVec3::new(nominal::STINGER_FROM_PIVOT_M, 0.0, -l2),
                one,
            ),
            placed(
                "table/osc/plate",
                "oscillating_table",
                DVec3::ZERO,
                DVec3::new(plate, 1.0, 1.0),
            ),
            placed(
                "table/osc/bracket",
                "exciter_bracket",
                DVec3::ZERO,
                DVec3::new(1.0, 1.0, l2 / nominal::L2_M),
            ),
            placed(
                "table/osc/surface/block",
                "workpiece",
                DVec3::ZERO,
                DVec3::new(length, b, nominal::WORKPIECE_HEIGHT_M),
            ),
            placed(
                "spindle/shaft",
                "spindle",
                DVec3::new(0.0, -l5 - nominal::SHAFT_END_M, 0.0),
                DVec3::new(1.0, shaft, 1.0),
            ),
            placed(
                "spindle/rotor/wheel",
                "wheel",
                DVec3::new(0.0, l4, 0.0),
                wheel_scale,
            ),
            placed(
                "spindle/rotor/pulley",
                "pulley",
                DVec3::new(0.0, -l5, 0.0),
                one,
            ),
        ];
        Self {
            wheel_radius_m: r,
            wheel_width_m: b,
            workpiece_length_m: length,
            l2_m: l2,
            l4_m: l4,
            spindle_z_m: zs,
            pivot_m: pivot,
            work_top_m: DVec3::new(l1, 0.0, l2),
            placements,
        }
    }
}

/// A force drawn as an arrow: where, how long, its label (with its true value) and
/// its colour.
#[derive(Debug, Clone, PartialEq)]
pub struct ForceArrow {
    pub origin: DVec3,
    pub vector: DVec3,
    pub label: String,
    pub color: [u8; 3],
}

impl ForceArrow {
    /// Where the arrow's value is written: just past its tip.
    pub fn label_at(&self) -> DVec3 {
        self.origin + 1.12 * self.vector
    }
}

/// The power of ten a force of `peak_n` needs at `scale_m_per_n` to be drawn at
/// least [`MIN_ARROW_M`] long (1 for a force long enough, or none at all).
pub fn magnification(peak_n: f64, scale_m_per_n: f64) -> f64 {
    let length = peak_n * scale_m_per_n;
    if length <= 0.0 || length >= MIN_ARROW_M || !length.is_finite() {
        return 1.0;
    }
    10f64.powi((MIN_ARROW_M / length).log10().ceil() as i32)
}

impl ForceArrow {
    /// An arrow for `force_n` (N, a vector) at `origin`, drawn at `scale_m_per_n`
    /// times `magnify`, and shortened to [`MAX_ARROW_M`] if longer.
    pub fn new(
        name: &str,
        origin: DVec3,
        force_n: DVec3,
        scale_m_per_n: f64,
        magnify: f64,
        color: [u8; 3],
    ) -> Self {
        let value = force_n.length();
        let shown = if value >= 0.1 {
            format!("{value:.2} N")
        } else {
            format!("{value:.2e} N")
        };
        let mut vector = force_n * scale_m_per_n * magnify;
        let mut label = format!("{name} {shown}");
        if magnify > 1.0 {
            label.push_str(&format!(" (drawn ×{magnify:.0})"));
        }
        if vector.length() > MAX_ARROW_M {
            vector *= MAX_ARROW_M / vector.length();
        }
        Self {
            origin,
            vector,
            label,
            color,
        }
    }
}

/// The largest value each force has had, by which its arrow's magnification is
/// chosen: a running peak only grows, so a force passing through zero never flips
/// its arrow's scale.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ForcePeaks {
    pub unbalance_n: f64,
    pub gyroscopic_n: f64,
}

impl ForcePeaks {
    pub fn observe(&mut self, s: &Sample) {
        self.unbalance_n = self.unbalance_n.max(s.f_w1x_n.hypot(s.f_w1z_n));
        self.gyroscopic_n = self.gyroscopic_n.max(s.f_gx_n.hypot(s.f_gz_n));
    }
}

/// A position and a turn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    pub translation: DVec3,
    pub rotation: DQuat,
}

/// The moving parts at one sample, and the forces.
#[derive(Debug, Clone, PartialEq)]
pub struct MachinePose {
    /// The table, in the lane's frame: along the feed with its deflection.
    pub table: Pose,
    /// The oscillating table, in the table's frame: the imposed motion and the
    /// deflection along x, z, and the tilt about its axis.
    pub oscillating_table: Pose,
    /// The spindle, in the lane's frame: deflected and tilted.
    pub spindle: Pose,
    /// The point of the drawn workpiece surface under the wheel (lane frame): the
    /// close-up's frame, so that its camera rides with the work under the wheel.
    pub contact_point: DVec3,
    /// The close-up's wheel centre, in the close-up's frame (the contact point,
    /// magnified [`CLOSE_UP_MAGNIFICATION`] times): one radius up, raised by the
    /// relative motion's dynamic part at the relief's scale.
    pub contact_wheel: DVec3,
    /// Arrows in the machine view, all at [`MACHINE_FORCE_SCALE_M_PER_N`].
    pub arrows: Vec<ForceArrow>,
    /// F_n and F_t in the close-up, at [`CONTACT_FORCE_SCALE_M_PER_N`].
    pub contact_arrows: Vec<ForceArrow>,
}

/// The colours of the forces.
const GRINDING: [u8; 3] = [220, 40, 40];
const TANGENTIAL: [u8; 3] = [240, 170, 30];
const UNBALANCE: [u8; 3] = [160, 60, 200];
const GYROSCOPIC: [u8; 3] = [40, 180, 170];
const EXCITER: [u8; 3] = [200, 60, 60];

impl MachinePose {
    /// The poses at sample `s` of `mode`'s machine: each coordinate drawn as the
    /// exciter's imposed motion (`s.imposed_q`) times its factor plus the rest of its
    /// deviation times the deflections' factor; `z_rel_dynamic_m` is the relative
    /// motion less its running mean over the pass.
    pub fn new(
        layout: &Layout,
        mode: Mode,
        s: &Sample,
        x: &Exaggeration,
        z_rel_dynamic_m: f64,
        peaks: &ForcePeaks,
    ) -> Self {
        let mut q = s.q;
        q[dof::U1] -= s.drive_m;
        q[dof::U2] -= s.drive_m;
        let imposed = &s.imposed_q;
        let mut drawn = [0.0; NQ];
        for i in 0..NQ {
            drawn[i] = x.imposed_motion * imposed[i] + x.deflections * (q[i] - imposed[i]);
        }
        let length = layout.workpiece_length_m;
        let work_x = layout.pivot_m.x + layout.work_top_m.x;
        let table = Pose {
            translation: DVec3::new(s.along_m - 0.5 * length - work_x + drawn[dof::U1], 0.0, 0.0),
            rotation: DQuat::IDENTITY,
        };
        // Tilting by −α2y raises the contact side by l1·α2y, as in z_c = z2 + l1·α2y.
        let oscillating_table = Pose {
            translation: layout.pivot_m
                + DVec3::new(drawn[dof::U2] - drawn[dof::U1], 0.0, drawn[dof::Z2]),
            rotation: DQuat::from_rotation_y(-drawn[dof::A2Y]),
        };
        let spindle = Pose {
            translation: DVec3::new(
                drawn[dof::X4],
                -layout.l4_m,
                layout.spindle_z_m + drawn[dof::Z4],
            ),
            rotation: DQuat::from_rotation_z(-drawn[dof::A4Z])
                * DQuat::from_rotation_x(drawn[dof::A4X]),
        };
        // The surface point under the wheel, carried by both tables.
        let under_wheel = layout.work_top_m + DVec3::new(0.5 * length - s.along_m, 0.0, 0.0);
        let contact_point = table.translation
            + oscillating_table.translation
            + oscillating_table.rotation * under_wheel;
        let r = layout.wheel_radius_m;
        let m = CLOSE_UP_MAGNIFICATION;
        let contact_wheel = DVec3::new(0.0, 0.0, m * (r + x.relief * z_rel_dynamic_m));
        // Arrows stand in front of the wheel's outer face, where the camera sees them.
        let front = 0.5 * layout.wheel_width_m + 0.02;
        let wheel_centre = DVec3::new(
            x.deflections * s.wheel_x_m,
            front,
            layout.spindle_z_m + x.deflections * s.wheel_z_m,
        );
        let rim = wheel_centre - DVec3::new(0.0, 0.0, r);
        let stinger = table.translation
            + oscillating_table.translation
            + oscillating_table.rotation * DVec3::new(-0.07, 0.0, -layout.l2_m)
            + DVec3::new(0.0, 0.07, 0.0);
        let k = MACHINE_FORCE_SCALE_M_PER_N;
        let mut arrows = vec![
            ForceArrow::new("F_n", rim, DVec3::new(0.0, 0.0, s.f_n_n), k, 1.0, GRINDING),
            ForceArrow::new(
                "F_t",
                rim,
                DVec3::new(s.f_t_n, 0.0, 0.0),
                k,
                1.0,
                TANGENTIAL,
            ),
            ForceArrow::new(
                "unbalance",
                wheel_centre,
                DVec3::new(s.f_w1x_n, 0.0, s.f_w1z_n),
                k,
                magnification(peaks.unbalance_n, k),
                UNBALANCE,
            ),
            ForceArrow::new(
                "gyroscopic",
                wheel_centre,
                DVec3::new(s.f_gx_n, 0.0, s.f_gz_n),
                k,
                magnification(peaks.gyroscopic_n, k),
                GYROSCOPIC,
            ),
        ];
        if mode == Mode::Vibratory {
            // A positive F_w2 pushes the oscillating table against the feed (eq. 12).
            arrows.push(ForceArrow::new(
                "exciter",
                stinger,
                DVec3::new(-s.f_w2_n, 0.0, 0.0),
                k,
                1.0,
                EXCITER,
            ));
        }
        let contact_arrows = contact_arrows(layout, s, contact_wheel);
        Self {
            table,
            oscillating_table,
            spindle,
            contact_wheel,
            contact_point,
            arrows,
            contact_arrows,
        }
    }
}

/// F_n and F_t in the close-up at [`CONTACT_FORCE_SCALE_M_PER_N`], in its magnified
/// frame, just in front of the wheel's face at its rim.
fn contact_arrows(layout: &Layout, s: &Sample, contact_wheel: DVec3) -> Vec<ForceArrow> {
    let m = CLOSE_UP_MAGNIFICATION;
    let r = layout.wheel_radius_m;
    let kc = CONTACT_FORCE_SCALE_M_PER_N * m;
    // The close-up's arrows stand just in front of the wheel's face, at its rim.
    let bottom = contact_wheel + m * DVec3::new(0.0, 0.5 * layout.wheel_width_m + 0.0005, -r);
    vec![
        ForceArrow::new(
            "F_n",
            bottom,
            DVec3::new(0.0, 0.0, s.f_n_n),
            kc,
            1.0,
            GRINDING,
        ),
        ForceArrow::new(
            "F_t",
            bottom,
            DVec3::new(s.f_t_n, 0.0, 0.0),
            kc,
            1.0,
            TANGENTIAL,
        ),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene() -> Scene {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("scenes")
            .join("paper-vibratory.toml");
        Scene::load(&path).expect("the paper scene loads")
    }

    /// A sample of the machine at rest at its nominal place, the wheel `along_m` into
    /// the pass.
    fn at_rest(along_m: f64) -> Sample {
        let zeros = [0.0f64; NQ];
        let mut s: Sample = serde_json::from_value(serde_json::json!({
            "t_s": 0.0, "pass": 0, "pass_start_s": 0.0, "drive_m": along_m,
            "feed_m_per_s": 0.1, "drive_m_per_s": 0.1, "along_m": along_m,
            "cut_direction": 1.0, "q": zeros, "v": zeros,
            "x3_m": 0.0, "z3_m": 0.0, "x_work_m": 0.0, "z_work_m": 0.0,
            "x_rel_m": 0.0, "z_rel_m": 0.0, "f_n_n": 0.0, "f_t_n": 0.0,
            "f_w1x_n": 0.0, "f_w1z_n": 0.0, "f_w2_n": 0.0, "f_w2_quadrature_n": 0.0,
            "f_gx_n": 0.0, "f_gz_n": 0.0, "depth_m": 0.0, "set_depth_m": 0.0,
            "v_w_m_per_s": 0.1, "surface_m": 0.0, "wheel_wear_m": 0.0,
            "wheel_angle_rad": 0.0, "imposed_q": zeros, "wheel_x_m": 0.0,
            "wheel_z_m": 0.0, "contact_length_m": 0.0
        }))
        .expect("a sample");
        s.q[dof::U1] = along_m;
        s.q[dof::U2] = along_m;
        s
    }

    #[test]
    fn zero_deflection_gives_the_nominal_pose() {
        let sc = scene();
        let layout = Layout::new(&sc);
        let x = Exaggeration::default();
        for along in [0.0, 0.0125, 0.025] {
            let pose = MachinePose::new(
                &layout,
                Mode::Vibratory,
                &at_rest(along),
                &x,
                0.0,
                &ForcePeaks::default(),
            );
            assert_eq!(pose.oscillating_table.translation, layout.pivot_m);
            assert_eq!(pose.oscillating_table.rotation, DQuat::IDENTITY);
            assert_eq!(
                pose.spindle.translation,
                DVec3::new(0.0, -sc.spindle.l4_m, layout.spindle_z_m)
            );
            assert_eq!(pose.spindle.rotation, DQuat::IDENTITY);
            // The point of the workpiece under the wheel is at the contact, whatever
            // the table's travel, and the close-up's wheel stands on it.
            assert!(
                pose.contact_point
                    .abs_diff_eq(DVec3::new(0.0, 0.0, nominal::CONTACT_Z_M), 1e-12)
            );
            let m = CLOSE_UP_MAGNIFICATION;
            assert!(
                pose.contact_wheel
                    .abs_diff_eq(DVec3::new(0.0, 0.0, m * layout.wheel_radius_m), 1e-12)
            );
        }
    }

    #[test]
    fn each_coordinate_is_drawn_with_its_own_factor() {
        let sc = scene();
        let layout = Layout::new(&sc);
        let x = Exaggeration {
            deflections: 1000.0,
            imposed_motion: 10.0,
            relief: 1.0,
        };
        let mut s = at_rest(0.01);
        s.q[dof::U2] += 9e-6;
        s.q[dof::Z4] = 2e-6;
        s.imposed_q[dof::U2] = 8e-6;
        let pose = MachinePose::new(
            &layout,
            Mode::Vibratory,
            &s,
            &x,
            0.0,
            &ForcePeaks::default(),
        );
        // 8 µm imposed ×10 plus 1 µm deflection ×1000.
        let dx = pose.oscillating_table.translation.x - layout.pivot_m.x;
        assert!((dx - (8e-5 + 1e-3)).abs() < 1e-12, "{dx}");
        assert!((pose.spindle.translation.z - layout.spindle_z_m - 2e-3).abs() < 1e-12);
    }

    #[test]
    fn a_clamped_arrow_keeps_its_true_label_and_a_magnified_one_says_so() {
        let long = ForceArrow::new(
            "F_n",
            DVec3::ZERO,
            DVec3::new(0.0, 0.0, 500.0),
            2e-3,
            1.0,
            GRINDING,
        );
        assert!((long.vector.length() - MAX_ARROW_M).abs() < 1e-12);
        assert_eq!(long.label, "F_n 500.00 N");
        let k = magnification(3e-3, 2e-3);
        assert_eq!(k, 10_000.0);
        let small = ForceArrow::new(
            "gyroscopic",
            DVec3::ZERO,
            DVec3::new(3e-3, 0.0, 0.0),
            2e-3,
            k,
            GYROSCOPIC,
        );
        assert!((small.vector.length() - 0.06).abs() < 1e-12);
        assert_eq!(small.label, "gyroscopic 3.00e-3 N (drawn ×10000)");
        assert_eq!(magnification(25.0, 2e-3), 1.0);
        assert_eq!(magnification(0.0, 2e-3), 1.0);
    }
}
