//! The grinder with its process as a delay system for the solver: the engagement of
//! the wheel with the surface met (eqs. 13–15), the contact solve, the forces, and
//! the right-hand side `[q̇, M⁻¹(Q − (C+G)q̇ − Kq)]` with its delays, events and aux
//! values.

use std::cell::Cell;
use std::f64::consts::PI;

use super::filter::{SHORT_WINDOW_STEPS, contact_window_s, filtered, window_mean};
use super::passes::drive_load;
use super::structure::unit;
use super::{
    AUX_JUMP_TOLERANCE_M, ContactSolution, GrindingLaw, Guess, NQ, NY, PassClock, Phase, Profile,
    StagePhases, Structure, Vec8, aux, dof, wheel_delay_s, wheel_speed_rad_per_s,
    workpiece_delay_s,
};
use crate::scene::{ContactFilter, Mode, PassPattern, Scene, SurfaceIndex};
use crate::solver::{Delay, DelaySystem, Past, Reads};

/// A harmonic test force at the wheel's contact point, for frequency responses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TestForce {
    /// `wheel_x` or `wheel_z` direction.
    pub axis: Axis,
    pub amplitude_n: f64,
    /// 0 gives a constant force.
    pub frequency_hz: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Axis {
    X,
    Z,
}

/// Everything that acts at one instant; the model's outputs.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Forces {
    pub contact: ContactSolution,
    pub f_t_n: f64,
    /// Workpiece speed relative to the wheel's contact point (eq. 13's v_ft + v_w2).
    pub v_w_m_per_s: f64,
    /// The depth a rigid, unworn wheel would cut; contact holds while it is positive.
    pub free_depth_m: f64,
    /// How far inside the workpiece's nearer end the wheel is (reciprocating table).
    pub inside_m: f64,
    pub f_w1x_n: f64,
    pub f_w1z_n: f64,
    pub f_w2_n: f64,
    pub f_gx_n: f64,
    pub f_gz_n: f64,
    pub test_n: f64,
    /// ζ(t): the surface left at the contact (aux value).
    pub surface_m: f64,
    /// W(t): wheel radial wear at the contacting angle (aux value).
    pub wheel_wear_m: f64,
}

/// A sinusoidal height of the stock surface over time, `A·sin(2πf·t)` for t < 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Waviness {
    pub amplitude_m: f64,
    pub frequency_hz: f64,
}

/// The wheel's engagement with the surface before the contact solve.
#[derive(Debug, Clone, Copy)]
struct Engagement {
    v_w_m_per_s: f64,
    /// The workpiece's speed in the direction of cut of the pass (v_w, or −v_w on a
    /// reciprocating table's return stroke): eq. (13)'s speed, positive in contact.
    cut_speed_m_per_s: f64,
    /// How far inside the workpiece's nearer end the wheel is (negative past it;
    /// reciprocating table only).
    inside_m: f64,
    reach_m: f64,
    previous_wear_m: f64,
    free_depth_m: f64,
    /// With the contact filter, the time left before the current pass's start in the
    /// pass read, less the full window l_c/v0: where it turns negative the window is
    /// cut short there, a kink in the filtered surface (§9.1).
    window_spare_s: f64,
}

/// The inputs of the right-hand side besides the state: the forces and the drive's
/// motion, each acting through its column of [`Columns::loads`].
mod input {
    /// F_n, with F_t = μ·F_n beside it (eq. 13 and the force ratio).
    pub const F_N: usize = 0;
    /// The force on the wheel's periphery along x and along z (the unbalance of
    /// eq. 11, and a test force).
    pub const WHEEL_X: usize = 1;
    pub const WHEEL_Z: usize = 2;
    /// F_w2 (eq. 12).
    pub const EXCITER: usize = 3;
    /// The drive's speed (the guideway friction on the grinder table) and its
    /// acceleration (the tables' inertia in the deviation coordinates).
    pub const DRIVE_SPEED: usize = 4;
    pub const DRIVE_ACCELERATION: usize = 5;
    pub const COUNT: usize = 6;
}

/// The structure's right-hand side as columns of plain arrays,
/// `q̈ = Σ_k loads[k]·u_k − Σ_j stiffness[j]·y_j`: `stiffness = M⁻¹·[K | C + G]`, and
/// `loads[k] = M⁻¹·Q_k`, the generalised force of a unit input `u_k` ([`input`]).
///
/// PERF: with fixed-size columns both sums vectorise; the same products through
/// nalgebra and generalised-force vectors built per call took a fifth of a run.
#[derive(Debug, Clone)]
struct Columns {
    stiffness: [[f64; NQ]; NY],
    loads: [[f64; NQ]; input::COUNT],
}

