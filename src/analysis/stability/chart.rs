//! Stability charts: the gain per pass and the exciter build-up mapped over two
//! process parameters, on all cores.
//!
//! With τ_p = 0.15 s the lobes of a classical stability chart lie 6.7 Hz apart, so a
//! stable/unstable map says little; the gain per pass says how fast a waviness
//! grows or dies. The structure's receptances are computed once per structure (the
//! axes that change it are the wheel speed, through the gyroscopic term, and the
//! bearing damping) and shared by every point on it.

use std::collections::HashMap;
use std::str::FromStr;

use rayon::prelude::*;
use serde::Serialize;

use super::{Detail, Loop, Process, Receptances, StabilityError};
use crate::analysis::contour::{Segment, level_line};
use crate::scene::{Mode, Scene};
use crate::sim::Progress;

/// A parameter a chart can map: one of the named process parameters, or any numeric
/// key of the scene as scene files write it, or several tied together with `+`
/// ([`Scene::with_value`]).
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Parameter {
    WheelSpeedMPerS,
    WorkSpeedMPerMin,
    DepthUm,
    ExciterFrequencyHz,
    ExciterAmplitudeUm,
    /// A factor on the four bearing dampers c4x, c5x, c4z, c5z.
    BearingDampingFactor,
    /// A scene key (`spindle.k4z_n_per_m`, `structure_modes[0].frequency_hz`), or
    /// keys tied together (`spindle.k4z_n_per_m+spindle.k5z_n_per_m`).
    Key(String),
}

impl Parameter {
    pub const ALL: [Parameter; 6] = [
        Parameter::WheelSpeedMPerS,
        Parameter::WorkSpeedMPerMin,
        Parameter::DepthUm,
        Parameter::ExciterFrequencyHz,
        Parameter::ExciterAmplitudeUm,
        Parameter::BearingDampingFactor,
    ];

    /// The key on the command line and in the CSV header.
    pub fn key(&self) -> &str {
        match self {
            Parameter::Key(k) => k,
            Parameter::WheelSpeedMPerS => "wheel_speed_m_per_s",
            Parameter::WorkSpeedMPerMin => "work_speed_m_per_min",
            Parameter::DepthUm => "depth_um",
            Parameter::ExciterFrequencyHz => "exciter_frequency_hz",
            Parameter::ExciterAmplitudeUm => "exciter_amplitude_um",
            Parameter::BearingDampingFactor => "bearing_damping_factor",
        }
    }

    /// A label with its unit, for plots: a control's legend, as the recording plots
    /// it (`scene::CONTROLS`).
    pub fn label(&self) -> &str {
        let control = |name: &'static str| {
            crate::scene::ControlRow::named(name).map_or(name, |r| r.plot.legend)
        };
        match self {
            Parameter::WheelSpeedMPerS => control("wheel_speed_m_per_s"),
            Parameter::WorkSpeedMPerMin => control("feed_m_per_min"),
            Parameter::DepthUm => control("depth_of_cut_mm"),
            Parameter::ExciterFrequencyHz => control("exciter_frequency_hz"),
            Parameter::ExciterAmplitudeUm => control("exciter_amplitude_um"),
            Parameter::BearingDampingFactor => "bearing damping (× scene)",
            Parameter::Key(k) => k,
        }
    }

    /// Whether it changes the structure (and so its receptances): a scene key
    /// outside the process, the contact and the exciter may.
    fn structural(&self) -> bool {
        match self {
            Parameter::WheelSpeedMPerS | Parameter::BearingDampingFactor => true,
            Parameter::Key(k) => !k.split('+').all(|p| {
                ["process.", "contact.", "exciter."]
                    .iter()
                    .any(|s| p.trim().starts_with(s))
            }),
            _ => false,
        }
    }

    /// Its value in `scene` (NaN for a key the scene does not have).
    pub fn value(&self, scene: &Scene) -> f64 {
        match self {
            Parameter::Key(k) => scene.value_at(k).unwrap_or(f64::NAN),
            Parameter::WheelSpeedMPerS => scene.wheel.speed_m_per_s,
            Parameter::WorkSpeedMPerMin => scene.process.feed_m_per_min,
            Parameter::DepthUm => scene.process.depth_of_cut_mm * 1e3,
            Parameter::ExciterFrequencyHz => scene.exciter.frequency_hz,
            Parameter::ExciterAmplitudeUm => scene.exciter.displacement_amplitude_um.unwrap_or(0.0),
            Parameter::BearingDampingFactor => 1.0,
        }
    }

    /// Sets it in `scene` (`base` holds the dampers the factor multiplies); a scene
    /// key's value is validated.
    fn apply(&self, scene: &mut Scene, base: &Scene, v: f64) -> Result<(), StabilityError> {
        match self {
            Parameter::Key(k) => {
                *scene = scene
                    .with_value(k, v)
                    .map_err(|e| StabilityError::Chart(e.to_string()))?;
            }
            Parameter::WheelSpeedMPerS => scene.wheel.speed_m_per_s = v,
            Parameter::WorkSpeedMPerMin => scene.process.feed_m_per_min = v,
            Parameter::DepthUm => scene.process.depth_of_cut_mm = v * 1e-3,
            Parameter::ExciterFrequencyHz => scene.exciter.frequency_hz = v,
            Parameter::ExciterAmplitudeUm => {
                scene.exciter.displacement_amplitude_um = Some(v);
                scene.exciter.force_amplitude_n = None;
            }
            Parameter::BearingDampingFactor => {
                let (b, s) = (&base.spindle, &mut scene.spindle);
                s.c4x_ns_per_m = v * b.c4x_ns_per_m;
                s.c5x_ns_per_m = v * b.c5x_ns_per_m;
                s.c4z_ns_per_m = v * b.c4z_ns_per_m;
                s.c5z_ns_per_m = v * b.c5z_ns_per_m;
            }
        }
        Ok(())
    }
}

