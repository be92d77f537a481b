//! The surface grinder in 3D: its parts (`assets/*.glb`, embedded in the binary)
//! logged once where the scene puts them, and at each frame the moving parts, the
//! force arrows, the relief of the ground surface, and the contact close-up's wheel
//! with its waviness ring. The poses come from `viz::pose`; this file only logs.
//!
//! Entities under `machine/<mode>`: the parts, `table` (moving along the feed) with
//! `table/osc` (the oscillating table) and `table/osc/surface` (the workpiece's top
//! face: relief tiles, the block, the colour legend), `spindle` with `spindle/rotor`,
//! `ghost` (the undeflected spindle), `forces`, and `contact/…` (shown only in the
//! close-up: its wheel, arrows at its own scale, the contact length and the labels).

use super::paths;
use glam::{DQuat, DVec3, Quat};
use rerun::components::FillMode;
use rerun::{
    Angle, Arrows3D, Asset3D, Cylinders3D, LineStrips3D, Mesh3D, Points3D, RecordingStream,
    RecordingStreamError, RotationAxisAngle, Transform3D,
};

use super::plots;
use super::pose::{CLOSE_UP_MAGNIFICATION, ForcePeaks, Layout, MachinePose, Placement};
use super::relief::{self, Relief, WheelRing};
use super::style::{color, lane_x};
use crate::scene::{Mode, Scene, SurfaceIndex};
use crate::session::{Exaggeration, LiveStats};
use crate::sim::Sample;

/// The parts' glTF binaries, as `parts::generate` writes them into `assets/`.
const PARTS: [(&str, &[u8]); 16] = [
    ("bed", include_bytes!("../../assets/bed.glb")),
    ("column", include_bytes!("../../assets/column.glb")),
    ("wheel_head", include_bytes!("../../assets/wheel_head.glb")),
    (
        "spindle_housing",
        include_bytes!("../../assets/spindle_housing.glb"),
    ),
    (
        "bearing_housing",
        include_bytes!("../../assets/bearing_housing.glb"),
    ),
    ("belt_guard", include_bytes!("../../assets/belt_guard.glb")),
    (
        "wheel_guard",
        include_bytes!("../../assets/wheel_guard.glb"),
    ),
    ("table", include_bytes!("../../assets/table.glb")),
    ("guideways", include_bytes!("../../assets/guideways.glb")),
    ("exciter", include_bytes!("../../assets/exciter.glb")),
    (
        "oscillating_table",
        include_bytes!("../../assets/oscillating_table.glb"),
    ),
    (
        "exciter_bracket",
        include_bytes!("../../assets/exciter_bracket.glb"),
    ),
    ("workpiece", include_bytes!("../../assets/workpiece.glb")),
    ("spindle", include_bytes!("../../assets/spindle.glb")),
    ("wheel", include_bytes!("../../assets/wheel.glb")),
    ("pulley", include_bytes!("../../assets/pulley.glb")),
];

/// The bytes of a part.
pub fn part_bytes(name: &str) -> Option<&'static [u8]> {
    PARTS.iter().find(|(n, _)| *n == name).map(|(_, b)| *b)
}

/// The bytes of the parts one machine logs for `scene` (each placement's).
pub fn parts_bytes(scene: &Scene) -> usize {
    Layout::new(scene)
        .placements
        .iter()
        .filter_map(|p| part_bytes(p.part))
        .map(<[u8]>::len)
        .sum()
}

/// The labels' text colour.
const LABEL: [u8; 3] = [250, 250, 250];

/// The guards wear the mode's colour, lightened, so that the two machines of a
/// comparison tell apart at a glance.
const TINTED: [&str; 2] = ["wheel_guard", "belt_guard"];

