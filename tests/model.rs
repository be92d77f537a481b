//! Physics invariants of the grinder model: symmetry, energy, static deflection,
//! frequency response, determinism and bounded memory.

// Tests may unwrap: a failure is the test failing.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{samples, scene};
use vibrogrind::analysis::frf;
use vibrogrind::model::{Axis, Model, NQ, Structure, TestForce, Vec8, dof};
use vibrogrind::scene::{Method, Mode};
use vibrogrind::sim::{self, Simulation};
use vibrogrind::solver::{Dopri5, MAX_PENDING, StepControl};

#[test]
fn mass_stiffness_and_damping_are_symmetric_and_the_gyroscopic_matrix_is_skew() {
    let s = Structure::new(&scene("paper-conventional.toml"), Mode::Vibratory);
    assert!((s.k - s.k.transpose()).norm() == 0.0);
    assert!((s.c - s.c.transpose()).norm() == 0.0);
    assert!((s.g + s.g.transpose()).norm() == 0.0);
    assert!(
        s.g.norm() > 0.0,
        "the rotating wheel must have a gyroscopic term"
    );
    assert!(s.k.cholesky().is_some(), "K must be positive definite");
}

/// Undamped, unforced machine with the wheel spinning at 300 rad/s and the gyroscopic
/// term on: with the spindle set vibrating, T + V stays constant, since G is skew.
#[test]
fn undamped_spindle_with_gyroscopic_forces_conserves_energy() {
    let mut sc = scene("paper-conventional.toml");
    sc.process.in_contact = false;
    sc.wheel.eccentricity_um = 0.0;
    sc.table.friction_ns_per_m = 0.0;
    let (s, o, t) = (&mut sc.spindle, &mut sc.oscillating_table, &mut sc.table);
    for c in [
        &mut s.c4x_ns_per_m,
        &mut s.c5x_ns_per_m,
        &mut s.c4z_ns_per_m,
        &mut s.c5z_ns_per_m,
        &mut o.c2_blocked_ns_per_m,
        &mut o.c6_ns_per_m,
        &mut t.c1_ns_per_m,
    ] {
        *c = 0.0;
    }
    sc.validate().unwrap();
    for form in [
        vibrogrind::scene::GyroscopicForm::Paper,
        vibrogrind::scene::GyroscopicForm::RigidRotor,
    ] {
        sc.spindle.gyroscopic_form = form;
        assert!(energy_drift(&sc) < 1e-9, "{form:?}: relative energy drift");
    }
}

/// The largest relative drift of T + V over 1 s of the undamped, spinning spindle.
fn energy_drift(sc: &vibrogrind::scene::Scene) -> f64 {
    let model = Model::new(sc, Mode::Conventional);
    let structure = model.structure().clone();
    assert!(structure.g.norm() > 0.0);
    let mut solver = Dopri5::new(model, 0.0, StepControl::Fixed { h_s: 5e-6 }).unwrap();
    // Set the spindle vibrating in x, z and both tilts (m/s, rad/s).
    let mut y = solver.y().to_vec();
    for (i, v) in [
        (dof::X4, 1e-3),
        (dof::Z4, -2e-3),
        (dof::A4Z, 5e-3),
        (dof::A4X, 1e-2),
    ] {
        y[NQ + i] = v;
    }
    solver.set_state(&y).unwrap();
    let energy = |y: &[f64]| {
        structure.energy(
            &Vec8::from_column_slice(&y[..NQ]),
            &Vec8::from_column_slice(&y[NQ..]),
        )
    };
    let e0 = energy(solver.y());
    let mut drift: f64 = 0.0;
    while solver.t() < 1.0 {
        solver.step(1.0).unwrap();
        drift = drift.max((energy(solver.y()) - e0).abs() / e0);
    }
    drift
}

/// A constant 100 N at the contact point, pushing the idle wheel up: the run settles
/// on K⁻¹·Q, the static deflection of the whole machine.
#[test]
fn constant_force_gives_the_static_deflection_k_inverse_f() {
    let mut sc = scene("idle-spindle.toml");
    sc.solver.method = Method::Adaptive;
    sc.solver.rtol = 1e-10;
    sc.solver.atol = 1e-15;
    let model = Model::new(&sc, Mode::Conventional).driven_by(TestForce {
        axis: Axis::Z,
        amplitude_n: 100.0,
        frequency_hz: 0.0,
    });
    let s = model.structure().clone();
    let mut load = Vec8::zeros();
    load[dof::U1] = -sc.table.friction_ns_per_m * sc.process.feed_m_per_min / 60.0;
    let expected = s.static_deflection(&(load + s.wheel_z * 100.0));
    let mut solver = Dopri5::new(model, 0.0, sim::step_control(&sc)).unwrap();
    while solver.t() < 2.0 {
        solver.step(2.0).unwrap();
    }
    let q = Vec8::from_column_slice(&solver.y()[..NQ]);
    let err = (q - expected).norm() / expected.norm();
    assert!(err < 1e-6, "relative error {err:e}: {q} vs {expected}");
    // The wheel rises by F times the static compliance at the contact.
    let rise = s.wheel_z.dot(&q);
    assert!(
        rise > 0.0
            && (rise - 100.0 * s.receptance(0.0, &s.wheel_z, &s.wheel_z).re).abs() < 1e-6 * rise
    );
}

