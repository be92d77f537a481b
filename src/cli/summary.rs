//! `vibrogrind summary`: a headless run's metrics, as text, JSON or samples in CSV.

use std::path::PathBuf;

use anyhow::{Context, Result};

use vibrogrind::analysis::relief;
use vibrogrind::scene::{Mode, Scene};
use vibrogrind::session::{self, PassReport, Reports, RunReport};
use vibrogrind::sim::SampleFile;
use vibrogrind::sim::audio::ForceTrace;

use super::{Bar, ModeArg, Unit, load};

#[derive(clap::Args)]
pub(super) struct SummaryArgs {
    scene: PathBuf,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
    /// Run both modes and add the dynamic relief β (what a scene with
    /// `compare = true` does without it).
    #[arg(long, conflicts_with = "mode")]
    compare: bool,
    /// Run this mode alone, also for a scene with `compare = true`.
    #[arg(long, value_enum)]
    mode: Option<ModeArg>,
    /// Also write every sample of the run to this file: CSV, or Parquet when it
    /// ends in `.parquet` (the same columns and units).
    #[arg(long, conflicts_with = "compare")]
    samples: Option<PathBuf>,
    /// Also write the normal force's fluctuation as a WAV that plays in real time.
    #[arg(long, value_name = "FILE.wav", conflicts_with = "compare")]
    audio: Option<PathBuf>,
}

impl SummaryArgs {
    pub(super) fn run(&self) -> Result<()> {
        summary(self)
    }
}

fn summary(args: &SummaryArgs) -> Result<()> {
    let path = args.scene.as_path();
    let (json, samples) = (args.json, args.samples.as_deref());
    let scene = load(path)?;
    // A compare scene runs both modes, as in the viewer, unless one is asked for.
    let compare = args.compare || (scene.compare && args.mode.is_none());
    if compare && (samples.is_some() || args.audio.is_some()) {
        anyhow::bail!(
            "--samples and --audio write one run, and {} sets compare = true: choose the run with --mode conventional or --mode vibratory",
            path.display()
        );
    }
    let modes = match (compare, args.mode) {
        (true, _) => vec![Mode::Conventional, Mode::Vibratory],
        (false, Some(ModeArg::Conventional)) => vec![Mode::Conventional],
        (false, Some(ModeArg::Vibratory)) => vec![Mode::Vibratory],
        (false, None) => vec![scene.mode],
    };
    let mut out = samples.map(SampleFile::create).transpose()?;
    let mut trace = ForceTrace::default();
    let mut failure = None;
    let bar = Bar::new(Unit::SimulatedSeconds);
    // The same session a recording runs: the passes' reports, verdicts, chips and
    // captions are the figures the recording shows.
    let reports = session::reports(&scene, &modes, true, Some(bar.progress()), |_, s| {
        if args.audio.is_some() {
            trace.push(s.t_s, s.f_n_n, s.pass);
        }
        if let Some(out) = out.as_mut()
            && failure.is_none()
        {
            failure = out.push(s).err();
        }
    });
    bar.finish();
    let reports = reports?;
    if let Some(e) = failure {
        return Err(e.into());
    }
    if let Some(out) = out {
        out.finish()?;
    }
    let sounds = match &args.audio {
        Some(file) => super::write_audio(file, &scene, &[(modes[0], trace)])?,
        None => Vec::new(),
    };
    if json {
        let mut object = to_json(&scene, &reports)?;
        if !sounds.is_empty() {
            object["audio"] = serde_json::to_value(&sounds)?;
        }
        say!("{}", serde_json::to_string_pretty(&object)?)?;
        return Ok(());
    }
    say!("solver: {}", scene.solver.describe())?;
    for (k, run) in reports.runs.iter().enumerate() {
        if k > 0 {
            say!()?;
        }
        print_run(run)?;
    }
    if let [c, v] = reports.runs.as_slice() {
        let comparison = relief::Comparison::of(c.metrics.clone(), v.metrics.clone());
        say!()?;
        say!(
            "dynamic relief beta = {:.6} (mean F_n vibratory / conventional)",
            comparison.beta
        )?;
        let per_pass: Vec<String> = comparison
            .beta_per_pass
            .iter()
            .map(|b| format!("{b:.4}"))
            .collect();
        say!("beta per pass: {}", per_pass.join(", "))?;
    }
    Ok(())
}