/// Rates at which the slower things are sent: the wheel's turn and its waviness
/// ring at 500 Hz of simulated time, the labels at 25 Hz (the relief's tiles at
/// most every [`relief::LOG_EVERY_S`], with the frames).
const SLOW_EVERY_S: f64 = 0.002;
const LABEL_EVERY_S: f64 = 0.04;
/// How deep the close-up draws the wheel's face from its periphery (m).
const RIM_BAND_M: f64 = 1.2e-3;
/// The close-up's force labels, beside its arrows.
const CONTACT_FORCE_LABELS: &str = "contact/force_labels";
/// The poses are sent at least this often, and at least [`FRAMES_PER_PERIOD`] times
/// per period of the fastest motion drawn.
const MIN_FRAMES_PER_S: f64 = 500.0;
pub const FRAMES_PER_PERIOD: f64 = 8.0;

fn v3(p: DVec3) -> [f32; 3] {
    [p.x as f32, p.y as f32, p.z as f32]
}

fn quat(q: DQuat) -> Quat {
    Quat::from_xyzw(q.x as f32, q.y as f32, q.z as f32, q.w as f32)
}

/// The turn that stands a glTF part (y up) in the machine's frame (z up).
fn y_up_to_z_up() -> Quat {
    Quat::from_rotation_x(std::f32::consts::FRAC_PI_2)
}

/// One machine of the recording (one mode).
pub struct Machine {
    root: String,
    mode: Mode,
    /// The machine in force: a conventional run whose vibration is switched on
    /// runs released and vibrating from then (`since_s`).
    in_force: Mode,
    since_s: Option<f64>,
    layout: Layout,
    exaggeration: Exaggeration,
    peaks: ForcePeaks,
    relief: Relief,
    ring: WheelRing,
    /// The pass of the last sample (the relief's pass ends with it).
    pass: Option<u32>,
    /// The model keeps the surface as a profile, sent after each pass.
    true_profile: bool,
    frame_every_s: f64,
    next_frame_s: f64,
    next_slow_s: f64,
    next_label_s: f64,
    arrows_started: bool,
    frames: Frames,
}

impl Machine {
    /// `watched`: a viewer follows the run, so that frames also go out after
    /// [`plots::BATCH_WALL`] of wall time.
    /// The machine of `mode`, its relief coloured on the run's shared `scale`.
    pub fn new(
        scene: &Scene,
        mode: Mode,
        exaggeration: Exaggeration,
        watched: bool,
        scale: relief::ColorScale,
    ) -> Self {
        Self {
            root: paths::machine(mode),
            mode,
            in_force: mode,
            since_s: None,
            layout: Layout::new(scene),
            exaggeration,
            peaks: ForcePeaks::default(),
            relief: Relief::new(scene, scale),
            ring: WheelRing::default(),
            pass: None,
            true_profile: scene.process.surface == SurfaceIndex::Position,
            frame_every_s: 1.0 / MIN_FRAMES_PER_S,
            next_frame_s: 0.0,
            next_slow_s: 0.0,
            next_label_s: 0.0,
            arrows_started: false,
            frames: Frames::new(watched),
        }
    }

    /// New factors: the relief and the labels are sent again at the next frame.
    pub fn set_exaggeration(&mut self, x: Exaggeration) {
        self.exaggeration = x;
        self.relief.pass_ended();
        self.next_label_s = 0.0;
    }

    /// The vibration is switched on or off at `t_s`: the machine in force changes,
    /// with its exciter arrow and its name ("conventional
    /// grinding, vibration on from 0.9 s"). The frames so far go out first, as a
    /// batch's frames all have the same arrows.
    pub fn set_vibration(
        &mut self,
        rec: &RecordingStream,
        on: bool,
        t_s: f64,
    ) -> Result<(), RecordingStreamError> {
        let in_force = if on {
            Mode::Vibratory
        } else {
            Mode::Conventional
        };
        if in_force == self.in_force {
            return Ok(());
        }
        self.flush(rec)?;
        self.in_force = in_force;
        self.since_s = Some(t_s);
        self.arrows_started = false;
        self.next_label_s = 0.0;
        rec.set_duration_secs(paths::TIMELINE, t_s);
        self.log_name(rec)
    }