#[test]
fn sweep_and_modal_frequency_responses_peak_within_half_a_hertz() {
    let sc = scene("idle-spindle.toml");
    let freqs = frf::frequency_grid(100.0, 250.0, 1.0).unwrap();
    for axis in [Axis::X, Axis::Z] {
        let r = frf::frequency_response(&sc, axis, &freqs, 2, None).unwrap();
        assert!(
            (r.peak_sweep_hz - r.peak_modal_hz).abs() < 0.5,
            "{axis:?}: sweep {} Hz, modal {} Hz",
            r.peak_sweep_hz,
            r.peak_modal_hz
        );
        for p in &r.points {
            let rel = (p.amp_sweep_m_per_n - p.amp_modal_m_per_n).abs() / p.amp_modal_m_per_n;
            // The sweep is the full model in the time domain, read at equal times of
            // whole periods from the dense output; the receptance is exact.
            assert!(rel < 5e-6, "{axis:?} at {} Hz: {rel:e}", p.freq_hz);
        }
    }
}

#[test]
fn frequency_response_refuses_a_machine_in_contact() {
    let sc = scene("paper-conventional.toml");
    assert_eq!(
        frf::frequency_response(&sc, Axis::Z, &[100.0], 1, None),
        Err(frf::FrfError::NotIdle)
    );
}

#[test]
fn the_same_scene_gives_bit_identical_samples() {
    let sc = scene("paper-vibratory.toml");
    let (a, b) = (samples(&sc, Mode::Vibratory), samples(&sc, Mode::Vibratory));
    assert_eq!(a.len(), b.len());
    assert!(a.len() > 10_000);
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(format!("{x:?}"), format!("{y:?}"));
    }
}

/// Once the history spans the largest delay, it holds one delay's worth of samples
/// plus, for each breaking point in that span, the extra step end and the second
/// one-sided value: at most `MAX_PENDING` of them, so memory is bounded whatever the
/// run length (it would grow by 3 values per step if trimming failed).
#[test]
fn history_memory_does_not_grow_once_it_spans_the_largest_delay() {
    let mut sc = scene("paper-conventional.toml");
    sc.t_end_s = 2.0;
    let mut sim = Simulation::new(&sc, Mode::Conventional).unwrap();
    let window_steps = vibrogrind::model::workpiece_delay_s(&sc) / sc.solver.step_s;
    let bound = 3.0 * (window_steps + 2.0 * MAX_PENDING as f64 + 16.0);
    let mut at = Vec::new();
    let mut last_t = 0.0;
    while !sim.done() {
        sim.advance().unwrap();
        if sim.t() != last_t
            && [0.5, 1.0, 1.5, 2.0]
                .iter()
                .any(|&t| (sim.t() - t).abs() < 1e-12)
        {
            at.push(sim.history_len());
        }
        last_t = sim.t();
    }
    assert_eq!(at.len(), 4, "{at:?}");
    assert!(
        at.iter().all(|&n| (n as f64) < bound),
        "history {at:?} exceeds {bound}"
    );
    assert!(at[3] as f64 <= 1.1 * at[0] as f64, "history grew: {at:?}");
}

#[test]
fn vibratory_mode_moves_the_workpiece_by_the_requested_amplitude() {
    // Idle machine, vibratory mode: the oscillating table moves 9 µm relative to the
    // grinder table once the start-up transient has died away.
    let mut sc = scene("paper-vibratory.toml");
    sc.process.in_contact = false;
    sc.t_end_s = 1.0;
    let s = samples(&sc, Mode::Vibratory);
    let late: Vec<f64> = s
        .iter()
        .filter(|s| s.t_s > 0.8)
        .map(|s| s.q[dof::U2] - s.q[dof::U1])
        .collect();
    let (lo, hi) = late
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
    let amplitude_um = 0.5 * (hi - lo) * 1e6;
    assert!(
        (amplitude_um - 9.0).abs() < 0.05,
        "amplitude {amplitude_um} µm"
    );
}