impl Columns {
    fn new(
        s: &Structure,
        exciter_load: &Vec8,
        force_ratio: f64,
        friction_ns_per_m: f64,
        (m1, m2): (f64, f64),
    ) -> Self {
        let scaled = |load: &Vec8| -> [f64; NQ] { std::array::from_fn(|i| load[i] / s.m[i]) };
        let stiffness = std::array::from_fn(|j| {
            std::array::from_fn(|i| {
                let entry = if j < NQ {
                    s.k[(i, j)]
                } else {
                    s.c[(i, j - NQ)] + s.g[(i, j - NQ)]
                };
                entry / s.m[i]
            })
        });
        let mut loads = [[0.0; NQ]; input::COUNT];
        // The grinding forces push the wheel up (+z) and along +x (up-grinding), and
        // the workpiece the opposite way (eqs. 2–8).
        loads[input::F_N] =
            scaled(&((s.wheel_z - s.work_z) + (s.wheel_x - s.work_x) * force_ratio));
        loads[input::WHEEL_X] = scaled(&s.wheel_x);
        loads[input::WHEEL_Z] = scaled(&s.wheel_z);
        loads[input::EXCITER] = scaled(exciter_load);
        // The drive's loads, as [`drive_load`] writes them.
        loads[input::DRIVE_SPEED] = scaled(&unit(&[(dof::U1, -friction_ns_per_m)]));
        loads[input::DRIVE_ACCELERATION] = scaled(&unit(&[(dof::U1, -m1), (dof::U2, -m2)]));
        Self { stiffness, loads }
    }

    /// `dydt = [q̇, q̈]` for the inputs `u`.
    fn accelerate(&self, y: &[f64], u: &[f64; input::COUNT], dydt: &mut [f64]) {
        let mut acceleration = [0.0; NQ];
        for (column, &u_k) in self.loads.iter().zip(u) {
            for (a, &c) in acceleration.iter_mut().zip(column) {
                *a += c * u_k;
            }
        }
        for (column, &y_j) in self.stiffness.iter().zip(y) {
            for (a, &c) in acceleration.iter_mut().zip(column) {
                *a -= c * y_j;
            }
        }
        dydt[..NQ].copy_from_slice(&y[NQ..NY]);
        dydt[NQ..NY].copy_from_slice(&acceleration);
    }
}

/// The grinder with its process, ready for the solver.
#[derive(Debug, Clone)]
pub struct Model {
    structure: Structure,
    mode: Mode,
    /// `M⁻¹·[K | C + G]` and `M⁻¹` times the loads of [`input`], as columns.
    columns: Columns,
    /// The workpiece's surface less the wheel's periphery along x, `work_x − wheel_x`
    /// (its rate is eq. 13's v_w less the drive's), and the wheel's periphery less
    /// the workpiece's surface along z, `wheel_z − work_z` (the approach).
    relative_x: Vec8,
    approach_z: Vec8,
    /// The guideway friction force per unit of drive speed on the grinder table
    /// (N·s/m), and the masses the drive's acceleration loads (in the deviations
    /// `u = x − drive`, the tables feel −m·a).
    friction_ns_per_m: f64,
    drive_masses_kg: (f64, f64),
    /// d_s, for the run-in and run-out of the cut at the ends of a reciprocating
    /// table's workpiece (`None` for continuous passes, which have no ends).
    ends_diameter_m: Option<f64>,
    /// The generalised force of a unit exciter force F_w2 (with its reaction on the
    /// grinder table when the scene asks for it).
    exciter_load: Vec8,
    equilibrium: Vec8,
    law: GrindingLaw,
    in_contact: bool,
    workpiece_regeneration: bool,
    wheel_regeneration: bool,
    omega0_rad_per_s: f64,
    /// The passes (eq. 14's delay follows from them).
    passes: PassClock,
    /// τ_p of the current feed, for the history span.
    workpiece_delay_s: f64,
    /// τ_s (eq. 15).
    wheel_delay_s: f64,
    /// d_s, for the contact length of the filter; `None` without the filter.
    contact_filter_diameter_m: Option<f64>,
    /// Windows up to this long are averaged by quadrature of the surface, longer ones
    /// from its running integral (see [`window_mean`]).
    short_window_s: f64,
    /// Set depth of the current pass; the simulation changes it between passes.
    set_depth_m: f64,
    force_ratio: f64,
    /// A1 = m_d·r·ω0² (eq. 11).
    unbalance_n: f64,
    /// A2 of eq. (12); zero in conventional mode.
    exciter_n: f64,
    exciter_phase: Phase,
    wheel_phase: Phase,
    /// Both phases at the stages of the step being taken (wheel first).
    stage_phases: StagePhases,
    test_force: Option<TestForce>,
    /// A waviness of the stock surface before the first pass (the initial function
    /// of ζ); flat when `None`.
    stock_waviness: Option<Waviness>,
    /// Height ζ of the stock surface before the first pass (zero: the nominal level).
    stock_height_m: f64,
    /// The last contact solution, the starting guess of the next solve.
    warm: Cell<Guess>,
    /// Newton iterations of the contact solves so far (for `bench`).
    newton_iterations: Cell<u64>,
    /// The surface by position (`process.surface = "position"`), or `None` for the
    /// paper's ζ(t − τ_p).
    profile: Option<Profile>,
    /// The set depths of the passes before this one, summed: with the current set
    /// depth, the level the wheel is set to below the stock.
    cut_before_pass_m: f64,
}