    /// The machine's name over it, with a live change of its mode.
    pub fn name(&self) -> String {
        format!("{} grinding{}", self.mode.name(), self.switched())
    }

    /// The run's name in the plots' legends: its mode, and the switch if there was
    /// one ("conventional, vibration on from 0.9 s").
    pub fn run_name(&self) -> String {
        format!("{}{}", self.mode.name(), self.switched())
    }

    /// ", vibration on from 0.9 s" once the vibration was switched against the mode.
    fn switched(&self) -> String {
        match self.since_s {
            Some(t) if self.in_force != self.mode => format!(
                ", vibration {} from {} s",
                if self.in_force == Mode::Vibratory {
                    "on"
                } else {
                    "off"
                },
                crate::session::shown_factor((t * 1e3).round() / 1e3)
            ),
            _ => String::new(),
        }
    }

    fn log_name(&self, rec: &RecordingStream) -> Result<(), RecordingStreamError> {
        rec.log(
            self.path("name"),
            // White reads on the label's box in both of the viewer's themes (the mode's
            // own colour did not on the light one); the guards carry the colour.
            &Points3D::new([[0.0, 0.6, 1.8]])
                .with_radii([0.0])
                .with_colors([LABEL])
                .with_labels([self.name()])
                .with_show_labels(true),
        )
    }

    /// The fastest motion drawn is at `f_hz`: the poses go out at least
    /// [`FRAMES_PER_PERIOD`] times per period of it.
    pub fn set_fastest_motion(&mut self, f_hz: f64) {
        self.frame_every_s = 1.0 / (FRAMES_PER_PERIOD * f_hz).max(MIN_FRAMES_PER_S);
    }

    fn path(&self, tail: &str) -> String {
        format!("{}/{tail}", self.root)
    }

    /// The parts, where the scene puts them, and what never changes.
    pub fn log_static(&self, rec: &RecordingStream) -> Result<(), RecordingStreamError> {
        rec.log_static(paths::MACHINE, &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())?;
        rec.log_static(
            self.root.clone(),
            &Transform3D::from_translation_rotation(
                [lane_x(self.mode), 0.0, 0.0],
                Quat::from_rotation_z(std::f32::consts::PI),
            ),
        )?;
        // The workpiece's top face, where the relief and the block hang.
        rec.log_static(
            self.path(paths::SURFACE),
            &Transform3D::from_translation(v3(self.layout.work_top_m)),
        )?;
        for p in &self.layout.placements {
            self.log_part(rec, p)?;
        }
        let l = &self.layout;
        let (r, b) = (l.wheel_radius_m as f32, l.wheel_width_m as f32);
        // The undeflected spindle and wheel, for comparison.
        let along_y = RotationAxisAngle::new([1.0, 0.0, 0.0], Angle::from_degrees(-90.0));
        let zs = l.spindle_z_m as f32;
        let l4 = l.l4_m as f32;
        rec.log_static(
            self.path("ghost"),
            &Cylinders3D::from_lengths_and_radii([0.45, b], [0.021, r])
                .with_centers([[0.0, -l4, zs], [0.0, 0.0, zs]])
                .with_rotation_axis_angles([along_y, along_y])
                .with_colors([[255, 255, 255, 90]])
                .with_fill_mode(FillMode::MajorWireframe),
        )?;
        rec.set_duration_secs(paths::TIMELINE, 0.0);
        self.log_name(rec)?;
        self.log_rim(rec)?;
        self.log_legend(rec)?;
        self.log_legend_ticks(rec)
    }