impl FromStr for Parameter {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        if let Some(p) = Parameter::ALL.into_iter().find(|p| p.key() == s) {
            return Ok(p);
        }
        // A scene key has a section (`process.feed_m_per_min`); the scene says later
        // whether it has that number.
        if s.split('+').all(|k| k.trim().contains('.')) {
            return Ok(Parameter::Key(s.to_string()));
        }
        let keys: Vec<&str> = Parameter::ALL.iter().map(Parameter::key).collect();
        Err(format!(
            "`{s}` is not a chart parameter; use one of {}, or a numeric scene key such as spindle.k4z_n_per_m (tie keys with +)",
            keys.join(", ")
        ))
    }
}

/// One axis of a chart: `KEY=from:to:n`, n values from `from` to `to`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChartAxis {
    pub parameter: Parameter,
    pub values: Vec<f64>,
}

impl FromStr for ChartAxis {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let (key, range) = s
            .split_once('=')
            .ok_or_else(|| format!("`{s}`: write KEY=from:to:n"))?;
        let parameter: Parameter = key.parse()?;
        let parts: Vec<&str> = range.split(':').collect();
        let [from, to, n] = parts[..] else {
            return Err(format!("`{range}`: write from:to:n"));
        };
        let num = |t: &str| {
            t.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| format!("`{t}` in `{s}` is not a finite number"))
        };
        let (from, to) = (num(from)?, num(to)?);
        let n: usize = n
            .parse()
            .ok()
            .filter(|&n| (1..=1000).contains(&n))
            .ok_or_else(|| format!("`{n}` in `{s}`: the number of values must be 1 … 1000"))?;
        let values = (0..n)
            .map(|i| {
                if n == 1 {
                    from
                } else {
                    from + (to - from) * i as f64 / (n - 1) as f64
                }
            })
            .collect();
        Ok(ChartAxis { parameter, values })
    }
}

/// One point of a chart.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct ChartPoint {
    pub x: f64,
    pub y: f64,
    pub gain_per_pass: f64,
    pub growth_rate_per_s: f64,
    pub chatter_frequency_hz: f64,
    /// 1/|1 − P(iω_e)·e^{−iω_eτ_p}| at the exciter frequency.
    pub build_up: f64,
    /// Why the analysis failed at this point (its figures are then NaN); the chart
    /// goes on without it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub failure: Option<String>,
}

impl ChartPoint {
    fn failed(x: f64, y: f64, why: &StabilityError) -> Self {
        Self {
            x,
            y,
            gain_per_pass: f64::NAN,
            growth_rate_per_s: f64::NAN,
            chatter_frequency_hz: f64::NAN,
            build_up: f64::NAN,
            failure: Some(why.to_string()),
        }
    }
}

/// A chart over two parameters.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Chart {
    pub mode: Mode,
    pub x: ChartAxis,
    pub y: ChartAxis,
    /// Row-major: `points[iy * nx + ix]`.
    pub points: Vec<ChartPoint>,
    /// The scene's own values of the two parameters (the operating point).
    pub scene_x: f64,
    pub scene_y: f64,
    /// The stability boundary: where the gain per pass is 1, interpolated between
    /// the points (pieces in the axes' units; growing on the side of the larger gain).
    pub boundary: Vec<Segment>,
    pub wall_s: f64,
}

