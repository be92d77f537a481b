//! The linear structure `M q̈ + (C + G) q̇ + K q = Q` of the ten coordinates, derived
//! from energies (eqs. 1–10, 19–22 as docs/model.md §2 derives them), and what the
//! stability analysis reads off it: natural frequencies and receptances.

use std::f64::consts::PI;

use nalgebra::{Complex, SMatrix, SVector};

use super::{Mat8, NQ, Vec8, dof, wheel_speed_rad_per_s};
use crate::scene::{GyroscopicForm, MAX_STRUCTURE_MODES, Mode, Scene, Side};

/// An undamped mode of the structure: its frequency, the coordinates ([`dof`])
/// that carry its kinetic energy, with their shares, largest first, its damping
/// ratio and its stiffness at the contact.
#[derive(Debug, Clone, PartialEq)]
pub struct NaturalMode {
    pub frequency_hz: f64,
    pub shares: Vec<(usize, f64)>,
    /// ζ = φᵀCφ/(2ω) of the mass-normalised shape φ: exact where the damping is
    /// proportional, and where it is not, the diagonal of the modal damping matrix
    /// (the coupling it leaves out is small for modes well apart).
    pub damping_ratio: f64,
    /// The modal stiffness seen between wheel and workpiece along x and z, ω²/d² with
    /// d the relative displacement there of φ: the mode's part of the static
    /// relative receptance is 1/k (infinite where the mode does not move the
    /// contact in that direction).
    pub contact_stiffness_n_per_m: [f64; 2],
}

/// What each coordinate ([`dof`]) is, in words.
pub const COORDINATE_WORDS: [&str; NQ] = [
    "grinder table along the feed",
    "oscillating table along the feed",
    "oscillating table vertically",
    "oscillating table tilting (α2y)",
    "spindle along x",
    "spindle vertically",
    "spindle tilting, the wheel along x (α4z)",
    "spindle tilting, the wheel vertically (α4x)",
];

/// The coordinates a machine given by its modes gives to them, in the order of
/// `[[structure_modes]]`: those the lumped spindle and the oscillating table's
/// support and tilt use (docs/model.md §2a).
pub const MODAL_SLOTS: [usize; MAX_STRUCTURE_MODES] =
    [dof::Z2, dof::A2Y, dof::X4, dof::Z4, dof::A4Z, dof::A4X];

/// What one coordinate of a [`Structure`] is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Slot {
    /// The lumped coordinate [`COORDINATE_WORDS`] names.
    Lumped,
    /// The modal coordinate of `structure_modes[i]`: the displacement of its side's
    /// contact point along its unit shape (m).
    Mode(usize),
    /// Not used by a machine with fewer than [`MAX_STRUCTURE_MODES`] modes: unloaded,
    /// uncoupled and held at zero (its unit mass on a unit spring, critically damped,
    /// puts its poles at s = −1, off every band the analysis looks at).
    Unused,
}

/// The linear structure `M q̈ + (C + G) q̇ + K q = Q`.
#[derive(Debug, Clone)]
pub struct Structure {
    /// What each coordinate is.
    pub slots: [Slot; NQ],
    /// The lumped coordinates that draw a displacement `q`: `view·q`. The identity
    /// for the lumped machine; a machine given by its modes moves the wheel head
    /// (x4, z4) and the oscillating table (x2, z2) by its modes' displacements.
    pub view: Mat8,
    pub m: Vec8,
    pub k: Mat8,
    pub c: Mat8,
    /// Gyroscopic matrix, skew-symmetric (zero for a non-rotating wheel).
    pub g: Mat8,
    /// The gyroscopic forces shown at the wheel, `F_gx = c·(v·q̇)` for `gyro_x = (c, v)`
    /// and likewise `F_gz` (for the rigid rotor its moments over l4).
    pub gyro_x: (f64, Vec8),
    pub gyro_z: (f64, Vec8),
    /// Displacement of the wheel periphery at the contact along x, `x4 + l4·α4z`;
    /// also the generalised-force vector of a force there.
    pub wheel_x: Vec8,
    /// Same along z, `z4 + l4·α4x`.
    pub wheel_z: Vec8,
    /// Workpiece surface at the contact along x, `u2 − l2·α2y`.
    pub work_x: Vec8,
    /// Workpiece surface at the contact along z, `z2 + l1·α2y`.
    pub work_z: Vec8,
    /// Line of action of the exciter, `u2 + l2·α2y`.
    pub exciter_x: Vec8,
    /// Oscillating table relative to the grinder table, `u2 − u1`.
    pub table_relative: Vec8,
}

