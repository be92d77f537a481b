//! The Dormand–Prince solver on textbook problems with known solutions.

// Tests may unwrap: a failure is the test failing.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use vibrogrind::solver::{Delay, DelaySystem, Dopri5, Past, Reads, StepControl};

/// y'' = −y as a first-order system; y = cos t.
struct Oscillator;

impl DelaySystem for Oscillator {
    fn dim(&self) -> usize {
        2
    }
    fn delays(&self) -> Vec<Delay> {
        Vec::new()
    }
    fn rhs(&self, _t: f64, y: &[f64], _past: &Past<'_, Self>, dydt: &mut [f64]) {
        dydt[0] = y[1];
        dydt[1] = -y[0];
    }
    fn initial_state(&self, _t: f64, i: usize) -> f64 {
        [1.0, 0.0][i]
    }
}

/// Global error at t = 10 and the largest dense-output error at step midpoints,
/// for the oscillator with fixed step `h`.
fn oscillator_errors(h: f64) -> (f64, f64) {
    let mut s = Dopri5::new(Oscillator, 0.0, StepControl::Fixed { h_s: h }).unwrap();
    let mut dense_err: f64 = 0.0;
    while s.t() < 10.0 - 1e-12 {
        s.step(10.0).unwrap();
        let mid = s.t() - 0.5 * h;
        dense_err = dense_err.max((s.state_at(mid, 0) - mid.cos()).abs());
    }
    ((s.y()[0] - 10f64.cos()).abs(), dense_err)
}

#[test]
fn global_error_falls_by_two_to_the_fifth_when_the_step_halves() {
    let (e1, d1) = oscillator_errors(0.1);
    let (e2, d2) = oscillator_errors(0.05);
    let order = (e1 / e2).log2();
    assert!(
        (4.6..5.4).contains(&order),
        "observed order {order} ({e1:e} → {e2:e})"
    );
    // The continuous extension is of order 4: its own error falls at least 2^4-fold;
    // between steps it adds to the global error of order 5.
    let dense_order = (d1 / d2).log2();
    assert!(
        dense_order > 3.8,
        "dense-output order {dense_order} ({d1:e} → {d2:e})"
    );
}

/// y'(t) = −y(t − 1), y = 1 for t ≤ 0 (Bellen & Zennaro 2003, §2.1, the method of
/// steps): on [n−1, n], y(t) = Σ_{k=0}^{n} (−1)^k (t − k + 1)^k / k!.
struct UnitDelay;

fn unit_delay_exact(t: f64) -> f64 {
    if t <= 0.0 {
        return 1.0;
    }
    let n = t.floor() as i32 + 1;
    let mut fact = 1.0;
    let mut sum = 0.0;
    for k in 0..=n {
        if k > 0 {
            fact *= f64::from(k);
        }
        let base = t - f64::from(k) + 1.0;
        if base > 0.0 {
            sum += (-1f64).powi(k) * base.powi(k) / fact;
        }
    }
    sum
}

impl DelaySystem for UnitDelay {
    fn dim(&self) -> usize {
        1
    }
    fn delays(&self) -> Vec<Delay> {
        vec![Delay {
            tau_s: 1.0,
            reads: Reads::State,
        }]
    }
    fn rhs(&self, t: f64, _y: &[f64], past: &Past<'_, Self>, dydt: &mut [f64]) {
        dydt[0] = -past.state(t - 1.0, 0);
    }
    fn initial_state(&self, _t: f64, _i: usize) -> f64 {
        1.0
    }
}

/// The largest error against `exact` at step ends and at step midpoints (dense
/// output), integrating to `t_end`.
fn max_error<S: DelaySystem>(
    sys: S,
    control: StepControl,
    t_end: f64,
    exact: impl Fn(f64) -> f64,
) -> (f64, f64) {
    let mut s = Dopri5::new(sys, 0.0, control).unwrap();
    let (mut err, mut longest): (f64, f64) = (0.0, 0.0);
    while s.t() < t_end {
        let t0 = s.t();
        s.step(t_end).unwrap();
        longest = longest.max(s.t() - t0);
        err = err.max((s.y()[0] - exact(s.t())).abs());
        let mid = 0.5 * (t0 + s.t());
        err = err.max((s.state_at(mid, 0) - exact(mid)).abs());
    }
    (err, longest)
}