#[test]
fn set_depth_is_cut_only_in_the_grinding_passes_and_spark_out_removes_the_rest() {
    let sc = scene("paper-conventional.toml");
    let m = sim::run(&sc, Mode::Conventional, usize::MAX, |_| {}).unwrap();
    assert!((m.passes[0].set_depth_um - 5.0).abs() < 1e-9);
    assert!(m.passes[1..].iter().all(|p| p.set_depth_um == 0.0));
    // The machine deflects, so the first pass removes less than set; spark-out passes
    // keep removing what was left, each less than the one before.
    assert!(m.passes[0].actual_depth_um < 5.0);
    for w in m.passes[..6].windows(2) {
        assert!(w[1].actual_depth_um < w[0].actual_depth_um && w[1].actual_depth_um > 0.0);
    }
    assert!(m.actual_depth_um < m.set_depth_um);
    let g = m.g_ratio.unwrap();
    assert!(g.is_finite() && g > 0.0);
}

/// The wheel's drawn angle follows its speed through a live change: continuous, and
/// turning at the new ω0 = 2·v_s/d_s after the event (the viewer used to draw the
/// mark at the scene's first speed throughout).
#[test]
fn the_wheel_angle_is_continuous_and_follows_a_change_of_speed() {
    let sc = scene("lesson-wheel-speed.toml");
    let event = &sc.events[0];
    let new_speed = event
        .wheel_speed_m_per_s
        .expect("the lesson changes the wheel speed");
    let omega_after = 2.0 * new_speed / (sc.wheel.diameter_mm * 1e-3);
    let omega_before = vibrogrind::model::wheel_speed_rad_per_s(&sc);
    let s = samples(&sc, sc.mode);
    for w in s.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        let dt = b.t_s - a.t_s;
        let omega = if a.t_s >= event.t_s + 1e-3 {
            omega_after
        } else {
            omega_before.max(omega_after)
        };
        let turned = b.wheel_angle_rad - a.wheel_angle_rad;
        assert!(
            turned >= 0.0 && turned <= omega * dt * (1.0 + 1e-9) + 1e-12,
            "{} s: {turned}",
            a.t_s
        );
        if a.t_s > event.t_s + 1e-3 && dt > 0.0 {
            assert!((turned / dt - omega_after).abs() < 1e-6 * omega_after);
        }
    }
}

/// The exciter's reaction (docs/model.md §9.2): with it F_w2 is an internal force of
/// the two tables, so it does not change their momentum m1·u̇1 + m2·u̇2; without it
/// (the paper's eq. 1) the exciter pushes against nothing, −1 N per newton. In a run
/// the grinder table then moves with the exciter, while the oscillating table's
/// stroke against it stays the requested 9 µm (A2 is calibrated with the reaction).
#[test]
fn the_exciter_reaction_conserves_the_tables_momentum() {
    let base = scene("paper-vibratory.toml");
    assert!(!base.exciter.reaction_on_table);
    let mut table_um = Vec::new();
    for (reaction, momentum_rate) in [(false, -1.0), (true, 0.0)] {
        let mut sc = base.clone();
        sc.exciter.reaction_on_table = reaction;
        let model = Model::new(&sc, Mode::Vibratory);
        let l = model.exciter_load();
        assert_eq!(
            l[dof::U1] + l[dof::U2],
            momentum_rate,
            "reaction {reaction}"
        );
        sc.process.in_contact = false;
        let s = samples(&sc, Mode::Vibratory);
        let late = |f: &dyn Fn(&vibrogrind::sim::Sample) -> f64| {
            let v: Vec<f64> = s.iter().filter(|s| s.t_s > 0.8).map(f).collect();
            let (lo, hi) = v
                .iter()
                .fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
            0.5 * (hi - lo) * 1e6
        };
        let stroke = late(&|s| s.q[dof::U2] - s.q[dof::U1]);
        assert!(
            (stroke - 9.0).abs() < 0.05,
            "reaction {reaction}: stroke {stroke} µm"
        );
        // The grinder table's own motion about its feed (a straight line in time).
        let pts: Vec<(f64, f64)> = s
            .iter()
            .filter(|s| s.t_s > 0.8)
            .map(|s| (s.t_s, s.q[dof::U1]))
            .collect();
        let n = pts.len() as f64;
        let (mt, mu) = (
            pts.iter().map(|p| p.0).sum::<f64>() / n,
            pts.iter().map(|p| p.1).sum::<f64>() / n,
        );
        let slope = pts.iter().map(|p| (p.0 - mt) * (p.1 - mu)).sum::<f64>()
            / pts.iter().map(|p| (p.0 - mt).powi(2)).sum::<f64>();
        let (lo, hi) = pts
            .iter()
            .map(|p| p.1 - mu - slope * (p.0 - mt))
            .fold((f64::MAX, f64::MIN), |(a, b), x| (a.min(x), b.max(x)));
        table_um.push(0.5 * (hi - lo) * 1e6);
    }
    assert!(
        table_um[1] > 1.5 * table_um[0],
        "the grinder table's amplitude: {} µm without the reaction, {} µm with it",
        table_um[0],
        table_um[1]
    );
}