impl Model {
    pub fn new(scene: &Scene, mode: Mode) -> Self {
        let structure = Structure::new(scene, mode);
        let w = &scene.wheel;
        let feed = scene.process.feed_m_per_min / 60.0;
        let omega0 = wheel_speed_rad_per_s(scene);
        let reciprocating = scene.process.passes == PassPattern::Reciprocating;
        let length_m = scene.process.workpiece_length_mm * 1e-3;
        let passes = PassClock::first(
            feed,
            length_m,
            scene
                .process
                .overrun_mm
                .filter(|_| reciprocating)
                .map(|o| o * 1e-3),
        );
        let friction_ns_per_m = scene.table.friction_ns_per_m;
        let drive_masses_kg = (scene.table.m1_kg, scene.oscillating_table.m2_kg);
        let equilibrium = structure.static_deflection(&drive_load(
            friction_ns_per_m,
            drive_masses_kg,
            &passes,
            0.0,
        ));
        // F_w2 pushes the oscillating table along its line of action (eq. 2) and,
        // with the reaction, the grinder table it is mounted on the other way (§9.2).
        let exciter_load = if scene.exciter.reaction_on_table {
            unit(&[(dof::U1, 1.0)]) - structure.exciter_x
        } else {
            -structure.exciter_x
        };
        let exciter_n = match mode {
            Mode::Conventional => 0.0,
            Mode::Vibratory => match (
                scene.exciter.force_amplitude_n,
                scene.exciter.displacement_amplitude_um,
            ) {
                (Some(force), _) => force,
                (None, Some(x_um)) => {
                    let h = structure.receptance(
                        scene.exciter.frequency_hz,
                        &exciter_load,
                        &structure.table_relative,
                    );
                    x_um * 1e-6 / h.norm()
                }
                (None, None) => 0.0,
            },
        };
        Self {
            columns: Columns::new(
                &structure,
                &exciter_load,
                scene.process.force_ratio,
                friction_ns_per_m,
                drive_masses_kg,
            ),
            relative_x: structure.work_x - structure.wheel_x,
            approach_z: structure.wheel_z - structure.work_z,
            friction_ns_per_m,
            drive_masses_kg,
            ends_diameter_m: reciprocating.then_some(scene.wheel.diameter_mm * 1e-3),
            exciter_load,
            equilibrium,
            law: GrindingLaw::new(scene),
            in_contact: scene.process.in_contact,
            workpiece_regeneration: scene.process.workpiece_regeneration,
            wheel_regeneration: scene.process.wheel_regeneration,
            omega0_rad_per_s: omega0,
            passes,
            workpiece_delay_s: workpiece_delay_s(scene),
            wheel_delay_s: wheel_delay_s(scene),
            contact_filter_diameter_m: (scene.contact.filter == ContactFilter::Uniform)
                .then_some(scene.wheel.diameter_mm * 1e-3),
            short_window_s: SHORT_WINDOW_STEPS * scene.solver.step_s,
            set_depth_m: scene.process.depth_of_cut_mm * 1e-3,
            force_ratio: scene.process.force_ratio,
            unbalance_n: w.mass_kg * w.eccentricity_um * 1e-6 * omega0 * omega0,
            exciter_n,
            exciter_phase: Phase::new(2.0 * PI * scene.exciter.frequency_hz),
            wheel_phase: Phase::new(omega0),
            stage_phases: StagePhases::default(),
            test_force: None,
            stock_waviness: None,
            stock_height_m: 0.0,
            warm: Cell::new(Guess::default()),
            newton_iterations: Cell::new(0),
            profile: (scene.process.surface == SurfaceIndex::Position
                && scene.process.in_contact
                && scene.process.workpiece_regeneration)
                .then(|| Profile::new(length_m, !reciprocating)),
            cut_before_pass_m: 0.0,
            structure,
            mode,
        }
    }