/// Adds a spring (or damper) of `stiffness` along `a` to `mat`: `a·aᵀ·stiffness`.
fn spring(mat: &mut Mat8, a: &Vec8, stiffness: f64) {
    *mat += a * a.transpose() * stiffness;
}

/// The masses, springs and dampers along the feed that every machine has: the table
/// drive (m1 on k1, c1 and the guideway friction) and the oscillating table on its
/// feed support (m2 on k2, c2 blocked, or k2*, c2* released in vibratory mode).
fn feed_drive(scene: &Scene, mode: Mode) -> (Vec8, Mat8, Mat8) {
    use dof::*;
    let (t, o) = (&scene.table, &scene.oscillating_table);
    let (k2, c2) = match mode {
        Mode::Conventional => (o.k2_blocked_n_per_m, o.c2_blocked_ns_per_m),
        Mode::Vibratory => (o.k2_unblocked_n_per_m, o.c2_unblocked_ns_per_m),
    };
    let mut m = Vec8::zeros();
    m[U1] = t.m1_kg;
    m[U2] = o.m2_kg;
    let (mut k, mut c) = (Mat8::zeros(), Mat8::zeros());
    spring(&mut k, &unit(&[(U1, 1.0)]), t.k1_n_per_m);
    spring(
        &mut c,
        &unit(&[(U1, 1.0)]),
        t.c1_ns_per_m + t.friction_ns_per_m,
    );
    spring(&mut k, &unit(&[(U2, 1.0), (U1, -1.0)]), k2);
    spring(&mut c, &unit(&[(U2, 1.0), (U1, -1.0)]), c2);
    (m, k, c)
}

pub(super) fn unit(entries: &[(usize, f64)]) -> Vec8 {
    let mut v = Vec8::zeros();
    for &(i, a) in entries {
        v[i] = a;
    }
    v
}

impl Structure {
    /// Assembles M, C, K, G from the kinetic energy, the potential energy, Rayleigh's
    /// dissipation function and the gyroscopic moments (eqs. 1–10, 19–22 as derived in
    /// `docs/model.md`).
    pub fn new(scene: &Scene, mode: Mode) -> Self {
        use dof::*;
        if !scene.structure_modes.is_empty() {
            return Self::from_modes(scene, mode);
        }
        let (o, s, w) = (&scene.oscillating_table, &scene.spindle, &scene.wheel);
        let (l1, l2, l3, l4) = (o.l1_m, o.l2_m, s.l3_m, s.l4_m);

        // V = ½k1·u1² + ½k2·(u2−u1)² + ½k6·z2² + ½k6·l1²·α2y²
        //   + ½k4·(x4 + l3·α4z)² + ½k5·(x4 − l3·α4z)²  (and the same in z).
        // D has the same form with the dampers, plus ½c_d·u̇1² from the guideways.
        let (mut m, mut k, mut c) = feed_drive(scene, mode);
        m[Z2] = o.m2_kg;
        m[A2Y] = o.b2y_kg_m2;
        m[X4] = s.mz_kg;
        m[Z4] = s.mz_kg;
        m[A4Z] = s.bz_kg_m2;
        m[A4X] = s.bz_kg_m2;
        spring(&mut k, &unit(&[(Z2, 1.0)]), o.k6_n_per_m);
        spring(&mut c, &unit(&[(Z2, 1.0)]), o.c6_ns_per_m);
        spring(&mut k, &unit(&[(A2Y, l1)]), o.k6_n_per_m);
        spring(&mut c, &unit(&[(A2Y, l1)]), o.c6_ns_per_m);
        for (dx, da, k4, k5, c4, c5) in [
            (
                X4,
                A4Z,
                s.k4x_n_per_m,
                s.k5x_n_per_m,
                s.c4x_ns_per_m,
                s.c5x_ns_per_m,
            ),
            (
                Z4,
                A4X,
                s.k4z_n_per_m,
                s.k5z_n_per_m,
                s.c4z_ns_per_m,
                s.c5z_ns_per_m,
            ),
        ] {
            let bearing4 = unit(&[(dx, 1.0), (da, l3)]);
            let bearing5 = unit(&[(dx, 1.0), (da, -l3)]);
            spring(&mut k, &bearing4, k4);
            spring(&mut k, &bearing5, k5);
            spring(&mut c, &bearing4, c4);
            spring(&mut c, &bearing5, c5);
        }

        let wheel_x = unit(&[(X4, 1.0), (A4Z, l4)]);
        let wheel_z = unit(&[(Z4, 1.0), (A4X, l4)]);
        // Eqs. (21, 22): F_gx = g·ż_w, F_gz = −g·ẋ_w at the wheel, g = J·ω0/l4². Written
        // as Q = −G·q̇ with G skew-symmetric, they do no work.
        let omega0 = wheel_speed_rad_per_s(scene);
        let g_coeff = if s.gyroscopic {
            w.polar_inertia_kg_m2 * omega0 / (l4 * l4)
        } else {
            0.0
        };
        let paper = (wheel_z * wheel_x.transpose() - wheel_x * wheel_z.transpose()) * g_coeff;
        // The paper's G couples the wheel-centre translations too (g and g·l4 terms);
        // a rigid rotor's gyroscopic moments J·ω0 couple the tilt rates alone: the
        // tilt block of the same matrix, g·l4² = J·ω0 (§9.3).
        let (g, gyro_x, gyro_z) = match s.gyroscopic_form {
            GyroscopicForm::Paper => (paper, (g_coeff, wheel_z), (-g_coeff, wheel_x)),
            GyroscopicForm::RigidRotor => (
                Mat8::from_fn(|i, j| {
                    if [A4X, A4Z].contains(&i) && [A4X, A4Z].contains(&j) {
                        paper[(i, j)]
                    } else {
                        0.0
                    }
                }),
                (g_coeff * l4, unit(&[(A4X, 1.0)])),
                (-g_coeff * l4, unit(&[(A4Z, 1.0)])),
            ),
        };

        Self {
            slots: [Slot::Lumped; NQ],
            view: Mat8::identity(),
            m,
            k,
            c,
            g,
            gyro_x,
            gyro_z,
            wheel_x,
            wheel_z,
            work_x: unit(&[(U2, 1.0), (A2Y, -l2)]),
            work_z: unit(&[(Z2, 1.0), (A2Y, l1)]),
            exciter_x: unit(&[(U2, 1.0), (A2Y, l2)]),
            table_relative: unit(&[(U2, 1.0), (U1, -1.0)]),
        }
    }