/// A run's metrics with its passes' reports in place of their bare metrics.
fn run_json(run: &RunReport) -> Result<serde_json::Value> {
    let mut object = serde_json::to_value(&run.metrics)?;
    if let Some(map) = object.as_object_mut() {
        map.insert(
            "passes".into(),
            serde_json::Value::Array(run.passes.iter().map(PassReport::to_json).collect()),
        );
    }
    Ok(object)
}

/// The summary as one JSON object: the scene's own run (both runs, β and β per pass
/// beside it in a comparison), the control run of a scene with changes, the
/// captions with their times and the model options.
fn to_json(scene: &Scene, reports: &Reports) -> Result<serde_json::Value> {
    let own = reports
        .run(scene.mode)
        .or(reports.runs.first())
        .context("the session ran no mode")?;
    let mut object = run_json(own)?;
    let Some(map) = object.as_object_mut() else {
        return Ok(object);
    };
    if let [c, v] = reports.runs.as_slice() {
        let comparison = relief::Comparison::of(c.metrics.clone(), v.metrics.clone());
        map.insert("conventional".into(), run_json(c)?);
        map.insert("vibratory".into(), run_json(v)?);
        map.insert("beta".into(), serde_json::to_value(comparison.beta)?);
        map.insert(
            "beta_per_pass".into(),
            serde_json::to_value(&comparison.beta_per_pass)?,
        );
    }
    if let Some(control) = &reports.control {
        map.insert("control".into(), run_json(control)?);
    }
    if !reports.captions.is_empty() {
        let captions: Vec<serde_json::Value> = reports
            .captions
            .iter()
            .map(|(t_s, text)| serde_json::json!({ "t_s": t_s, "text": text }))
            .collect();
        map.insert("captions".into(), serde_json::Value::Array(captions));
    }
    map.insert(
        "model_options".into(),
        serde_json::to_value(scene.model_options())?,
    );
    map.insert("solver".into(), scene.solver.describe().into());
    Ok(object)
}

fn print_run(run: &RunReport) -> Result<()> {
    let m = &run.metrics;
    say!(
        "{} run: {:.3} s simulated in {} steps, {:.3} s wall",
        m.mode,
        m.sim_time_s,
        m.steps,
        m.wall_s
    )?;
    say!(
        "pass  set_um  actual_um  rms_z_rel_um  p2p_z_rel_um  mean_fn_n  mean_ft_n  dominant_hz  out_of_contact  verdict"
    )?;
    for r in &run.passes {
        let p = &r.metrics;
        let dominant = p
            .dominant_frequency_hz
            .map_or_else(|| "–".into(), |f| format!("{f:.2}"));
        say!(
            "{:>4}  {:>6.3}  {:>9.4}  {:>12.5}  {:>12.5}  {:>9.3}  {:>9.3}  {:>11}  {:>12.1} %  {}",
            p.pass,
            p.set_depth_um,
            p.actual_depth_um,
            p.rms_z_rel_um,
            p.p2p_z_rel_um,
            p.mean_fn_n,
            p.mean_ft_n,
            dominant,
            100.0 * p.out_of_contact_share,
            r.verdict.text()
        )?;
    }
    say!(
        "mean F_n = {:.3} N, mean F_t = {:.3} N; depth set {:.3} um, removed {:.4} um; material removed {:.4} mm3",
        m.mean_fn_n,
        m.mean_ft_n,
        m.set_depth_um,
        m.actual_depth_um,
        m.material_removed_mm3
    )?;
    match m.g_ratio {
        Some(g) => say!("wheel wear {:.3e} mm3, G-ratio {g:.2}", m.wheel_wear_mm3),
        None => say!("wheel wear 0 mm3 (no G-ratio)"),
    }?;
    Ok(())
}