    /// The close-up's wheel: its rim near the contact, true to its curvature, as a
    /// band of the wheel's face [`RIM_BAND_M`] deep with its periphery drawn darker
    /// (the magnified frame's heights are not exaggerated but the relief's are, so
    /// a whole solid wheel would hide the relief it rides on). The rim's waviness is
    /// the ring that turns with it.
    fn log_rim(&self, rec: &RecordingStream) -> Result<(), RecordingStreamError> {
        let m = CLOSE_UP_MAGNIFICATION;
        let r = self.layout.wheel_radius_m;
        let y = 0.5 * self.layout.wheel_width_m;
        let half_angle = 0.03 / r;
        const STEPS: u32 = 240;
        let at = |i: u32, radius: f64| {
            let a = std::f64::consts::PI + half_angle * (f64::from(i) / 120.0 - 1.0);
            [
                (m * radius * a.sin()) as f32,
                (m * y) as f32,
                (m * radius * a.cos()) as f32,
            ]
        };
        let periphery: Vec<[f32; 3]> = (0..=STEPS).map(|i| at(i, r)).collect();
        let band: Vec<[f32; 3]> = (0..=STEPS)
            .flat_map(|i| [at(i, r), at(i, r - RIM_BAND_M)])
            .collect();
        let triangles: Vec<[u32; 3]> = (0..STEPS)
            .flat_map(|i| {
                let (a, b, c, d) = (2 * i, 2 * i + 1, 2 * i + 2, 2 * i + 3);
                [[a, b, c], [b, d, c]]
            })
            .collect();
        rec.log_static(
            self.path("contact/wheel/rim"),
            &LineStrips3D::new([periphery])
                .with_radii([(m * 0.00005) as f32])
                .with_colors([[120, 100, 60]]),
        )?;
        rec.log_static(
            self.path("contact/wheel/face"),
            &Mesh3D::new(band)
                .with_vertex_normals(vec![[0.0f32, 1.0, 0.0]; 2 * (STEPS as usize + 1)])
                .with_triangle_indices(triangles)
                .with_albedo_factor(rerun::Rgba32::from_rgb(176, 160, 120)),
        )
    }

    fn log_part(&self, rec: &RecordingStream, p: &Placement) -> Result<(), RecordingStreamError> {
        let Some(bytes) = part_bytes(p.part) else {
            return Ok(());
        };
        let entity = self.path(p.path);
        // glTF's axes are (x, z, −y) of the machine's: a scale along the machine's y
        // is the part's z.
        let scale = [p.scale.x as f32, p.scale.z as f32, p.scale.y as f32];
        rec.log_static(
            entity.clone(),
            &Transform3D::from_translation_rotation_scale(v3(p.translation), y_up_to_z_up(), scale),
        )?;
        let mut asset = Asset3D::from_file_contents(bytes.to_vec(), Some(rerun::MediaType::glb()));
        if TINTED.contains(&p.part) {
            let c = color(self.mode).map(|c| ((2 * u16::from(c) + 235) / 3) as u8);
            asset = asset.with_albedo_factor(rerun::datatypes::Rgba32::from(c));
        }
        rec.log_static(entity, &asset)
    }

    /// The relief's colour scale, in front of the workpiece, and its caption.
    fn log_legend(&self, rec: &RecordingStream) -> Result<(), RecordingStreamError> {
        let half_l = 0.5 * self.layout.workpiece_length_m;
        let y0 = 0.5 * self.layout.wheel_width_m + 0.003;
        let stops = 21;
        let mut positions = Vec::new();
        let mut colors = Vec::new();
        let mut triangles = Vec::new();
        for i in 0..stops {
            let t = f64::from(i) / f64::from(stops - 1);
            // Low values on the right as the close-up sees it (the −x side).
            let x = half_l - 2.0 * half_l * t;
            // The gradient spans the scale whatever its range: the ticks give it.
            let c = relief::color(2.0 * t - 1.0, 1.0);
            for y in [y0, y0 + 0.003] {
                positions.push([x as f32, y as f32, 0.0]);
                colors.push(c);
            }
            if i > 0 {
                let k = 2 * i as u32;
                triangles.push([k - 2, k - 1, k]);
                triangles.push([k - 1, k + 1, k]);
            }
        }
        let legend = self.path(paths::SURFACE_LEGEND);
        rec.log_static(
            legend.clone(),
            &Mesh3D::new(positions)
                .with_vertex_colors(colors)
                .with_triangle_indices(triangles),
        )?;
        // Behind the workpiece (above it, seen from the surface view's camera): a 5 mm
        // scale, and the way the wheel runs over the work in a pass.
        let back = -(0.5 * self.layout.wheel_width_m + 0.002);
        rec.log_static(
            format!("{legend}/scale"),
            &LineStrips3D::new([[
                [half_l as f32, back as f32, 0.0],
                [(half_l - 0.005) as f32, back as f32, 0.0],
            ]])
            .with_radii([0.0002])
            .with_colors([LABEL])
            .with_labels(["5 mm"])
            .with_show_labels(true),
        )?;
        rec.log_static(
            format!("{legend}/travel"),
            &Arrows3D::from_vectors([[-0.008f32, 0.0, 0.0]])
                .with_origins([[(-half_l + 0.009) as f32, back as f32, 0.0]])
                .with_radii([0.0002])
                .with_colors([LABEL])
                .with_labels(["the wheel's way in a pass"])
                .with_show_labels(true),
        )
    }

