//! Sweep plans: a base scene, axes over its parameters (lists, ranges or
//! distributions), a grid or a sample of points, and what to compute per point.
//! Read from TOML with the scene files' `file:line: key` errors, and expanded
//! deterministically: the same plan always gives the same points in the same order.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::scene::{self, Mode, Origins, Scene, SceneError, Solver};

/// Points a plan may have (a grid's product or `samples`): enough for a day on a
/// cluster, and a guard against a typo in `n` that would make the expansion run out
/// of memory.
pub const MAX_POINTS: usize = 10_000_000;

/// What a point computes besides its parameters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Quantity {
    /// The run's metrics: mean forces, depth removed, material, G-ratio, final RMS.
    Metrics,
    /// The RMS of z_rel in every pass.
    PassRms,
    /// The dynamic relief β: the mean F_n against that of the conventional twin.
    Beta,
    /// The linear stability analysis: gain per pass, its frequency and the margin.
    Gain,
    /// What the final pass rings at: the run's line at the chatter frequency the
    /// analysis predicts at the pass's depth (the chatter apart from the forced
    /// lines), and the dominant frequency where it is neither that nor forced.
    Chatter,
}

fn quantity_key(q: Quantity) -> &'static str {
    match q {
        Quantity::Metrics => "metrics",
        Quantity::PassRms => "pass_rms",
        Quantity::Beta => "beta",
        Quantity::Gain => "gain",
        Quantity::Chatter => "chatter",
    }
}

/// How a sampled axis spreads its values.
#[derive(Debug, Clone, PartialEq)]
pub enum Axis {
    /// The listed values (a grid takes each; a sample picks among them).
    Values(Vec<f64>),
    /// Uniform on [low, high].
    Uniform { low: f64, high: f64 },
    /// Normal with this mean and standard deviation.
    Normal { mean: f64, sd: f64 },
    /// exp of a normal with mean `mu` and standard deviation `sigma`.
    LogNormal { mu: f64, sigma: f64 },
}

/// How the points are chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Design {
    /// Every combination of the axes' values, the last axis fastest.
    Grid,
    /// `n` points, each axis stratified in n equal-probability bins (McKay, Beckman &
    /// Conover 1979), seeded.
    LatinHypercube { n: usize, seed: u64 },
    /// `n` independent random points, seeded.
    Random { n: usize, seed: u64 },
}

/// A validated plan.
#[derive(Debug, Clone)]
pub struct Plan {
    /// The plan file.
    pub file: PathBuf,
    /// The base scene's file and the scene, with the plan's fixed `set` values.
    pub base_file: PathBuf,
    pub base: Scene,
    /// `(path, axis)`, in the plan's order.
    pub axes: Vec<(String, Axis)>,
    pub design: Design,
    pub compute: Vec<Quantity>,
    /// A fingerprint of everything the results depend on, so that results of
    /// another plan in the same folder are never taken for this one's.
    pub fingerprint: String,
}

