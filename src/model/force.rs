//! The grinding force (eq. 13), the wheel–workpiece contact (eqs. 6, 17, 18) and the
//! algebraic solve for the depth of cut at the massless contact point.

use crate::scene::{ContactLaw, Scene};

/// Eq. (13) with the contact compliance and the wheel wear of one contact.
#[derive(Debug, Clone)]
pub struct GrindingLaw {
    /// b_D·K·C_st1^γ·d_s^(1-ε) converted so that `F = coefficient·(v/v_s)^(2ε-1)·a^ε`
    /// with `a` in metres and `F` in newtons.
    coefficient: f64,
    /// `a^ε` and `(v_w/v_s)^(2ε−1)` (eq. 13); the first holds ε.
    depth_power: Power,
    speed_power: Power,
    wheel_speed_m_per_s: f64,
    k3_n_per_m: f64,
    /// The Hertz law, if chosen.
    hertz: Option<Hertz>,
    /// Radial wheel wear of one contact per newton of F_n, λ = k_w / b_D (m/N).
    wear_m_per_n: f64,
}

/// The Hertz contact law `δ = δ_ref·(F/F_ref)^ρ` (eq. 17).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Hertz {
    exponent: f64,
    reference_deflection_m: f64,
    reference_force_n: f64,
}

/// The solution of the contact at one instant.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ContactSolution {
    pub depth_m: f64,
    pub f_n_n: f64,
    /// Compression δ of the contact spring: z3 − (wheel periphery).
    pub deflection_m: f64,
    /// Radial wheel wear of this contact, λ·F_n.
    pub wear_m: f64,
    /// Iterations the solve took (for `bench`).
    pub newton_iterations: u32,
}

/// A starting point for [`GrindingLaw::solve`]: a depth, and the anchors of the two
/// powers of eq. (13), kept from the last solves so that most iterations need no
/// `powf` ([`Power::near`]).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Guess {
    depth_m: f64,
    depth: Anchor,
    speed: Anchor,
}

/// A point `x` where `x^e` was computed by `powf`.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Anchor {
    x: f64,
    power: f64,
}

/// The power `x^e` near an anchor, from the binomial series of `(x/x₀)^e`.
///
/// PERF: `powf` was a sixth of a run's time (three per evaluation). Within
/// [`Power::WINDOW`] of the anchor, `(1 + d)^e = Σ C(e, k)·d^k` to k = 8 leaves a
/// remainder below |C(e, 9)|·0.01⁹ < 1e-19 relative, under the rounding of `powf`
/// itself; each result is taken from an anchor computed by `powf`, so rounding does
/// not accumulate from one solve to the next.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Power {
    exponent: f64,
    /// C(e, k) for k = 1 … 8.
    binomial: [f64; 8],
}

impl Power {
    const WINDOW: f64 = 1e-2;

    fn new(exponent: f64) -> Self {
        let mut binomial = [0.0; 8];
        let mut c = 1.0;
        for (k, b) in binomial.iter_mut().enumerate() {
            c *= (exponent - k as f64) / (k + 1) as f64;
            *b = c;
        }
        Self { exponent, binomial }
    }

    /// `x^e`, from `anchor` when `x` is within the window of it, else by `powf`
    /// (and `x` becomes the anchor). `x` must be positive.
    fn near(&self, x: f64, anchor: &mut Anchor) -> f64 {
        let d = (x - anchor.x) / anchor.x;
        if anchor.x > 0.0 && d.abs() < Self::WINDOW {
            let mut series = 0.0;
            for b in self.binomial.iter().rev() {
                series = d * (b + series);
            }
            return anchor.power + anchor.power * series;
        }
        let power = x.powf(self.exponent);
        *anchor = Anchor { x, power };
        power
    }
}

impl GrindingLaw {
    /// A guess at depth `a` (for tests and cold starts).
    pub fn guess(&self, depth_m: f64) -> Guess {
        Guess {
            depth_m,
            ..Guess::default()
        }
    }