    /// The colour scale's range on its legend, from the time it is logged at: the
    /// scale widens as the waviness grows, and says so.
    fn log_legend_ticks(&self, rec: &RecordingStream) -> Result<(), RecordingStreamError> {
        let half_l = 0.5 * self.layout.workpiece_length_m;
        let y0 = 0.5 * self.layout.wheel_width_m + 0.003;
        let range_um = self.relief.color_range_m() * 1e6;
        let heights =
            crate::session::shown_factor(self.relief.height_factor(self.exaggeration.relief));
        let ticks = [
            (half_l, format!("−{range_um} µm")),
            (
                0.0,
                format!("0: pass mean\nheights ×{heights}, the scale follows the run"),
            ),
            (-half_l, format!("+{range_um} µm")),
        ];
        rec.log(
            format!("{}/ticks", self.path(paths::SURFACE_LEGEND)),
            &Points3D::new(
                ticks
                    .iter()
                    .map(|(x, _)| [*x as f32, (y0 + 0.0015) as f32, 0.0005]),
            )
            .with_radii([0.0])
            .with_labels(ticks.iter().map(|(_, t)| t.clone()))
            .with_colors([LABEL])
            .with_show_labels(true),
        )
    }

    /// A sample of the run: the relief, the ring and the running figures take it in,
    /// and the frames due at its time are sent.
    pub fn sample(
        &mut self,
        rec: &RecordingStream,
        s: &Sample,
        stats: &LiveStats,
    ) -> Result<(), RecordingStreamError> {
        if self.pass.is_some_and(|p| p != s.pass) {
            self.relief.pass_ended();
        }
        self.pass = Some(s.pass);
        self.relief.sample(s);
        self.ring.sample(s);
        self.peaks.observe(s);
        if s.t_s >= self.next_slow_s || s.t_s >= self.next_frame_s {
            rec.set_duration_secs(paths::TIMELINE, s.t_s);
        }
        if s.t_s >= self.next_frame_s {
            self.next_frame_s = s.t_s + self.frame_every_s;
            self.log_frame(rec, s, s.z_rel_m - stats.z_rel_pass_mean_m)?;
            // The tile under the wheel follows at the frames' pace (at most every
            // relief::LOG_EVERY_S), so that the relief keeps up with the wheel.
            if self.relief.log(
                rec,
                &self.path(paths::SURFACE),
                s.t_s,
                self.exaggeration.relief,
                false,
            )? {
                self.log_legend_ticks(rec)?;
            }
            if self.frames.due() {
                self.flush(rec)?;
            }
        }
        if s.t_s >= self.next_slow_s {
            self.next_slow_s = s.t_s + SLOW_EVERY_S;
            // The wheel turns at 48 rev/s: the slower rate still gives it ten frames a turn.
            self.frames
                .turn(s.t_s, quat(DQuat::from_rotation_y(s.wheel_angle_rad)));
            let drawn = self.relief.height_factor(self.exaggeration.relief);
            if self.ring.due(s.t_s) {
                // In the close-up's magnified frame.
                let m = CLOSE_UP_MAGNIFICATION;
                let y = 0.5 * self.layout.wheel_width_m + 0.0004;
                let points = self
                    .ring
                    .points(m * self.layout.wheel_radius_m, m * y, m * drawn);
                rec.log(
                    self.path("contact/wheel/rotor/waviness"),
                    &LineStrips3D::new([points])
                        .with_radii([m as f32 * 0.00003])
                        .with_colors([[40, 70, 170]]),
                )?;
            }
        }
        Ok(())
    }