/// One point of a plan: its index and one value per axis.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    pub index: usize,
    pub values: Vec<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PlanFile {
    base: String,
    #[serde(default)]
    samples: Option<usize>,
    #[serde(default)]
    sampling: Option<Sampling>,
    #[serde(default)]
    seed: Option<u64>,
    #[serde(default)]
    compute: Option<Vec<Quantity>>,
    /// A solver preset for every point (`"accurate"`), instead of the base scene's
    /// setting.
    #[serde(default)]
    solver: Option<String>,
    /// Fixed values for every point: `"solver.step_s" = 5e-5`.
    #[serde(default)]
    set: std::collections::BTreeMap<String, f64>,
    axes: Vec<AxisFile>,
}

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(rename_all = "snake_case")]
enum Sampling {
    LatinHypercube,
    Random,
}

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(rename_all = "snake_case")]
enum Scale {
    Linear,
    Log,
}

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(rename_all = "snake_case")]
enum Distribution {
    Uniform,
    Normal,
    LogNormal,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct AxisFile {
    path: String,
    values: Option<Vec<f64>>,
    from: Option<f64>,
    to: Option<f64>,
    n: Option<usize>,
    scale: Option<Scale>,
    distribution: Option<Distribution>,
    low: Option<f64>,
    high: Option<f64>,
    mean: Option<f64>,
    sd: Option<f64>,
    mu: Option<f64>,
    sigma: Option<f64>,
}

impl Plan {
    /// Reads and validates a plan file. The base scene's path is relative to the
    /// plan file (or absolute).
    pub fn load(file: &Path) -> Result<Self, SceneError> {
        let text = scene::read_scene(file)?;
        let mut origins = Origins::of_file(file);
        scene::record_origins(file, &text, &mut origins)?;
        let table: toml::Table = toml::from_str(&text).map_err(|e| SceneError::Syntax {
            file: file.to_path_buf(),
            line: 1,
            message: e.message().trim().to_string(),
        })?;
        let raw: PlanFile =
            serde_path_to_error::deserialize(toml::Value::Table(table)).map_err(|e| {
                let key = e.path().to_string();
                origins.key_error(&key, e.into_inner().message().trim().to_string())
            })?;
        let base_file = file.parent().unwrap_or(Path::new(".")).join(&raw.base);
        let mut base = Scene::load(&base_file)
            .map_err(|e| origins.key_error("base", format!("the base scene does not load: {e}")))?;
        if let Some(name) = &raw.solver {
            base.solver = Solver::named(name).ok_or_else(|| {
                origins.key_error(
                    "solver",
                    format!("must be one of {}", Solver::preset_names()),
                )
            })?;
        }
        for (path, value) in &raw.set {
            base = base
                .with_value(path, *value)
                .map_err(|e| origins.key_error(&format!("set.{path}"), e.to_string()))?;
        }
        if raw.axes.is_empty() {
            return Err(origins.key_error("axes", "a plan needs at least one axis"));
        }
        let samples = match (raw.samples, raw.sampling) {
            (Some(0), _) => return Err(origins.key_error("samples", "must be at least 1")),
            (None, Some(_)) => {
                return Err(origins.key_error("sampling", "needs `samples = N`"));
            }
            (n, _) => n,
        };
        let mut axes = Vec::new();
        for (i, a) in raw.axes.iter().enumerate() {
            let key = |k: &str| format!("axes[{i}].{k}");
            let axis =
                axis(a, samples.is_some()).map_err(|(k, m)| origins.key_error(&key(k), m))?;
            // Every value must make a valid scene; the range's ends stand for all.
            let probes: Vec<f64> = match &axis {
                Axis::Values(v) => v.clone(),
                Axis::Uniform { low, high } => vec![*low, *high],
                Axis::Normal { mean, .. } => vec![*mean],
                Axis::LogNormal { mu, .. } => vec![mu.exp()],
            };
            for v in probes {
                base.with_value(&a.path, v)
                    .map_err(|e| origins.key_error(&key("path"), e.to_string()))?;
            }
            if axes.iter().any(|(p, _)| p == &a.path) {
                return Err(origins.key_error(&key("path"), "is already an axis"));
            }
            axes.push((a.path.clone(), axis));
        }
        let seed = raw.seed.unwrap_or(1);
        let design = match (samples, raw.sampling) {
            (None, _) => Design::Grid,
            (Some(n), Some(Sampling::Random)) => Design::Random { n, seed },
            (Some(n), _) => Design::LatinHypercube { n, seed },
        };
        let count = point_count(&axes, design);
        if count.is_none_or(|c| c > MAX_POINTS) {
            return Err(origins.key_error(
                if samples.is_some() { "samples" } else { "axes" },
                format!("the plan has more than {MAX_POINTS} points"),
            ));
        }
        let compute = raw.compute.unwrap_or_else(|| vec![Quantity::Metrics]);
        if compute.contains(&Quantity::Beta) && base.mode != Mode::Vibratory {
            return Err(origins.key_error(
                "compute",
                "β compares a vibratory run with its conventional twin: the base scene must be vibratory",
            ));
        }
        let fingerprint = fingerprint(&base, &axes, design, &compute);
        Ok(Self {
            file: file.to_path_buf(),
            base_file,
            base,
            axes,
            design,
            compute,
            fingerprint,
        })
    }