/// The rigid-rotor gyroscopic form (docs/model.md §9.3): G acts on the tilt rates
/// alone and is skew, so the undamped idle spindle keeps its energy; and it splits the
/// two tilt modes with speed as a rigid rotor on its bearings does,
/// (k_x − I_x·ω²)(k_z − I_z·ω²) = (J·Ω·ω)² (Genta, Dynamics of Rotating Systems,
/// Springer 2005, ch. 4): the forward whirl rises with the speed Ω, the backward one
/// falls. The paper's form also couples the translations.
#[test]
fn the_rigid_rotor_form_splits_the_tilt_modes_as_a_rigid_rotor() {
    use vibrogrind::scene::GyroscopicForm;
    let mut sc = scene("paper-conventional.toml");
    assert_eq!(sc.spindle.gyroscopic_form, GyroscopicForm::Paper);
    sc.spindle.gyroscopic_form = GyroscopicForm::RigidRotor;
    sc.process.in_contact = false;
    let tilt_frequencies = |sc: &vibrogrind::scene::Scene| -> (Vec<f64>, [f64; 2]) {
        let model = Model::new(sc, Mode::Conventional);
        let s = model.structure();
        // Only the tilt block of G is non-zero.
        for i in 0..NQ {
            for j in 0..NQ {
                let tilt = [dof::A4X, dof::A4Z];
                if !(tilt.contains(&i) && tilt.contains(&j)) {
                    assert_eq!(s.g[(i, j)], 0.0, "G[{i}][{j}]");
                }
            }
        }
        // The undamped state matrix [0 I; −M⁻¹K −M⁻¹G] and its frequencies.
        let a = nalgebra::SMatrix::<f64, 16, 16>::from_fn(|i, j| match (i < NQ, j < NQ) {
            (true, true) => 0.0,
            (true, false) => f64::from(u8::from(j - NQ == i)),
            (false, true) => -s.k[(i - NQ, j)] / s.m[i - NQ],
            (false, false) => -s.g[(i - NQ, j - NQ)] / s.m[i - NQ],
        });
        let mut f: Vec<f64> = a
            .complex_eigenvalues()
            .iter()
            .filter(|l| l.im > 0.0)
            .map(|l| l.im / (2.0 * std::f64::consts::PI))
            .collect();
        f.sort_by(f64::total_cmp);
        // The textbook pair from the tilt block alone.
        let (x, z) = (dof::A4X, dof::A4Z);
        let (ix, iz, kx, kz, g) = (s.m[x], s.m[z], s.k[(x, x)], s.k[(z, z)], s.g[(x, z)]);
        let (qa, qb, qc) = (ix * iz, -(kx * iz + kz * ix + g * g), kx * kz);
        let disc = (qb * qb - 4.0 * qa * qc).sqrt();
        let w2 = [(-qb - disc) / (2.0 * qa), (-qb + disc) / (2.0 * qa)];
        (f, w2.map(|w| w.sqrt() / (2.0 * std::f64::consts::PI)))
    };
    let mut undamped = sc.clone();
    let (sp, t, o) = (
        &mut undamped.spindle,
        &mut undamped.table,
        &mut undamped.oscillating_table,
    );
    for c in [
        &mut sp.c4x_ns_per_m,
        &mut sp.c5x_ns_per_m,
        &mut sp.c4z_ns_per_m,
        &mut sp.c5z_ns_per_m,
        &mut t.c1_ns_per_m,
        &mut o.c2_blocked_ns_per_m,
        &mut o.c6_ns_per_m,
    ] {
        *c = 0.0;
    }
    let mut split = Vec::new();
    for speed in [30.0, 60.0] {
        let mut s = undamped.clone();
        s.wheel.speed_m_per_s = speed;
        let (all, [backward, forward]) = tilt_frequencies(&s);
        for f in [backward, forward] {
            let nearest = all
                .iter()
                .map(|a| (a - f).abs())
                .fold(f64::INFINITY, f64::min);
            assert!(
                nearest < 1e-6 * f,
                "{speed} m/s: no mode at {f} Hz in {all:?}"
            );
        }
        split.push((backward, forward));
    }
    assert!(
        split[1].1 > split[0].1 && split[1].0 < split[0].0,
        "{split:?}"
    );
}