    /// The structure of a machine given by its modes (docs/model.md §2a): the table
    /// drive (u1) and the oscillating table along the feed (u2) as in the lumped
    /// machine, and each of `[[structure_modes]]` an oscillator `m·η̈ + c·η̇ + k·η`
    /// whose coordinate η moves its side's contact point along its unit shape. The
    /// exciter and the table drive act on u2 and u1 alone; the measured modes carry
    /// the gyroscopic effect of the running wheel already, so G = 0.
    fn from_modes(scene: &Scene, mode: Mode) -> Self {
        use dof::*;
        let (mut m, mut k, mut c) = feed_drive(scene, mode);
        let mut slots = [Slot::Lumped; NQ];
        let mut view = Mat8::zeros();
        view[(U1, U1)] = 1.0;
        view[(U2, U2)] = 1.0;
        let (mut wheel_x, mut wheel_z) = (Vec8::zeros(), Vec8::zeros());
        let (mut work_x, mut work_z) = (unit(&[(U2, 1.0)]), Vec8::zeros());
        for (j, &i) in MODAL_SLOTS.iter().enumerate() {
            let Some(sm) = scene.structure_modes.get(j) else {
                slots[i] = Slot::Unused;
                (m[i], k[(i, i)], c[(i, i)]) = (1.0, 1.0, 2.0);
                continue;
            };
            slots[i] = Slot::Mode(j);
            let (stiffness, mass) = sm.stiffness_and_mass();
            m[i] = mass;
            k[(i, i)] = stiffness;
            c[(i, i)] = 2.0 * sm.damping_ratio * (stiffness * mass).sqrt();
            let [ux, uz] = sm.unit_shape();
            let (x, z, (draw_x, draw_z)) = match sm.side {
                Side::Wheel => (&mut wheel_x, &mut wheel_z, (X4, Z4)),
                Side::Workpiece => (&mut work_x, &mut work_z, (U2, Z2)),
            };
            (x[i], z[i]) = (ux, uz);
            view[(draw_x, i)] = ux;
            view[(draw_z, i)] = uz;
        }
        Self {
            slots,
            view,
            m,
            k,
            c,
            g: Mat8::zeros(),
            gyro_x: (0.0, Vec8::zeros()),
            gyro_z: (0.0, Vec8::zeros()),
            wheel_x,
            wheel_z,
            work_x,
            work_z,
            exciter_x: unit(&[(U2, 1.0)]),
            table_relative: unit(&[(U2, 1.0), (U1, -1.0)]),
        }
    }