#[test]
fn unit_delay_matches_the_method_of_steps_over_five_delays_with_fixed_steps() {
    let (err, _) = max_error(
        UnitDelay,
        StepControl::Fixed { h_s: 0.1 },
        5.0,
        unit_delay_exact,
    );
    assert!(err < 1e-9, "error {err:e}");
}

#[test]
fn unit_delay_matches_the_method_of_steps_over_five_delays_with_adaptive_steps() {
    let control = StepControl::Adaptive {
        rtol: 1e-10,
        atol: 1e-12,
        h_max_s: 0.5,
    };
    let (err, _) = max_error(UnitDelay, control, 5.0, unit_delay_exact);
    assert!(err < 1e-9, "error {err:e}");
}

/// y' = a·y(t) + b·y(t − τ) with y = e^{λt} for all t, λ = a + b·e^{−λτ}: a smooth
/// solution with no breaking points, so a step much longer than the delay is accurate.
struct ExpDelay {
    a: f64,
    b: f64,
    tau: f64,
    lambda: f64,
}

impl ExpDelay {
    fn new() -> Self {
        let (lambda, b, tau): (f64, f64, f64) = (-1.0, 0.5, 0.01);
        Self {
            a: lambda - b * (-lambda * tau).exp(),
            b,
            tau,
            lambda,
        }
    }
}

impl DelaySystem for ExpDelay {
    fn dim(&self) -> usize {
        1
    }
    fn delays(&self) -> Vec<Delay> {
        vec![Delay {
            tau_s: self.tau,
            reads: Reads::State,
        }]
    }
    fn rhs(&self, t: f64, y: &[f64], past: &Past<'_, Self>, dydt: &mut [f64]) {
        dydt[0] = self.a * y[0] + self.b * past.state(t - self.tau, 0);
    }
    fn initial_state(&self, t: f64, _i: usize) -> f64 {
        (self.lambda * t).exp()
    }
}

#[test]
fn steps_longer_than_the_delay_are_iterated_to_the_solution_fixed() {
    let lambda = ExpDelay::new().lambda;
    let (err, longest) = max_error(
        ExpDelay::new(),
        StepControl::Fixed { h_s: 0.025 },
        3.0,
        |t| (lambda * t).exp(),
    );
    assert!(longest > 2.0 * ExpDelay::new().tau);
    assert!(err < 1e-9, "error {err:e}");
}

#[test]
fn steps_longer_than_the_delay_are_iterated_to_the_solution_adaptive() {
    let lambda = ExpDelay::new().lambda;
    let control = StepControl::Adaptive {
        rtol: 1e-11,
        atol: 1e-13,
        h_max_s: 0.1,
    };
    let (err, longest) = max_error(ExpDelay::new(), control, 3.0, |t| (lambda * t).exp());
    assert!(longest > ExpDelay::new().tau, "longest step {longest}");
    assert!(err < 1e-9, "error {err:e}");
}

/// y'(t) = −z(t − 1) with the aux value z = y + c, y = 1 and z = 0 before t = 0,
/// and c changed from `c1` to `c2` at t = 0.5 (as a pass start changes the set
/// depth). The delayed quantity jumps at t = 0 (from the initial function's 0 to
/// 1 + c1) and at t = 0.5; its images bring kinks at 1, 1.5, 2, … . A solver that read
/// the initial function at t = 0 one delay later, or interpolated across a jump,
/// errs by O(h) there.
struct JumpingAux {
    c: f64,
}

const C1: f64 = 0.5;
const C2: f64 = -0.25;