    /// The model of `scene` in `mode`, taking over at `t` from `self`: the past (the
    /// initial function), the pass clock, the set depth and the phases of the wheel and
    /// the exciter carry over, so that the state stays continuous.
    pub fn rebuilt(&self, scene: &Scene, mode: Mode, t: f64) -> Model {
        let mut m = Model::new(scene, mode);
        m.equilibrium = self.equilibrium;
        m.passes = self.passes;
        m.set_depth_m = self.set_depth_m;
        m.warm = self.warm.clone();
        m.newton_iterations = self.newton_iterations.clone();
        m.cut_before_pass_m = self.cut_before_pass_m;
        if m.profile.is_some() {
            m.profile.clone_from(&self.profile);
            // A clone holds only what is in use: room for the nodes remembered now,
            // so that the steps do not allocate.
            if let Some(p) = &mut m.profile {
                p.reserve_remembered();
            }
        }
        m.test_force = self.test_force;
        m.stock_waviness = self.stock_waviness;
        m.stock_height_m = self.stock_height_m;
        m.exciter_phase = self
            .exciter_phase
            .continued(t, 2.0 * PI * scene.exciter.frequency_hz);
        m.wheel_phase = self.wheel_phase.continued(t, m.omega0_rad_per_s);
        m
    }

    pub fn structure(&self) -> &Structure {
        &self.structure
    }
    pub fn mode(&self) -> Mode {
        self.mode
    }
    /// ω0 (eq. 11).
    pub fn omega0_rad_per_s(&self) -> f64 {
        self.omega0_rad_per_s
    }
    /// The ground length, the distance between passes over one point.
    pub fn workpiece_length_m(&self) -> f64 {
        self.passes.length_m
    }
    /// Where the passes are.
    pub fn passes(&self) -> PassClock {
        self.passes
    }
    /// τ_p of the current feed.
    pub fn workpiece_delay_s(&self) -> f64 {
        self.workpiece_delay_s
    }
    /// τ_s (eq. 15).
    pub fn wheel_delay_s(&self) -> f64 {
        self.wheel_delay_s
    }
    /// The generalised force of a unit exciter force F_w2.
    pub fn exciter_load(&self) -> &Vec8 {
        &self.exciter_load
    }

    /// The set depth of the current pass.
    pub fn set_depth_m(&self) -> f64 {
        self.set_depth_m
    }
    /// A1 = m_d·r·ω0² (eq. 11).
    pub fn unbalance_n(&self) -> f64 {
        self.unbalance_n
    }
    /// A2 of eq. (12); zero in conventional mode.
    pub fn exciter_n(&self) -> f64 {
        self.exciter_n
    }
    /// `A2·cos(2πft)`: the exciter force a quarter period ahead. With F_w2 it is the
    /// force's phasor, which the idle machine's steady response follows (the motion
    /// the exciter imposes, as the viewer draws it).
    pub fn exciter_quadrature_n(&self, t: f64) -> f64 {
        self.exciter_n * self.exciter_phase.at(t).cos()
    }
    pub fn test_force(&self) -> Option<TestForce> {
        self.test_force
    }
    /// The wheel's angle at `t` (rad), continuous across changes of its speed.
    pub fn wheel_angle_rad(&self, t: f64) -> f64 {
        self.wheel_phase.at(t)
    }

    /// Eq. (13) with the contact law and the wear of one contact.
    /// Newton iterations of the contact solves so far, over every model this one
    /// took over from.
    pub fn newton_iterations(&self) -> u64 {
        self.newton_iterations.get()
    }
    pub fn law(&self) -> &GrindingLaw {
        &self.law
    }
    /// μ = F_t / F_n.
    pub fn force_ratio(&self) -> f64 {
        self.force_ratio
    }
    /// Whether the surface met is the one left one pass back (eq. 14).
    pub fn workpiece_regeneration(&self) -> bool {
        self.in_contact && self.workpiece_regeneration
    }

    /// Runs `f` (an extra evaluation, such as a plausibility check's sample) and puts
    /// the contact solve's warm start back as it was, so that the run's own solves
    /// and their last bits do not depend on whether it was looked at.
    pub fn preserving_warm_start<T>(&self, f: impl FnOnce() -> T) -> T {
        let (warm, iterations) = (self.warm.get(), self.newton_iterations.get());
        let out = f();
        self.warm.set(warm);
        self.newton_iterations.set(iterations);
        out
    }

    /// A new set depth for the current pass (a depth change, or the first pass).
    pub fn change_set_depth(&mut self, depth_m: f64) {
        self.set_depth_m = depth_m;
    }

    /// The next pass starts at `t` with `feed` and cuts at `set_depth_m`.
    pub fn start_pass(&mut self, t: f64, feed_m_per_s: f64, set_depth_m: f64) {
        self.passes = self.passes.next(t, feed_m_per_s);
        self.cut_before_pass_m += self.set_depth_m;
        self.set_depth_m = set_depth_m;
    }

    /// The next piece of the drive's motion within the pass starts at `t` (a
    /// reciprocating table's reversal begins or ends).
    pub fn next_segment(&mut self, t: f64) {
        self.passes = self.passes.next_segment(t);
    }