    /// What coordinate `i` is, in words.
    pub fn coordinate_words(&self, i: usize) -> String {
        match self.slots[i] {
            Slot::Lumped => COORDINATE_WORDS[i].to_string(),
            Slot::Mode(j) => format!("structure_modes[{j}]"),
            Slot::Unused => "unused".to_string(),
        }
    }

    /// The mass-normalised eigenpairs of the undamped, non-rotating structure,
    /// ascending, without the unused coordinates' (eigenvalue, vector).
    fn eigenpairs(&self) -> Vec<(f64, Vec8)> {
        let eigen = self.mass_normalised_stiffness().symmetric_eigen();
        let mut pairs: Vec<(f64, Vec8)> = (0..NQ)
            .map(|k| {
                (
                    eigen.eigenvalues[k],
                    eigen.eigenvectors.column(k).into_owned(),
                )
            })
            .filter(|(_, v)| {
                let unused: f64 = (0..NQ)
                    .filter(|&i| self.slots[i] == Slot::Unused)
                    .map(|i| v[i] * v[i])
                    .sum();
                unused < 0.5
            })
            .collect();
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
        pairs
    }

    fn mass_normalised_stiffness(&self) -> Mat8 {
        let m_isqrt = self.m.map(|m| 1.0 / m.sqrt());
        Mat8::from_fn(|i, j| m_isqrt[i] * self.k[(i, j)] * m_isqrt[j])
    }

    /// Undamped natural frequencies of the non-rotating structure, ascending (Hz). A
    /// negative or undefined eigenvalue gives NaN, which `check` refuses.
    pub fn natural_frequencies_hz(&self) -> Vec<f64> {
        self.eigenpairs()
            .iter()
            .map(|&(l, _)| {
                if l >= 0.0 {
                    l.sqrt() / (2.0 * PI)
                } else {
                    f64::NAN
                }
            })
            .collect()
    }

    /// The undamped modes of the non-rotating structure, ascending: each frequency
    /// with the coordinates that carry its kinetic energy (m_i·φ_i², shares of 1,
    /// largest first, those above 5 %).
    pub fn modes(&self) -> Vec<NaturalMode> {
        self.eigenpairs()
            .into_iter()
            .map(|(l, v)| {
                // The mass-normalised eigenvector's squares are the energy shares.
                let total: f64 = v.iter().map(|x| x * x).sum();
                let mut shares: Vec<(usize, f64)> = v
                    .iter()
                    .enumerate()
                    .map(|(i, x)| (i, x * x / total))
                    .filter(|(_, s)| *s > 0.05)
                    .collect();
                shares.sort_by(|a, b| b.1.total_cmp(&a.1));
                // The shape in the coordinates, φ = M^(−1/2)·v, with φᵀMφ = 1.
                let phi = Vec8::from_fn(|i, _| v[i] / self.m[i].sqrt());
                let omega = l.max(0.0).sqrt();
                let modal_c = phi.dot(&(self.c * phi));
                let relative = [
                    (self.wheel_x - self.work_x).dot(&phi),
                    (self.wheel_z - self.work_z).dot(&phi),
                ];
                NaturalMode {
                    frequency_hz: if l >= 0.0 {
                        omega / (2.0 * PI)
                    } else {
                        f64::NAN
                    },
                    shares,
                    damping_ratio: modal_c / (2.0 * omega),
                    contact_stiffness_n_per_m: relative.map(|d| l / (d * d)),
                }
            })
            .collect()
    }

    /// The mode that dominates the wheel's compliance against the workpiece normal
    /// to the surface, the paper's "main natural frequency mode direction" n (Fig.
    /// 5; docs/model.md §11): of the undamped modes, with the relative displacement
    /// at the contact `d = ((w_x − c_x)·φ, (w_z − c_z)·φ)`, φ mass-normalised, the
    /// one of the largest static compliance in depth, `d_z²/ω²`: the mode the
    /// regenerative loop runs through. Its frequency (Hz) and `d / |d|` (x, z), with
    /// z ≥ 0.
    pub fn main_contact_mode(&self) -> (f64, [f64; 2]) {
        let rel_x = self.wheel_x - self.work_x;
        let rel_z = self.wheel_z - self.work_z;
        let mut best = (0.0, f64::NAN, [0.0, 1.0]);
        for (l, v) in self.eigenpairs() {
            if l <= 0.0 {
                continue;
            }
            let phi = v.component_div(&self.m.map(f64::sqrt));
            let (dx, dz) = (rel_x.dot(&phi), rel_z.dot(&phi));
            let compliance = dz * dz / l;
            if compliance > best.0 {
                let norm = dx.hypot(dz);
                let sign = if dz < 0.0 { -1.0 } else { 1.0 };
                best = (
                    compliance,
                    l.sqrt() / (2.0 * PI),
                    [sign * dx / norm, sign * dz / norm],
                );
            }
        }
        (best.1, best.2)
    }