/// Each mode's stiffness at the contact (`check`) adds up to the structure's static
/// relative compliance: Σ 1/k_z over the modes is r_zᵀ K⁻¹ r_z, r_z = wheel_z −
/// work_z, to rounding (the modal expansion of K⁻¹), and the same along x.
#[test]
fn the_modes_contact_stiffnesses_add_up_to_the_static_compliance() {
    for mode in [Mode::Conventional, Mode::Vibratory] {
        let s = Structure::new(&scene("paper-conventional.toml"), mode);
        let modes = s.modes();
        for (axis, r) in [(0, s.wheel_x - s.work_x), (1, s.wheel_z - s.work_z)] {
            let exact = r.dot(&(s.k.try_inverse().unwrap() * r));
            let modal: f64 = modes
                .iter()
                .map(|m| 1.0 / m.contact_stiffness_n_per_m[axis])
                .sum();
            assert!(
                (modal / exact - 1.0).abs() < 1e-9,
                "{mode:?}, axis {axis}: Σ 1/k = {modal:e}, rᵀK⁻¹r = {exact:e}"
            );
        }
    }
}

/// With proportional damping C = αM + βK every mode's damping ratio is
/// (α/ω + βω)/2, which `modes` gives exactly.
#[test]
fn a_modes_damping_ratio_is_exact_for_proportional_damping() {
    let mut s = Structure::new(&scene("paper-conventional.toml"), Mode::Conventional);
    let (alpha, beta) = (20.0, 4e-5);
    s.c = vibrogrind::model::Mat8::from_diagonal(&s.m) * alpha + s.k * beta;
    for m in s.modes() {
        let w = 2.0 * std::f64::consts::PI * m.frequency_hz;
        let wanted = 0.5 * (alpha / w + beta * w);
        assert!(
            (m.damping_ratio / wanted - 1.0).abs() < 1e-9,
            "{} Hz: ζ = {}, wanted {wanted}",
            m.frequency_hz,
            m.damping_ratio
        );
    }
}

/// `frf --relative`: at a frequency far below the modes the relative receptance is
/// the static compliance rᵀK⁻¹r, in phase; its magnitude and phase are those of its
/// real and imaginary parts; and in z it peaks at the spindle's tilt mode (154.9 Hz,
/// the largest static compliance of `check`'s modes), lagging by about 90° there.
#[test]
fn the_relative_receptance_starts_at_the_static_compliance_and_peaks_at_the_tilt_mode() {
    let sc = scene("paper-conventional.toml");
    let s = Structure::new(&sc, Mode::Conventional);
    let freqs: Vec<f64> = (1..=5000).map(|i| f64::from(i) * 0.1).collect();
    let points = frf::relative_receptance(&sc, Mode::Conventional, &freqs);
    let low = frf::relative_receptance(&sc, Mode::Conventional, &[0.01])[0];
    for (h, r) in [
        (low.xx, s.wheel_x - s.work_x),
        (low.zz, s.wheel_z - s.work_z),
    ] {
        let exact = r.dot(&(s.k.try_inverse().unwrap() * r));
        assert!(
            (h.re_m_per_n / exact - 1.0).abs() < 1e-6,
            "{h:?} against {exact:e}"
        );
        assert!(h.phase_deg.abs() < 0.01, "{h:?}");
    }
    for p in &points {
        for h in [p.xx, p.zz, p.xz, p.zx] {
            assert!((h.re_m_per_n.hypot(h.im_m_per_n) / h.magnitude_m_per_n - 1.0).abs() < 1e-12);
            let phase = h.im_m_per_n.atan2(h.re_m_per_n).to_degrees();
            assert!((phase - h.phase_deg).abs() < 1e-9);
        }
    }
    let top = points
        .iter()
        .max_by(|a, b| a.zz.magnitude_m_per_n.total_cmp(&b.zz.magnitude_m_per_n))
        .unwrap();
    assert!((top.freq_hz - 154.9).abs() < 2.0, "{top:?}");
    assert!((top.zz.phase_deg + 90.0).abs() < 20.0, "{top:?}");
}