    /// The surface profile, with `process.surface = "position"`.
    pub fn profile(&self) -> Option<&Profile> {
        self.profile.as_ref()
    }

    /// Where on the workpiece the wheel is at `(t, q)`: the drive's travel plus the
    /// workpiece's displacement relative to the wheel along the feed, whose rate is
    /// eq. (13)'s v_w.
    fn position_on_workpiece_m(&self, t: f64, q: &Vec8) -> f64 {
        self.passes.drive_position(t) + self.relative_x.dot(q)
    }

    /// The machine with neither unbalance nor exciter, driven by a harmonic test force
    /// at the contact point (the frequency response of Fig. 7).
    pub fn driven_by(mut self, test_force: TestForce) -> Model {
        self.unbalance_n = 0.0;
        self.exciter_n = 0.0;
        self.test_force = Some(test_force);
        self
    }

    /// The machine meeting a stock surface with a waviness instead of a flat one: the
    /// seed of the twin runs that measure the regenerative gain per pass.
    pub fn with_stock_waviness(mut self, waviness: Waviness) -> Model {
        self.stock_waviness = Some(waviness);
        self
    }

    /// Steady infeed at the set depth `set_depth_m` (docs/model.md §8.1): the depth a0
    /// each pass cuts when it removes the set depth less the wheel's wear over one
    /// pass (λ·F0 per revolution over τ_p/τ_s revolutions), and the force F0 there. A
    /// fixed point, converging at once since the wear per pass is a tiny fraction of
    /// the depth. The stability analysis linearises here, and `process.start =
    /// "steady_cut"` starts a run here.
    pub fn steady_infeed(&self, set_depth_m: f64) -> (f64, f64) {
        let v0 = self.passes.feed_m_per_s;
        let wear = self.law.wear_m_per_n();
        let per_pass = self.workpiece_delay_s() / self.wheel_delay_s();
        let mut a = set_depth_m;
        for _ in 0..50 {
            a = set_depth_m - wear * self.law.force(v0, a) * per_pass;
        }
        (a, self.law.force(v0, a))
    }

    /// The machine already cutting steadily with force `f_n` at the feed speed: it
    /// starts deflected under that force (and the friction), and the stock surface
    /// stands so high that the first pass cuts the depth that gives `f_n`. A run
    /// from here skips the entry into the cut, whose transient would otherwise
    /// regenerate through every pass (the twin runs start so).
    pub fn in_steady_cut(mut self, f_n: f64) -> Model {
        let s = &self.structure;
        let f_t = self.force_ratio * f_n;
        let load =
            self.drive_load(0.0) + (s.wheel_z - s.work_z) * f_n + (s.wheel_x - s.work_x) * f_t;
        self.equilibrium = s.static_deflection(&load);
        let approach = s.wheel_z.dot(&self.equilibrium) - s.work_z.dot(&self.equilibrium);
        let depth = self.law.depth_for_force(self.passes.feed_m_per_s, f_n);
        // free depth = a + δ + λF (the solve's equation), with W = 0 before the start.
        let free = depth + self.law.contact_deflection_m(f_n) + self.law.wear_m_per_n() * f_n;
        self.stock_height_m = free + approach - self.set_depth_m;
        self
    }

    /// The rest state the run starts from (and the initial function before t = 0):
    /// static equilibrium under the guideway friction, table moving at the feed.
    pub fn equilibrium(&self) -> &Vec8 {
        &self.equilibrium
    }