    pub fn new(scene: &Scene) -> Self {
        let p = &scene.process;
        let w = &scene.wheel;
        let eps = p.epsilon;
        // Eq. (13) is written for b_D, a and d_s in mm: F = b·K·C·(v/vs)^(2ε-1)·a_mm^ε·d_mm^(1-ε).
        let coefficient = w.width_mm
            * p.force_coefficient_n_per_mm2
            * w.diameter_mm.powf(1.0 - eps)
            * 1000f64.powf(eps);
        let k3 = scene.contact.k3_n_per_m;
        let hertz = match scene.contact.law {
            ContactLaw::Constant => None,
            ContactLaw::Hertz => {
                let rho = scene.contact.hertz_exponent;
                let f_ref = scene.contact.hertz_reference_force_n;
                // dF/dδ = F/(ρ·δ) equals k3 at F_ref (eq. 18).
                Some(Hertz {
                    exponent: rho,
                    reference_deflection_m: f_ref / (rho * k3),
                    reference_force_n: f_ref,
                })
            }
        };
        let wear_m_per_n = if p.wheel_regeneration {
            w.wear_coefficient_mm3_per_n_m * 1e-9 / (w.width_mm * 1e-3)
        } else {
            0.0
        };
        Self {
            coefficient,
            depth_power: Power::new(eps),
            speed_power: Power::new(2.0 * eps - 1.0),
            wheel_speed_m_per_s: w.speed_m_per_s,
            k3_n_per_m: k3,
            hertz,
            wear_m_per_n,
        }
    }

    /// ε of eq. (13).
    fn epsilon(&self) -> f64 {
        self.depth_power.exponent
    }

    /// Eq. (13): F_n for workpiece speed `v_w` and depth `a`; zero without engagement.
    pub fn force(&self, v_w_m_per_s: f64, depth_m: f64) -> f64 {
        if depth_m <= 0.0 || v_w_m_per_s <= 0.0 {
            return 0.0;
        }
        self.speed_factor(v_w_m_per_s) * self.coefficient * depth_m.powf(self.epsilon())
    }

    /// `(v_w / v_s)^(2ε-1)`.
    fn speed_factor(&self, v_w_m_per_s: f64) -> f64 {
        (v_w_m_per_s / self.wheel_speed_m_per_s).powf(2.0 * self.epsilon() - 1.0)
    }

    /// Contact compression δ(F) and its slope dδ/dF (eq. 17, or F/k3).
    fn deflection(&self, f_n: f64) -> (f64, f64) {
        match self.hertz {
            None => (f_n / self.k3_n_per_m, 1.0 / self.k3_n_per_m),
            Some(h) => {
                if f_n <= 0.0 {
                    return (0.0, f64::INFINITY);
                }
                let d = h.reference_deflection_m * (f_n / h.reference_force_n).powf(h.exponent);
                (d, h.exponent * d / f_n)
            }
        }
    }

    /// Eq. (13) and its slopes at `(v_w, a)`: `(F, ∂F/∂a, ∂F/∂v_w)` =
    /// `(F, ε·F/a, (2ε−1)·F/v_w)`, the process stiffness and speed coefficient of the
    /// linearised process; all zero without engagement.
    pub fn force_and_slopes(&self, v_w_m_per_s: f64, depth_m: f64) -> (f64, f64, f64) {
        let f = self.force(v_w_m_per_s, depth_m);
        if f == 0.0 {
            return (0.0, 0.0, 0.0);
        }
        let eps = self.epsilon();
        (f, eps * f / depth_m, (2.0 * eps - 1.0) * f / v_w_m_per_s)
    }

    /// The depth at which eq. (13) gives `f_n` at workpiece speed `v_w` (its inverse).
    pub fn depth_for_force(&self, v_w_m_per_s: f64, f_n: f64) -> f64 {
        (f_n / (self.coefficient * self.speed_factor(v_w_m_per_s))).powf(1.0 / self.epsilon())
    }

    /// The contact compression δ at `f_n` (eqs. 6, 17).
    pub fn contact_deflection_m(&self, f_n: f64) -> f64 {
        self.deflection(f_n).0
    }

    /// The contact compliance dδ/dF at `f_n` (1/k3, or the Hertz tangent, eq. 18).
    pub fn contact_compliance_m_per_n(&self, f_n: f64) -> f64 {
        self.deflection(f_n).1
    }

    /// λ = k_w / b_D, the radial wheel wear of one contact per newton (eq. 15); zero
    /// when the wheel does not regenerate.
    pub fn wear_m_per_n(&self) -> f64 {
        self.wear_m_per_n
    }

    /// The x-direction contact compression F_t / k3 (eq. 3).
    pub fn tangential_deflection(&self, f_t: f64) -> f64 {
        f_t / self.k3_n_per_m
    }