    /// Sends the frames buffered so far.
    pub fn flush(&mut self, rec: &RecordingStream) -> Result<(), RecordingStreamError> {
        self.frames.send(rec, &self.root)?;
        self.relief.flush(rec, &self.path(paths::SURFACE))
    }

    /// The model's own profile after `pass` (the position form) replaces the relief.
    pub fn profile(
        &mut self,
        rec: &RecordingStream,
        t_s: f64,
        pass: u32,
        spacing_m: f64,
        cut_m: &[f32],
    ) -> Result<(), RecordingStreamError> {
        if !self.true_profile {
            return Ok(());
        }
        self.relief.profile(pass, spacing_m, cut_m);
        rec.set_duration_secs(paths::TIMELINE, t_s);
        if self.relief.log(
            rec,
            &self.path(paths::SURFACE),
            t_s,
            self.exaggeration.relief,
            true,
        )? {
            self.log_legend_ticks(rec)?;
        }
        Ok(())
    }

    /// Sends the poses at `s`, the relative motion's dynamic part being
    /// `z_rel_dynamic_m`.
    fn log_frame(
        &mut self,
        rec: &RecordingStream,
        s: &Sample,
        z_rel_dynamic_m: f64,
    ) -> Result<(), RecordingStreamError> {
        // The close-up's wheel rides on the relief at the relief's drawn factor.
        let exaggeration = Exaggeration {
            relief: self.relief.height_factor(self.exaggeration.relief),
            ..self.exaggeration
        };
        let pose = MachinePose::new(
            &self.layout,
            self.in_force,
            s,
            &exaggeration,
            z_rel_dynamic_m,
            &self.peaks,
        );
        self.frames.push(s.t_s, &pose);
        let labels = s.t_s >= self.next_label_s;
        if labels {
            self.next_label_s = s.t_s + LABEL_EVERY_S;
        }
        for (entity, arrows, radius) in [
            ("forces", &pose.arrows, 0.003),
            ("contact/forces", &pose.contact_arrows, 0.0006),
        ] {
            // What does not change goes once; the vectors and origins go in columns.
            // The arrows' own labels (in their colour, over them) show on hover only.
            if !self.arrows_started {
                rec.log(
                    self.path(entity),
                    &Arrows3D::update_fields()
                        .with_colors(arrows.iter().map(|a| a.color))
                        .with_radii([radius])
                        .with_show_labels(false),
                )?;
            }
            if labels {
                rec.log(
                    self.path(entity),
                    &Arrows3D::update_fields().with_labels(arrows.iter().map(|a| a.label.clone())),
                )?;
            }
        }
        // The close-up's forces are read at their tips, in the labels' light colour
        // (a red label over the red arrow could not be read).
        if !self.arrows_started {
            rec.log(
                self.path(CONTACT_FORCE_LABELS),
                &Points3D::update_fields()
                    .with_colors([LABEL])
                    .with_radii([0.0])
                    .with_show_labels(true),
            )?;
        }
        if labels {
            rec.log(
                self.path(CONTACT_FORCE_LABELS),
                &Points3D::update_fields()
                    .with_labels(pose.contact_arrows.iter().map(|a| a.label.clone())),
            )?;
        }
        self.arrows_started = true;
        if labels {
            self.log_contact_labels(rec, s, &pose)?;
        }
        Ok(())
    }