impl DelaySystem for JumpingAux {
    fn dim(&self) -> usize {
        1
    }
    fn delays(&self) -> Vec<Delay> {
        vec![Delay {
            tau_s: 1.0,
            reads: Reads::Aux(0),
        }]
    }
    fn reads_delayed_state(&self) -> bool {
        false
    }
    fn aux_dim(&self) -> usize {
        1
    }
    fn rhs(&self, t: f64, _y: &[f64], past: &Past<'_, Self>, dydt: &mut [f64]) {
        dydt[0] = -past.aux(t - 1.0, 0);
    }
    fn aux(&self, _t: f64, y: &[f64], _past: &Past<'_, Self>, out: &mut [f64]) {
        out[0] = y[0] + self.c;
    }
    fn initial_state(&self, _t: f64, _i: usize) -> f64 {
        1.0
    }
}

/// The exact solution by the method of steps: on [k/2, (k+1)/2] it is a polynomial
/// in u = t − k/2, p_k(u) = p_{k−1}(1/2) − ∫₀ᵘ (p_{k−2}(s) + c_{k−2}) ds, with
/// p_0 = p_1 = 1 (the delayed z is the initial function's 0 there).
fn jumping_aux_exact(t: f64) -> f64 {
    let eval = |p: &[f64], u: f64| p.iter().rev().fold(0.0, |acc, &a| acc * u + a);
    let mut pieces: Vec<Vec<f64>> = vec![vec![1.0], vec![1.0]];
    let k = (2.0 * t).floor() as usize;
    while pieces.len() <= k {
        let n = pieces.len();
        let c = if n - 2 == 0 { C1 } else { C2 };
        let older = &pieces[n - 2];
        let start = eval(&pieces[n - 1], 0.5);
        let mut p = vec![start];
        for (i, &a) in older.iter().enumerate() {
            let a = if i == 0 { a + c } else { a };
            p.push(-a / (i + 1) as f64);
        }
        pieces.push(p);
    }
    eval(&pieces[k], t - 0.5 * k as f64)
}

fn jumping_aux_error(control: StepControl) -> f64 {
    let mut s = Dopri5::new(JumpingAux { c: C1 }, 0.0, control).unwrap();
    let mut err: f64 = 0.0;
    while s.t() < 0.5 {
        s.step(0.5).unwrap();
        err = err.max((s.y()[0] - jumping_aux_exact(s.t())).abs());
    }
    s.system_mut().c = C2;
    s.restart().unwrap();
    while s.t() < 5.0 {
        s.step(5.0).unwrap();
        err = err.max((s.y()[0] - jumping_aux_exact(s.t())).abs());
    }
    assert!(s.stats().breaking_points >= 8, "{:?}", s.stats());
    err
}

#[test]
fn a_jumping_delayed_aux_value_is_followed_over_five_delays_fixed() {
    let err = jumping_aux_error(StepControl::Fixed { h_s: 0.01 });
    assert!(err < 1e-9, "error {err:e}");
}

#[test]
fn a_jumping_delayed_aux_value_is_followed_over_five_delays_adaptive() {
    let control = StepControl::Adaptive {
        rtol: 1e-10,
        atol: 1e-12,
        h_max_s: 0.1,
    };
    let err = jumping_aux_error(control);
    assert!(err < 1e-9, "error {err:e}");
}

#[test]
fn the_exact_solution_of_the_jumping_aux_problem_is_what_the_method_of_steps_gives() {
    // On [1, 1.5]: y' = −(1 + c1); on [1.5, 2]: y' = −(1 + c2).
    let at = |t: f64| jumping_aux_exact(t);
    assert!((at(0.7) - 1.0).abs() < 1e-15);
    assert!((at(1.25) - (1.0 - 0.25 * (1.0 + C1))).abs() < 1e-15);
    let y15 = 1.0 - 0.5 * (1.0 + C1);
    assert!((at(1.75) - (y15 - 0.25 * (1.0 + C2))).abs() < 1e-15);
}