    /// Solves eqs. (6) and (13) together: the depth `a` that satisfies
    /// `a = free − δ(F(a)) − λ·F(a)`, where `free` is the depth a rigid, unworn wheel
    /// would cut. Loss of contact (`free ≤ 0`) gives zero force.
    ///
    /// `g(a) = a + δ(F(a)) + λF(a) − free` rises monotonically from `−free` at `a = 0`,
    /// so safeguarded Newton on the bracket `[0, free]` always converges; `guess` is the
    /// last solution, which makes two or three iterations the usual cost.
    pub fn solve(
        &self,
        free_depth_m: f64,
        v_w_m_per_s: f64,
        guess: Guess,
    ) -> (ContactSolution, Guess) {
        if free_depth_m <= 0.0 || v_w_m_per_s <= 0.0 {
            return (ContactSolution::default(), guess);
        }
        let mut guess = guess;
        let c = self.coefficient
            * self
                .speed_power
                .near(v_w_m_per_s / self.wheel_speed_m_per_s, &mut guess.speed);
        let eps = self.epsilon();
        let (mut lo, mut hi) = (0.0, free_depth_m);
        let mut a = if guess.depth_m > 0.0 && guess.depth_m < free_depth_m {
            guess.depth_m
        } else {
            0.1 * free_depth_m
        };
        let mut f = c * self.depth_power.near(a, &mut guess.depth);
        let mut iterations = 0;
        for _ in 0..200 {
            iterations += 1;
            let (d, dd) = self.deflection(f);
            let g = a + d + self.wear_m_per_n * f - free_depth_m;
            if g > 0.0 {
                hi = a;
            } else {
                lo = a;
            }
            let step = g / (1.0 + (dd + self.wear_m_per_n) * eps * f / a);
            let next = a - step;
            if !(next >= lo && next <= hi) {
                a = 0.5 * (lo + hi);
                f = c * self.depth_power.near(a, &mut guess.depth);
                if hi - lo <= 1e-15 * free_depth_m {
                    break;
                }
                continue;
            }
            a = next;
            f = c * self.depth_power.near(a, &mut guess.depth);
            // Newton converges quadratically here: after a step of relative size
            // 1e-6 the error left is of order 1e-13 relative, below what matters.
            if step.abs() <= 1e-6 * a {
                break;
            }
        }
        let solution = ContactSolution {
            depth_m: a,
            f_n_n: f,
            deflection_m: self.deflection(f).0,
            wear_m: self.wear_m_per_n * f,
            newton_iterations: iterations,
        };
        guess.depth_m = a;
        (solution, guess)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Scene;

    fn scene() -> Scene {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper-conventional.toml");
        Scene::load(&path).unwrap()
    }

    #[test]
    fn eq_13_gives_the_specific_force_it_was_calibrated_for() {
        // 2.78 N/mm over b_D = 20 mm at a = 5 µm, v_w = 10 m/min (docs/model.md).
        let law = GrindingLaw::new(&scene());
        let f = law.force(10.0 / 60.0, 5e-6);
        assert!((f - 55.56).abs() < 0.05, "F_n = {f}");
        // F ∝ a^ε.
        let ratio = law.force(10.0 / 60.0, 10e-6) / f;
        assert!((ratio - 2f64.powf(0.8)).abs() < 1e-12);
    }

    #[test]
    fn the_contact_solution_satisfies_eqs_6_and_13_together() {
        for law in [ContactLaw::Constant, ContactLaw::Hertz] {
            let mut sc = scene();
            sc.contact.law = law;
            let g = GrindingLaw::new(&sc);
            for (free, guess) in [(5e-6, 0.0), (5e-6, 4.9e-6), (1e-8, 1e-6), (2e-5, 1e-9)] {
                let (s, _) = g.solve(free, 0.17, g.guess(guess));
                let residual = s.depth_m + s.deflection_m + s.wear_m - free;
                assert!(
                    residual.abs() < 1e-12 * free,
                    "{law:?}: residual {residual:e}"
                );
                assert!((s.f_n_n - g.force(0.17, s.depth_m)).abs() < 1e-12 * s.f_n_n);
                assert!(s.depth_m > 0.0 && s.depth_m < free);
            }
        }
    }

    #[test]
    fn no_engagement_means_no_force() {
        let g = GrindingLaw::new(&scene());
        assert_eq!(
            g.solve(-1e-6, 0.17, g.guess(1e-6)).0,
            ContactSolution::default()
        );
        assert_eq!(
            g.solve(1e-6, -0.01, g.guess(1e-6)).0,
            ContactSolution::default()
        );
    }

    #[test]
    fn hertz_tangent_stiffness_equals_k3_at_the_reference_force() {
        let mut sc = scene();
        sc.contact.law = ContactLaw::Hertz;
        let g = GrindingLaw::new(&sc);
        let f_ref = sc.contact.hertz_reference_force_n;
        let (_, slope) = g.deflection(f_ref);
        assert!((1.0 / slope - sc.contact.k3_n_per_m).abs() < 1e-6 * sc.contact.k3_n_per_m);
        // Softer below the reference force, stiffer above it (eq. 17 with ρ < 1).
        assert!(g.deflection(0.5 * f_ref).1 > slope && g.deflection(2.0 * f_ref).1 < slope);
    }
}