    /// What the wheel would cut at `(t, q, q̇)` before the contact yields: the
    /// workpiece speed, the reach of the wheel into the surface met (set depth plus
    /// the surface left one pass back, eq. 14), the wear of the wheel profile now in
    /// contact (one revolution back, eq. 15) and the free depth a rigid, unworn wheel
    /// would cut. Its sign decides contact.
    fn engagement(&self, t: f64, q: &Vec8, v: &Vec8, past: &Past<'_, Self>) -> Engagement {
        let v_w = self.passes.drive_velocity(t) + self.relative_x.dot(v);
        let approach = self.approach_z.dot(q);
        let length = self.passes.length_m;
        let previous_surface = if let Some(profile) = &self.profile {
            let xi = self.position_on_workpiece_m(t, q);
            // A reciprocating table's workpiece has ends; the wheel past them reads
            // the surface at the end it passed.
            let xi = match self.ends_diameter_m {
                Some(_) => xi.clamp(0.0, length),
                None => xi,
            };
            // The stock less what the passes so far cut here, against the level the
            // wheel is set to in this pass: the same meaning as ζ one pass back.
            self.cut_before_pass_m - profile.cut_at(xi)
        } else if self.in_contact && self.workpiece_regeneration {
            past.aux(self.passes.previous_time(t), aux::SURFACE)
        } else {
            0.0
        };
        let previous_wear = if self.in_contact && self.wheel_regeneration {
            past.aux(t - self.wheel_delay_s, aux::WHEEL_WEAR)
        } else {
            0.0
        };
        let reach = self.set_depth_m + previous_surface;
        let (reach, window_spare_s) = match self.contact_filter_diameter_m {
            Some(d_s) if self.filters_window() => {
                // The geometric contact length of the rigid wheel's interference,
                // l_c = √(a·d_s), the mean of the surface met over it (§9.1).
                let free = reach - previous_wear - approach;
                let start = self.passes.previous_time(t);
                // The arc beyond the workpiece's end meets no surface: the window stops
                // where the previous pass ended (the current pass's start), instead of
                // reaching into the surface this pass has just cut.
                let full_s = contact_window_s(free, d_s, self.passes.feed_m_per_s);
                let room_s = (self.passes.start_s - start).max(0.0);
                let window_s = full_s.min(room_s);
                let mean = if window_s > self.short_window_s {
                    window_mean(window_s, |x| past.aux(start + x, aux::SURFACE_INTEGRAL))
                } else {
                    filtered(window_s, previous_surface, |x| {
                        past.aux(start + x, aux::SURFACE)
                    })
                };
                (self.set_depth_m + mean, room_s - full_s)
            }
            _ => (reach, 0.0),
        };
        let mut e = Engagement {
            v_w_m_per_s: v_w,
            cut_speed_m_per_s: v_w,
            inside_m: 0.0,
            reach_m: reach,
            previous_wear_m: previous_wear,
            free_depth_m: reach - previous_wear - approach,
            window_spare_s,
        };
        if let Some(d_s) = self.ends_diameter_m {
            e.cut_speed_m_per_s = self.passes.direction() * v_w;
            // With the profile this is computed a second time: carrying it from there
            // cost the scenes that have neither 0.4 % of their instructions.
            let xi = self.position_on_workpiece_m(t, q);
            e.inside_m = xi.min(length - xi);
            if e.inside_m < 0.0 {
                // Past an end the cut runs out over the geometric contact length
                // l_c = √(a·d_s) of the depth a at the end: the free depth falls
                // linearly to zero there (§9.5).
                let run_out = -e.inside_m * (e.free_depth_m.max(0.0) / d_s).sqrt();
                e.reach_m -= run_out;
                e.free_depth_m -= run_out;
            }
        }
        e
    }

    /// The engagement at `(t, y)` and its contact solution (eqs. 6, 13–15): all that a
    /// right-hand side needs besides the periodic forces.
    fn cut(&self, t: f64, y: &[f64], past: &Past<'_, Self>) -> (Engagement, ContactSolution) {
        let q = Vec8::from_column_slice(&y[..NQ]);
        let v = Vec8::from_column_slice(&y[NQ..]);
        let e = self.engagement(t, &q, &v, past);
        if !self.in_contact {
            return (e, ContactSolution::default());
        }
        let (contact, warm) = self
            .law
            .solve(e.free_depth_m, e.cut_speed_m_per_s, self.warm.get());
        self.warm.set(warm);
        self.newton_iterations
            .set(self.newton_iterations.get() + u64::from(contact.newton_iterations));
        (e, contact)
    }

    /// The aux values ζ and W ([`aux`]) of a cut: the surface left (the reach less
    /// the depth cut) and the wheel's wear now in contact.
    fn aux_values(&self, e: &Engagement, contact: &ContactSolution) -> (f64, f64) {
        if self.in_contact {
            (
                e.reach_m - contact.depth_m,
                e.previous_wear_m + contact.wear_m,
            )
        } else {
            (0.0, 0.0)
        }
    }

    /// Whether the surface met is the contact filter's mean over a window (§9.1).
    fn filters_window(&self) -> bool {
        self.contact_filter_diameter_m.is_some() && self.in_contact && self.workpiece_regeneration
    }

    /// The event functions of [`DelaySystem::events`] in the order of
    /// [`DelaySystem::event_dim`]: the free depth, the speed of cut, then the distance
    /// inside the workpiece's ends and the filter window's spare time where they apply.
    fn write_events(&self, e: &Engagement, out: &mut [f64]) {
        let mut values = [e.free_depth_m, e.cut_speed_m_per_s, 0.0, 0.0];
        let mut n = 2;
        if self.ends_diameter_m.is_some() {
            values[n] = e.inside_m;
            n += 1;
        }
        if self.filters_window() {
            values[n] = e.window_spare_s;
        }
        for (o, v) in out.iter_mut().zip(values) {
            *o = v;
        }
    }