    /// The close-up's marks: the contact length on the wheel's rim, and what the
    /// depth of cut and the factors are.
    fn log_contact_labels(
        &self,
        rec: &RecordingStream,
        s: &Sample,
        pose: &MachinePose,
    ) -> Result<(), RecordingStreamError> {
        // The close-up's frame is magnified: its marks are drawn at m times their size.
        let m = CLOSE_UP_MAGNIFICATION;
        let r = self.layout.wheel_radius_m;
        // Up-grinding: the contact runs from the lowest point of the wheel towards
        // the uncut stock, on the −x side (l_c = √(a·d_s)).
        let contact_length = s.contact_length_m;
        let y = 0.5 * self.layout.wheel_width_m + 0.001;
        let arc: Vec<[f32; 3]> = (0..=16)
            .map(|i| {
                let a = std::f64::consts::PI + contact_length / r * f64::from(i) / 16.0;
                [
                    (m * r * a.sin()) as f32,
                    (m * y) as f32,
                    (m * r * a.cos()) as f32,
                ]
            })
            .collect();
        rec.log(
            self.path("contact/wheel/contact_length"),
            &LineStrips3D::new([arc])
                .with_radii([(m * 0.00006) as f32])
                .with_colors([[220, 30, 30]]),
        )?;
        let text = if s.depth_m > 0.0 {
            format!(
                "depth of cut a = {:.3} µm, contact length l_c = √(a·d_s) = {:.2} mm",
                s.depth_m * 1e6,
                contact_length * 1e3
            )
        } else {
            "out of contact".to_string()
        };
        // Below the contact, on the workpiece's side face (the close-up's frame is the
        // contact's).
        let at = pose.contact_wheel
            + m * DVec3::new(0.0, 0.5 * self.layout.wheel_width_m + 0.001, -0.0025 - r);
        rec.log(
            self.path("contact/label"),
            &Points3D::new([v3(at)])
                .with_radii([0.0])
                .with_labels([text])
                .with_colors([LABEL])
                .with_show_labels(true),
        )
    }
}

/// The poses of the moving parts and the arrows, buffered and sent in columns (one
/// message per entity and batch instead of one per frame: at 1400 frames a second
/// and seven entities per machine, single logs cost more than the simulation).
struct Frames {
    times_s: Vec<f64>,
    table: Vec<([f32; 3], Quat)>,
    oscillating_table: Vec<([f32; 3], Quat)>,
    spindle: Vec<([f32; 3], Quat)>,
    contact: Vec<[f32; 3]>,
    contact_wheel: Vec<[f32; 3]>,
    /// The machine view's arrows and the close-up's, and where the close-up's
    /// labels stand.
    arrows: [ArrowFrames; 2],
    contact_labels: Vec<[f32; 3]>,
    turn_times_s: Vec<f64>,
    turns: Vec<Quat>,
    watched: bool,
    flushed: std::time::Instant,
}

/// One arrow entity's vectors and origins, frame after frame, and how many arrows a
/// frame has.
type ArrowFrames = (Vec<[f32; 3]>, Vec<[f32; 3]>, usize);

/// Frames buffered before a batch goes out, at most.
const FRAME_BATCH: usize = 4096;

impl Frames {
    fn new(watched: bool) -> Self {
        Self {
            times_s: Vec::new(),
            table: Vec::new(),
            oscillating_table: Vec::new(),
            spindle: Vec::new(),
            contact: Vec::new(),
            contact_wheel: Vec::new(),
            arrows: Default::default(),
            contact_labels: Vec::new(),
            turn_times_s: Vec::new(),
            turns: Vec::new(),
            watched,
            flushed: std::time::Instant::now(),
        }
    }