    /// A grid plan made in code, its values checked as a plan file's are.
    pub fn grid(
        base: Scene,
        axes: Vec<(String, Vec<f64>)>,
        compute: Vec<Quantity>,
    ) -> Result<Self, SceneError> {
        for (path, values) in &axes {
            for v in values {
                base.with_value(path, *v)?;
            }
        }
        let axes: Vec<(String, Axis)> = axes
            .into_iter()
            .map(|(p, v)| (p, Axis::Values(v)))
            .collect();
        let fingerprint = fingerprint(&base, &axes, Design::Grid, &compute);
        Ok(Self {
            file: PathBuf::new(),
            base_file: PathBuf::new(),
            base,
            axes,
            design: Design::Grid,
            compute,
            fingerprint,
        })
    }

    /// Every point, in the plan's order.
    pub fn points(&self) -> Vec<Point> {
        match self.design {
            Design::Grid => {
                let sizes: Vec<usize> = self
                    .axes
                    .iter()
                    .map(|(_, a)| match a {
                        Axis::Values(v) => v.len(),
                        _ => 1,
                    })
                    .collect();
                let total: usize = sizes.iter().product();
                (0..total)
                    .map(|index| {
                        let mut rest = index;
                        let mut values = vec![0.0; sizes.len()];
                        for (k, (_, axis)) in self.axes.iter().enumerate().rev() {
                            let at = rest % sizes[k];
                            rest /= sizes[k];
                            values[k] = match axis {
                                Axis::Values(v) => v[at],
                                _ => f64::NAN,
                            };
                        }
                        Point { index, values }
                    })
                    .collect()
            }
            Design::LatinHypercube { n, seed } | Design::Random { n, seed } => {
                let latin = matches!(self.design, Design::LatinHypercube { .. });
                let mut rng = SplitMix64(seed);
                // Per axis, a column of n probabilities in (0, 1).
                let columns: Vec<Vec<f64>> = self
                    .axes
                    .iter()
                    .map(|_| {
                        if latin {
                            let mut strata: Vec<usize> = (0..n).collect();
                            // Fisher–Yates.
                            for i in (1..n).rev() {
                                let j = (rng.next() % (i as u64 + 1)) as usize;
                                strata.swap(i, j);
                            }
                            strata
                                .iter()
                                .map(|&s| (s as f64 + rng.unit()) / n as f64)
                                .collect()
                        } else {
                            (0..n).map(|_| rng.unit()).collect()
                        }
                    })
                    .collect();
                (0..n)
                    .map(|index| Point {
                        index,
                        values: self
                            .axes
                            .iter()
                            .zip(&columns)
                            .map(|((_, axis), u)| quantile(axis, u[index]))
                            .collect(),
                    })
                    .collect()
            }
        }
    }

    /// The number of points, without expanding them.
    pub fn points_len(&self) -> usize {
        // A loaded plan's count is checked against MAX_POINTS.
        point_count(&self.axes, self.design).unwrap_or(0)
    }

    /// The plan as a file that stands alone: the base scene (with the plan's fixed
    /// values) written beside it as `base_name`, and the axes as given. This is what
    /// a cluster job runs, so that it needs nothing but the binary and the folder.
    pub fn to_standalone(&self, base_name: &str) -> (String, String) {
        let mut text = format!(
            "# Written by `vibrogrind sweep slurm` from {}.\nbase = {:?}\n",
            self.file.display(),
            base_name
        );
        match self.design {
            Design::Grid => {}
            Design::LatinHypercube { n, seed } => {
                text.push_str(&format!(
                    "samples = {n}\nsampling = \"latin_hypercube\"\nseed = {seed}\n"
                ));
            }
            Design::Random { n, seed } => {
                text.push_str(&format!(
                    "samples = {n}\nsampling = \"random\"\nseed = {seed}\n"
                ));
            }
        }
        let compute: Vec<String> = self
            .compute
            .iter()
            .map(|q| format!("{:?}", quantity_key(*q)))
            .collect();
        text.push_str(&format!("compute = [{}]\n", compute.join(", ")));
        for (path, axis) in &self.axes {
            text.push_str(&format!("\n[[axes]]\npath = {path:?}\n"));
            // `{:?}` prints every f64 so that it reads back to the same bits.
            match axis {
                Axis::Values(v) => {
                    let list: Vec<String> = v.iter().map(|x| format!("{x:?}")).collect();
                    text.push_str(&format!("values = [{}]\n", list.join(", ")));
                }
                Axis::Uniform { low, high } => {
                    text.push_str(&format!(
                        "distribution = \"uniform\"\nlow = {low:?}\nhigh = {high:?}\n"
                    ));
                }
                Axis::Normal { mean, sd } => {
                    text.push_str(&format!(
                        "distribution = \"normal\"\nmean = {mean:?}\nsd = {sd:?}\n"
                    ));
                }
                Axis::LogNormal { mu, sigma } => {
                    text.push_str(&format!(
                        "distribution = \"log_normal\"\nmu = {mu:?}\nsigma = {sigma:?}\n"
                    ));
                }
            }
        }
        (text, self.base.to_toml())
    }