    /// The unbalance F_w1x, F_w1z (eq. 11, the z component shifted by π/2), the
    /// exciter force F_w2 (eq. 12) and the test force at `t`.
    fn periodic_forces(&self, t: f64) -> (f64, f64, f64, f64) {
        let (unbalance_sin, unbalance_cos) = self.stage_phases.sin_cos(0, &self.wheel_phase, t);
        let test_n = self.test_force.map_or(0.0, |f| {
            f.amplitude_n
                * if f.frequency_hz == 0.0 {
                    1.0
                } else {
                    (2.0 * PI * f.frequency_hz * t).sin()
                }
        });
        (
            self.unbalance_n * unbalance_sin,
            self.unbalance_n * unbalance_cos,
            self.exciter_n * self.stage_phases.sin_cos(1, &self.exciter_phase, t).0,
            test_n,
        )
    }

    /// Evaluates every force at `(t, y)`, solving the contact point.
    pub fn evaluate(&self, t: f64, y: &[f64], past: &Past<'_, Self>) -> Forces {
        let s = &self.structure;
        let v = Vec8::from_column_slice(&y[NQ..]);
        let (e, contact) = self.cut(t, y, past);
        let (surface_m, wheel_wear_m) = self.aux_values(&e, &contact);
        let (f_w1x_n, f_w1z_n, f_w2_n, test_n) = self.periodic_forces(t);
        Forces {
            contact,
            f_t_n: self.force_ratio * contact.f_n_n,
            v_w_m_per_s: e.v_w_m_per_s,
            free_depth_m: e.free_depth_m,
            inside_m: e.inside_m,
            f_w1x_n,
            f_w1z_n,
            f_w2_n,
            f_gx_n: s.gyro_x.0 * s.gyro_x.1.dot(&v),
            f_gz_n: s.gyro_z.0 * s.gyro_z.1.dot(&v),
            test_n,
            surface_m,
            wheel_wear_m,
        }
    }

    /// The drive's generalised forces at `t` ([`drive_load`]).
    fn drive_load(&self, t: f64) -> Vec8 {
        drive_load(
            self.friction_ns_per_m,
            self.drive_masses_kg,
            &self.passes,
            t,
        )
    }

    /// `dydt = [q̇, M⁻¹(Q − (C+G)q̇ − Kq)]` at `t` for the normal force `f_n`.
    fn accelerate(&self, t: f64, y: &[f64], f_n: f64, dydt: &mut [f64]) {
        let (f_w1x, f_w1z, f_w2, test) = self.periodic_forces(t);
        let (test_x, test_z) = match self.test_force.map(|t| t.axis) {
            Some(Axis::X) => (test, 0.0),
            Some(Axis::Z) => (0.0, test),
            None => (0.0, 0.0),
        };
        let mut u = [0.0; input::COUNT];
        u[input::F_N] = f_n;
        u[input::WHEEL_X] = f_w1x + test_x;
        u[input::WHEEL_Z] = f_w1z + test_z;
        u[input::EXCITER] = f_w2;
        u[input::DRIVE_SPEED] = self.passes.drive_velocity(t);
        u[input::DRIVE_ACCELERATION] = self.passes.drive_acceleration();
        self.columns.accelerate(y, &u, dydt);
    }

    /// Position of the contact point (x3, z3) relative to its nominal place, from the
    /// state and the forces (eqs. 3, 6).
    pub fn contact_point(&self, q: &Vec8, f: &Forces) -> (f64, f64) {
        let s = &self.structure;
        (
            s.wheel_x.dot(q) + self.law.tangential_deflection(f.f_t_n),
            s.wheel_z.dot(q) + f.contact.deflection_m,
        )
    }
}

impl DelaySystem for Model {
    fn dim(&self) -> usize {
        NY
    }

    /// τ_p reads the surface ζ (eq. 14), τ_s the wheel profile W (eq. 15).
    fn delays(&self) -> Vec<Delay> {
        let mut d = Vec::new();
        // With the surface by position the delay is not read, but its breaking points
        // are kept: the kinks the last pass left (its entry into the cut, contact
        // events) come back within |Δx_rel|/v0 of them, nanoseconds here, so that the
        // steps still meet them (§9.4). A reciprocating table meets the last pass
        // after a time that changes along the workpiece: no constant delay (§9.5).
        if self.in_contact && self.workpiece_regeneration && self.ends_diameter_m.is_none() {
            d.push(Delay {
                tau_s: self.workpiece_delay_s,
                reads: Reads::Aux(aux::SURFACE),
            });
        }
        if self.in_contact && self.wheel_regeneration {
            d.push(Delay {
                tau_s: self.wheel_delay_s,
                reads: Reads::Aux(aux::WHEEL_WEAR),
            });
        }
        d
    }

    /// A jump in ζ or W of Δ, not stepped onto, errs by about h·(k·Δ/m)/ω in the
    /// displacement (k ≈ 1e7 N/m of process and contact, m ≈ 10 kg, ω ≈ 1e3 rad/s):
    /// about 1e-16 m for Δ = 1e-15 m at h = 1e-4 s, far under the solver's error.
    fn aux_jump_tolerance(&self, _j: usize) -> f64 {
        AUX_JUMP_TOLERANCE_M
    }