    fn push(&mut self, t_s: f64, pose: &MachinePose) {
        let tr = |p: &super::pose::Pose| (v3(p.translation), quat(p.rotation));
        self.times_s.push(t_s);
        self.table.push(tr(&pose.table));
        self.oscillating_table.push(tr(&pose.oscillating_table));
        self.spindle.push(tr(&pose.spindle));
        self.contact.push(v3(pose.contact_point));
        self.contact_wheel.push(v3(pose.contact_wheel));
        for (buffer, arrows) in self
            .arrows
            .iter_mut()
            .zip([&pose.arrows, &pose.contact_arrows])
        {
            buffer.0.extend(arrows.iter().map(|a| v3(a.vector)));
            buffer.1.extend(arrows.iter().map(|a| v3(a.origin)));
            buffer.2 = arrows.len();
        }
        self.contact_labels
            .extend(pose.contact_arrows.iter().map(|a| v3(a.label_at())));
    }

    fn turn(&mut self, t_s: f64, rotation: Quat) {
        self.turn_times_s.push(t_s);
        self.turns.push(rotation);
    }

    fn due(&self) -> bool {
        self.times_s.len() >= FRAME_BATCH
            || (self.watched && self.flushed.elapsed() >= plots::BATCH_WALL)
    }

    fn send(&mut self, rec: &RecordingStream, root: &str) -> Result<(), RecordingStreamError> {
        self.flushed = std::time::Instant::now();
        let path = |tail: &str| format!("{root}/{tail}");
        if !self.times_s.is_empty() {
            let times = std::mem::take(&mut self.times_s);
            let time =
                || rerun::TimeColumn::new_duration_secs(paths::TIMELINE, times.iter().copied());
            for (tail, poses) in [
                ("table", &mut self.table),
                ("table/osc", &mut self.oscillating_table),
                ("spindle", &mut self.spindle),
            ] {
                let poses = std::mem::take(poses);
                let columns = Transform3D::update_fields()
                    .with_many_translation(poses.iter().map(|p| p.0))
                    .with_many_quaternion(poses.iter().map(|p| rerun::Quaternion::from(p.1)))
                    .columns_of_unit_batches()?;
                rec.send_columns(path(tail), [time()], columns)?;
            }
            let contact = std::mem::take(&mut self.contact);
            let scale = (1.0 / CLOSE_UP_MAGNIFICATION) as f32;
            let columns = Transform3D::update_fields()
                .with_many_translation(contact.iter().copied())
                .with_many_scale(contact.iter().map(|_| rerun::Scale3D::uniform(scale)))
                .columns_of_unit_batches()?;
            rec.send_columns(path("contact"), [time()], columns)?;
            let wheel = std::mem::take(&mut self.contact_wheel);
            let columns = Transform3D::update_fields()
                .with_many_translation(wheel)
                .columns_of_unit_batches()?;
            rec.send_columns(path("contact/wheel"), [time()], columns)?;
            for (tail, buffer) in ["forces", "contact/forces"]
                .into_iter()
                .zip(&mut self.arrows)
            {
                let (vectors, origins) =
                    (std::mem::take(&mut buffer.0), std::mem::take(&mut buffer.1));
                let lengths = vec![buffer.2; times.len()];
                let columns = Arrows3D::update_fields()
                    .with_vectors(vectors)
                    .with_origins(origins)
                    .columns(lengths)?;
                rec.send_columns(path(tail), [time()], columns)?;
            }
            let labels = std::mem::take(&mut self.contact_labels);
            let per_frame = labels.len() / times.len();
            let columns = Points3D::update_fields()
                .with_positions(labels)
                .columns(vec![per_frame; times.len()])?;
            rec.send_columns(path(CONTACT_FORCE_LABELS), [time()], columns)?;
        }
        if !self.turn_times_s.is_empty() {
            let time = || {
                rerun::TimeColumn::new_duration_secs(
                    paths::TIMELINE,
                    self.turn_times_s.iter().copied(),
                )
            };
            for tail in ["spindle/rotor", "contact/wheel/rotor"] {
                let columns = Transform3D::update_fields()
                    .with_many_quaternion(self.turns.iter().map(|&q| rerun::Quaternion::from(q)))
                    .columns_of_unit_batches()?;
                rec.send_columns(path(tail), [time()], columns)?;
            }
            self.turn_times_s.clear();
            self.turns.clear();
        }
        Ok(())
    }
}