    /// The scene section whose coordinate moves most in the `i`-th mode (ascending
    /// frequency), the place to look when that mode is wrong.
    pub(super) fn weakest_section(&self, i: usize) -> &'static str {
        use dof::*;
        let pairs = self.eigenpairs();
        let coordinate = pairs
            .get(i)
            .or(pairs.first())
            .map_or(U1, |(_, v)| v.iamax());
        match (self.slots[coordinate], coordinate) {
            (Slot::Mode(_) | Slot::Unused, _) => "structure_modes",
            (Slot::Lumped, U1) => "table",
            (Slot::Lumped, U2 | Z2 | A2Y) => "oscillating_table",
            (Slot::Lumped, _) => "spindle",
        }
    }

    /// Complex receptance `output·(K − ω²M + iω(C+G))⁻¹·input` at `f_hz` (m/N).
    pub fn receptance(&self, f_hz: f64, input: &Vec8, output: &Vec8) -> Complex<f64> {
        self.transfer(Complex::new(0.0, 2.0 * PI * f_hz), input, output)
    }

    /// The transfer function `output·(s²M + s(C+G) + K)⁻¹·input` at a complex `s`
    /// (1/s): the receptance off the imaginary axis, where characteristic roots lie.
    pub fn transfer(&self, s: Complex<f64>, input: &Vec8, output: &Vec8) -> Complex<f64> {
        let x = self.response(s, input);
        if x.iter().any(|v| !v.is_finite()) {
            return Complex::new(f64::INFINITY, 0.0);
        }
        output.iter().zip(x.iter()).map(|(&o, &xi)| xi * o).sum()
    }

    /// The displacement `(s²M + s(C+G) + K)⁻¹·input` at a complex `s` (infinite
    /// where the matrix is singular, on an undamped mode).
    pub fn response(&self, s: Complex<f64>, input: &Vec8) -> SVector<Complex<f64>, NQ> {
        self.response_and_determinant(s, input).0
    }

    /// [`Structure::response`] and the determinant of `s²M + s(C+G) + K`, whose zeros
    /// are the structure's poles (the argument count of the stability analysis
    /// needs it).
    pub fn response_and_determinant(
        &self,
        s: Complex<f64>,
        input: &Vec8,
    ) -> (SVector<Complex<f64>, NQ>, Complex<f64>) {
        // Written so that on the imaginary axis (s.re = 0) every entry is rounded
        // exactly as K − m·ω·ω + iω(C+G).
        let (sr, w) = (s.re, s.im);
        let dynamic = SMatrix::<Complex<f64>, NQ, NQ>::from_fn(|i, j| {
            let cg = self.c[(i, j)] + self.g[(i, j)];
            let (mass_re, mass_im) = if i == j {
                let m = self.m[i];
                (m * w * w - m * sr * sr, 2.0 * m * sr * w)
            } else {
                (0.0, 0.0)
            };
            Complex::new(self.k[(i, j)] - mass_re + sr * cg, w * cg + mass_im)
        });
        let lu = dynamic.lu();
        let x = lu
            .solve(&input.map(|v| Complex::new(v, 0.0)))
            .unwrap_or_else(|| SVector::from_element(Complex::new(f64::INFINITY, 0.0)));
        (x, lu.determinant())
    }

    /// Static deflection `K⁻¹·Q`.
    pub fn static_deflection(&self, load: &Vec8) -> Vec8 {
        self.k.lu().solve(load).unwrap_or_else(Vec8::zeros)
    }

    /// Mechanical energy `½q̇ᵀMq̇ + ½qᵀKq` of deviations `q`, `q̇`.
    pub fn energy(&self, q: &Vec8, v: &Vec8) -> f64 {
        0.5 * v.component_mul(&self.m).dot(v) + 0.5 * q.dot(&(self.k * q))
    }
}