    /// The scene of a point.
    pub fn scene(&self, point: &Point) -> Result<Scene, SceneError> {
        let mut scene = self.base.clone();
        for ((path, _), value) in self.axes.iter().zip(&point.values) {
            scene = scene.with_value(path, *value)?;
        }
        Ok(scene)
    }

    /// The axes' parameter paths, the names of their columns.
    pub fn paths(&self) -> Vec<&str> {
        self.axes.iter().map(|(p, _)| p.as_str()).collect()
    }
}

/// The number of points of a design over `axes`; `None` if a grid's product
/// overflows or one of its axes is a distribution (which a grid cannot take).
fn point_count(axes: &[(String, Axis)], design: Design) -> Option<usize> {
    match design {
        Design::Grid => axes.iter().try_fold(1usize, |acc, (_, a)| match a {
            Axis::Values(v) => acc.checked_mul(v.len()),
            _ => None,
        }),
        Design::LatinHypercube { n, .. } | Design::Random { n, .. } => Some(n),
    }
}

/// An axis from its file form, or the key and message of what is wrong.
fn axis(a: &AxisFile, sampled: bool) -> Result<Axis, (&'static str, String)> {
    let finite = |k: &'static str, v: Option<f64>| -> Result<f64, (&'static str, String)> {
        match v {
            Some(v) if v.is_finite() => Ok(v),
            Some(v) => Err((k, format!("must be a finite number, got {v}"))),
            None => Err((k, "is missing".into())),
        }
    };
    let kinds = [
        a.values.is_some(),
        a.from.is_some() || a.to.is_some() || a.n.is_some(),
        a.distribution.is_some(),
    ];
    if kinds.iter().filter(|&&k| k).count() != 1 {
        return Err((
            "path",
            "needs exactly one of `values`, `from`/`to`/`n` or `distribution`".into(),
        ));
    }
    if let Some(values) = &a.values {
        if values.is_empty() {
            return Err(("values", "must list at least one value".into()));
        }
        if let Some(v) = values.iter().find(|v| !v.is_finite()) {
            return Err(("values", format!("must be finite numbers, got {v}")));
        }
        return Ok(Axis::Values(values.clone()));
    }
    if let Some(d) = a.distribution {
        if !sampled {
            return Err((
                "distribution",
                "a distribution needs `samples = N` (a grid takes listed values)".into(),
            ));
        }
        return Ok(match d {
            Distribution::Uniform => {
                let (low, high) = (finite("low", a.low)?, finite("high", a.high)?);
                if high <= low {
                    return Err(("high", format!("must exceed low = {low}, got {high}")));
                }
                Axis::Uniform { low, high }
            }
            Distribution::Normal => {
                let sd = finite("sd", a.sd)?;
                if sd <= 0.0 {
                    return Err(("sd", format!("must be > 0, got {sd}")));
                }
                Axis::Normal {
                    mean: finite("mean", a.mean)?,
                    sd,
                }
            }
            Distribution::LogNormal => {
                let sigma = finite("sigma", a.sigma)?;
                if sigma <= 0.0 {
                    return Err(("sigma", format!("must be > 0, got {sigma}")));
                }
                Axis::LogNormal {
                    mu: finite("mu", a.mu)?,
                    sigma,
                }
            }
        });
    }
    let (from, to) = (finite("from", a.from)?, finite("to", a.to)?);
    let n = a.n.ok_or(("n", "is missing".to_string()))?;
    if n == 0 {
        return Err(("n", "must be at least 1".into()));
    }
    let log = matches!(a.scale, Some(Scale::Log));
    if log && (from <= 0.0 || to <= 0.0) {
        return Err(("scale", "a log scale needs from and to > 0".into()));
    }
    let at = |k: usize| {
        let t = if n == 1 {
            0.0
        } else {
            k as f64 / (n - 1) as f64
        };
        if log {
            (from.ln() + t * (to.ln() - from.ln())).exp()
        } else {
            from + t * (to - from)
        }
    };
    Ok(Axis::Values((0..n).map(at).collect()))
}

