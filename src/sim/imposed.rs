//! The motion the exciter imposes on the machine: the idle structure's steady
//! response to F_w2 at the exciter's frequency, the response the scene's displacement
//! amplitude is set by (docs/model.md §3). A sample carries it, so that a view can
//! draw it with a factor of its own and the rest of the motion with another; it is
//! rebuilt with the model, so it follows every live change (the wheel speed moves it
//! through the gyroscopic term, the exciter's frequency through the receptance).

use nalgebra::Complex;

use crate::model::{Model, NQ};

/// Displacement of every coordinate per newton of F_w2 at the exciter's frequency.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Imposed {
    /// Complex receptances (m/N or rad/N); zero where the response is not finite.
    per_newton: [Complex<f64>; NQ],
}

impl Imposed {
    /// The response of `model`'s structure, with its exciter load (and the reaction on
    /// the table, if the scene has it), at `frequency_hz`.
    pub fn new(model: &Model, frequency_hz: f64) -> Self {
        let s = Complex::new(0.0, std::f64::consts::TAU * frequency_hz);
        let x = model.structure().response(s, model.exciter_load());
        let mut per_newton = [Complex::new(0.0, 0.0); NQ];
        for (p, xi) in per_newton.iter_mut().zip(x.iter()) {
            if xi.is_finite() {
                *p = *xi;
            }
        }
        Self { per_newton }
    }

    /// The imposed displacement of every coordinate for the exciter force
    /// `F_w2 = A·sin φ` and its quadrature `A·cos φ`: `Im{H·A·e^{iφ}}`, the phasor
    /// `A·e^{iφ} = A cos φ + i·A sin φ`.
    pub fn at(&self, f_w2_n: f64, f_w2_quadrature_n: f64) -> [f64; NQ] {
        let phasor = Complex::new(f_w2_quadrature_n, f_w2_n);
        self.per_newton.map(|h| (h * phasor).im)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::dof;
    use crate::scene::{Mode, Scene};

    #[test]
    fn the_imposed_motion_is_the_idle_machines_steady_response() {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper-vibratory.toml");
        let sc = Scene::load(&path).expect("the paper scene loads");
        let model = Model::new(&sc, Mode::Vibratory);
        let imposed = Imposed::new(&model, sc.exciter.frequency_hz);
        let amplitude = model.exciter_n();
        // Over one period the table's motion relative to the grinder table peaks at
        // the requested 9 µm.
        let peak = (0..400)
            .map(|k| {
                let phase = std::f64::consts::TAU * f64::from(k) / 400.0;
                let q = imposed.at(amplitude * phase.sin(), amplitude * phase.cos());
                (q[dof::U2] - q[dof::U1]).abs()
            })
            .fold(0.0, f64::max);
        let wanted = sc
            .exciter
            .displacement_amplitude_um
            .expect("the paper sets it")
            * 1e-6;
        assert!((peak / wanted - 1.0).abs() < 1e-4, "{peak:e} vs {wanted:e}");
    }
}