    /// Contact holds while the free depth and the workpiece speed in the direction
    /// of cut are positive (eq. 13); where either changes sign the force has a kink.
    /// A reciprocating table's workpiece has ends, where the run-out of the cut
    /// begins (another kink).
    /// With the contact filter the window's shortening at the workpiece's end is one
    /// more kink.
    fn event_dim(&self) -> usize {
        if self.in_contact {
            2 + usize::from(self.ends_diameter_m.is_some()) + usize::from(self.filters_window())
        } else {
            0
        }
    }

    /// The contact law's a^ε is weakly singular where contact begins and, at a
    /// reciprocating table's ends, where the run-out begins; the filter's window only
    /// kinks the surface met while the depth stays positive.
    fn event_is_singular(&self, i: usize) -> bool {
        !(self.filters_window() && i + 1 == self.event_dim())
    }

    fn events(&self, t: f64, y: &[f64], past: &Past<'_, Self>, out: &mut [f64]) {
        let q = Vec8::from_column_slice(&y[..NQ]);
        let v = Vec8::from_column_slice(&y[NQ..]);
        let e = self.engagement(t, &q, &v, past);
        self.write_events(&e, out);
    }

    fn reads_delayed_state(&self) -> bool {
        false
    }

    /// The surface profile is cut where the wheel stands at the step's end, to the
    /// level its surface value gives (ζ = reach − a, so the level is the cut set in
    /// this pass less ζ).
    fn accepted(&mut self, t: f64, y: &[f64], aux: &[f64]) {
        if self.profile.is_none() {
            return;
        }
        let q = Vec8::from_column_slice(&y[..NQ]);
        let xi = self.position_on_workpiece_m(t, &q);
        let level = self.cut_before_pass_m + self.set_depth_m - aux[aux::SURFACE];
        if let Some(profile) = &mut self.profile {
            profile.cut(xi, level);
        }
    }

    fn aux_dim(&self) -> usize {
        if self.contact_filter_diameter_m.is_some() {
            3
        } else {
            2
        }
    }

    fn aux_integrals(&self) -> Vec<(usize, usize)> {
        if self.contact_filter_diameter_m.is_some() {
            vec![(aux::SURFACE, aux::SURFACE_INTEGRAL)]
        } else {
            Vec::new()
        }
    }

    fn step_begins(&mut self, t: f64, h: f64, nodes: &[f64]) {
        self.stage_phases
            .step_begins([&self.wheel_phase, &self.exciter_phase], t, h, nodes);
    }

    /// `q̈ = M⁻¹(Q − (C+G)q̇ − Kq)`.
    fn rhs(&self, t: f64, y: &[f64], past: &Past<'_, Self>, dydt: &mut [f64]) {
        let (_, contact) = self.cut(t, y, past);
        self.accelerate(t, y, contact.f_n_n, dydt);
    }

    fn aux(&self, t: f64, y: &[f64], past: &Past<'_, Self>, out: &mut [f64]) {
        let (e, contact) = self.cut(t, y, past);
        (out[aux::SURFACE], out[aux::WHEEL_WEAR]) = self.aux_values(&e, &contact);
    }

    fn rhs_and_aux(
        &self,
        t: f64,
        y: &[f64],
        past: &Past<'_, Self>,
        dydt: &mut [f64],
        out: &mut [f64],
        events: &mut [f64],
    ) {
        let (e, contact) = self.cut(t, y, past);
        self.accelerate(t, y, contact.f_n_n, dydt);
        (out[aux::SURFACE], out[aux::WHEEL_WEAR]) = self.aux_values(&e, &contact);
        self.write_events(&e, events);
    }

    /// The machine at rest in equilibrium before the wheel meets the workpiece.
    fn initial_state(&self, _t: f64, i: usize) -> f64 {
        if i < NQ { self.equilibrium[i] } else { 0.0 }
    }

    /// Before the first pass the surface is flat at its nominal height (or has the
    /// stock waviness of a twin run) and the wheel is true: ζ = 0, W = 0.
    fn initial_aux(&self, t: f64, j: usize) -> f64 {
        match j {
            aux::SURFACE => {
                self.stock_height_m
                    + self.stock_waviness.map_or(0.0, |w| {
                        w.amplitude_m * (2.0 * PI * w.frequency_hz * t).sin()
                    })
            }
            // ∫₀ᵗ of the surface above.
            aux::SURFACE_INTEGRAL => {
                self.stock_height_m * t
                    + self.stock_waviness.map_or(0.0, |w| {
                        let omega = 2.0 * PI * w.frequency_hz;
                        w.amplitude_m * (1.0 - (omega * t).cos()) / omega
                    })
            }
            _ => 0.0,
        }
    }
}