/// The value of `axis` at probability `u` in (0, 1).
fn quantile(axis: &Axis, u: f64) -> f64 {
    match axis {
        Axis::Values(v) => v[((u * v.len() as f64) as usize).min(v.len() - 1)],
        Axis::Uniform { low, high } => low + u * (high - low),
        Axis::Normal { mean, sd } => mean + sd * normal_quantile(u),
        Axis::LogNormal { mu, sigma } => (mu + sigma * normal_quantile(u)).exp(),
    }
}

/// Φ⁻¹(p) by P. J. Acklam's rational approximation (relative error below 1.2e-9),
/// as given in Wichura's and Acklam's notes ("An algorithm for computing the inverse
/// normal cumulative distribution function", 2003).
fn normal_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969_683_028_665_376e1,
        2.209_460_984_245_205e2,
        -2.759_285_104_469_687e2,
        1.383_577_518_672_69e2,
        -3.066_479_806_614_716e1,
        2.506_628_277_459_239,
    ];
    const B: [f64; 5] = [
        -5.447_609_879_822_406e1,
        1.615_858_368_580_409e2,
        -1.556_989_798_598_866e2,
        6.680_131_188_771_972e1,
        -1.328_068_155_288_572e1,
    ];
    const C: [f64; 6] = [
        -7.784_894_002_430_293e-3,
        -3.223_964_580_411_365e-1,
        -2.400_758_277_161_838,
        -2.549_732_539_343_734,
        4.374_664_141_464_968,
        2.938_163_982_698_783,
    ];
    const D: [f64; 4] = [
        7.784_695_709_041_462e-3,
        3.224_671_290_700_398e-1,
        2.445_134_137_142_996,
        3.754_408_661_907_416,
    ];
    let tail = |q: f64| {
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    if p < 0.02425 {
        tail((-2.0 * p.ln()).sqrt())
    } else if p > 1.0 - 0.02425 {
        -tail((-2.0 * (1.0 - p).ln()).sqrt())
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    }
}

/// SplitMix64 (Steele, Lea & Flood 2014): a small, fast generator, enough for
/// sampling designs, and the same on every machine.
struct SplitMix64(u64);

impl SplitMix64 {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in (0, 1), never 0 or 1.
    fn unit(&mut self) -> f64 {
        ((self.next() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
}

/// FNV-1a over the JSON of what the results depend on, as hex.
fn fingerprint(
    base: &Scene,
    axes: &[(String, Axis)],
    design: Design,
    compute: &[Quantity],
) -> String {
    let text = format!(
        "{}|{axes:?}|{design:?}|{compute:?}",
        serde_json::to_string(base).unwrap_or_default()
    );
    let hash = text.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    });
    format!("{hash:016x}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_normal_quantile_matches_known_values() {
        // Φ⁻¹ at 0.5, 0.975 (1.959964), 0.999 (3.090232) and 0.01 (−2.326348).
        for (p, z) in [
            (0.5, 0.0),
            (0.975, 1.959_963_985),
            (0.999, 3.090_232_306),
            (0.01, -2.326_347_874),
        ] {
            assert!(
                (normal_quantile(p) - z).abs() < 1e-8,
                "{p}: {}",
                normal_quantile(p)
            );
        }
    }
}