impl Chart {
    /// The points whose analysis failed.
    pub fn failures(&self) -> impl Iterator<Item = &ChartPoint> {
        self.points.iter().filter(|p| p.failure.is_some())
    }

    /// The gains per pass, `[row of y][column of x]` (NaN where a point failed).
    pub fn gains(&self) -> Vec<Vec<f64>> {
        self.points
            .chunks(self.x.values.len().max(1))
            .map(|row| row.iter().map(|p| p.gain_per_pass).collect())
            .collect()
    }
}

/// Maps the gain per pass of `scene` (its mode) over `x` × `y`. A point whose
/// analysis fails (a forced orbit that does not converge, an unphysical value) is
/// kept with its reason and the chart goes on; only axes that cannot be charted
/// together are an error.
pub fn chart(
    scene: &Scene,
    x: &ChartAxis,
    y: &ChartAxis,
    progress: Option<&Progress>,
) -> Result<Chart, StabilityError> {
    if x.parameter == y.parameter {
        return Err(StabilityError::Chart(format!(
            "both axes are {}",
            x.parameter.key()
        )));
    }
    for p in [&x.parameter, &y.parameter] {
        if let Parameter::Key(k) = p
            && let Some(missing) = k.split('+').find(|k| scene.value_at(k).is_none())
        {
            return Err(StabilityError::Chart(format!(
                "`{}` is not a numeric key of the scene",
                missing.trim()
            )));
        }
    }
    let start = std::time::Instant::now();
    let at = |ix: usize, iy: usize| -> Result<Scene, StabilityError> {
        let mut s = scene.clone();
        x.parameter.apply(&mut s, scene, x.values[ix])?;
        y.parameter.apply(&mut s, scene, y.values[iy])?;
        Ok(s)
    };
    // One receptance grid per structure.
    let key = |ix: usize, iy: usize| {
        (
            x.parameter.structural().then_some(ix),
            y.parameter.structural().then_some(iy),
        )
    };
    let (nx, ny) = (x.values.len(), y.values.len());
    // Each structure's points, in order.
    let mut structures: Vec<Vec<(usize, usize)>> = Vec::new();
    let mut seen = HashMap::new();
    for iy in 0..ny {
        for ix in 0..nx {
            let k = *seen.entry(key(ix, iy)).or_insert_with(|| {
                structures.push(Vec::new());
                structures.len() - 1
            });
            structures[k].push((ix, iy));
        }
    }
    // A structure's grid from the first of its points whose process can be set up:
    // the others' failures are their own, not the structure's.
    let grids: Vec<Result<Vec<Receptances>, StabilityError>> = structures
        .par_iter()
        .map(|points| {
            let mut failure = StabilityError::Chart("a structure without points".into());
            for &(ix, iy) in points {
                match at(ix, iy).and_then(|s| Process::new(&s, scene.mode, None)) {
                    Ok(p) => return Ok(p.receptance_grid()),
                    Err(e) => failure = e,
                }
            }
            Err(failure)
        })
        .collect();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let total = (nx * ny) as f64;
    let points: Vec<ChartPoint> = (0..nx * ny)
        .into_par_iter()
        .map(|i| {
            let (ix, iy) = (i % nx, i / nx);
            let point = || -> Result<ChartPoint, StabilityError> {
                let process = Process::new(&at(ix, iy)?, scene.mode, None)?;
                let grid = grids[seen[&key(ix, iy)]].as_ref().map_err(Clone::clone)?;
                let (root, _) = Loop::new(&process, grid)?.rightmost(Detail::Map)?;
                Ok(ChartPoint {
                    x: x.values[ix],
                    y: y.values[iy],
                    gain_per_pass: (root.re * process.workpiece_delay_s()).exp(),
                    growth_rate_per_s: root.re,
                    chatter_frequency_hz: root.frequency_hz,
                    build_up: super::build_up(&process),
                    failure: None,
                })
            };
            let p = point().unwrap_or_else(|e| ChartPoint::failed(x.values[ix], y.values[iy], &e));
            if let Some(progress) = progress {
                let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                progress.report(n as f64, total);
            }
            p
        })
        .collect();
    let mut c = Chart {
        mode: scene.mode,
        x: x.clone(),
        y: y.clone(),
        points,
        scene_x: x.parameter.value(scene),
        scene_y: y.parameter.value(scene),
        boundary: Vec::new(),
        wall_s: 0.0,
    };
    c.boundary = level_line(&c.x.values, &c.y.values, &c.gains(), 1.0);
    c.wall_s = start.elapsed().as_secs_f64();
    Ok(c)
}
