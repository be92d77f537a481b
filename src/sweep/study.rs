//! Running a plan's points in shards, with results in Parquet: shard I of N takes
//! the points whose index is I modulo N (disjoint, and together the whole plan),
//! runs them on all cores in chunks, and writes each chunk as a Parquet part file
//! as soon as it is done, so that a killed or pre-empted shard re-run does only what
//! is missing. A failed point is a row with its error; the sweep goes on.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, OnceLock, PoisonError};

use arrow_array::builder::{Float64Builder, ListBuilder, StringBuilder, UInt64Builder};
use arrow_array::{
    Array, ArrayRef, Float64Array, ListArray, RecordBatch, StringArray, UInt64Array,
};
use arrow_schema::{DataType, Field, Schema};
use thiserror::Error;

use super::plan::{Plan, Point, Quantity};
use crate::analysis::stability;
use crate::jobs::{Job, run_jobs};
use crate::scene::Mode;
use crate::sim::{Progress, RunMetrics};

/// Points per core run between two part files: a killed shard loses at most this
/// much work per core.
const CHUNK_PER_CORE: usize = 16;

/// The result columns, in order (all nullable: a quantity not asked for, or a failed
/// point, is null).
pub const RESULT_COLUMNS: [&str; 14] = [
    "mean_fn_n",
    "mean_ft_n",
    "actual_depth_um",
    "material_removed_mm3",
    "g_ratio",
    "final_pass_rms_z_um",
    "final_pass_dominant_frequency_hz",
    "beta",
    "gain_per_pass",
    "chatter_frequency_hz",
    "margin",
    "final_pass_chatter_hz",
    "final_pass_chatter_line_um",
    "final_pass_unexplained_hz",
];

/// One point's row.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    pub point: u64,
    /// One value per axis.
    pub values: Vec<f64>,
    /// [`RESULT_COLUMNS`], in order.
    pub results: [Option<f64>; RESULT_COLUMNS.len()],
    pub pass_rms_z_um: Option<Vec<f64>>,
    pub wall_s: f64,
    /// Why the point failed.
    pub error: Option<String>,
}

/// Which part of a plan a run takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// 0 ≤ index < count.
    pub index: usize,
    pub count: usize,
}

impl Shard {
    pub const WHOLE: Shard = Shard { index: 0, count: 1 };

    /// `I/N` with 0 ≤ I < N.
    pub fn parse(text: &str) -> Result<Self, StudyError> {
        let bad = || StudyError::Shard(text.to_string());
        let (i, n) = text.split_once('/').ok_or_else(bad)?;
        let (index, count) = (
            i.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        Self::new(index, count).ok_or_else(bad)
    }

    fn new(index: usize, count: usize) -> Option<Self> {
        (count > 0 && index < count).then_some(Self { index, count })
    }

    /// The shard a batch system gives this task: Slurm's array variables
    /// (`SLURM_ARRAY_TASK_ID` from `SLURM_ARRAY_TASK_MIN`, of
    /// `SLURM_ARRAY_TASK_COUNT`), or a Kubernetes Indexed Job's
    /// `JOB_COMPLETION_INDEX` with `VIBROGRIND_SHARD_COUNT`. `env` looks a variable up.
    pub fn from_env(env: impl Fn(&str) -> Option<String>) -> Result<Option<Self>, StudyError> {
        let num = |k: &str| -> Result<Option<usize>, StudyError> {
            env(k)
                .map(|v| {
                    v.trim()
                        .parse()
                        .map_err(|_| StudyError::Env(format!("{k}={v}")))
                })
                .transpose()
        };
        let (id, count) = match (num("SLURM_ARRAY_TASK_ID")?, num("SLURM_ARRAY_TASK_COUNT")?) {
            (Some(id), Some(count)) => (
                id - num("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0).min(id),
                count,
            ),
            _ => match (num("JOB_COMPLETION_INDEX")?, num("VIBROGRIND_SHARD_COUNT")?) {
                (Some(id), Some(count)) => (id, count),
                (Some(_), None) => {
                    return Err(StudyError::Env(
                        "JOB_COMPLETION_INDEX is set but VIBROGRIND_SHARD_COUNT (the job's completions) is not".into(),
                    ));
                }
                _ => return Ok(None),
            },
        };
        Self::new(id, count)
            .map(Some)
            .ok_or_else(|| StudyError::Env(format!("task {id} of {count}")))
    }

    pub fn takes(&self, point: &Point) -> bool {
        point.index % self.count == self.index
    }
}

#[derive(Debug, Error)]
pub enum StudyError {
    #[error("--shard `{0}` must be I/N with 0 <= I < N")]
    Shard(String),
    #[error("the batch system's shard is not usable: {0}")]
    Env(String),
    #[error("{path}: {cause}", path = .path.display())]
    Io {
        path: PathBuf,
        cause: std::io::Error,
    },
    #[error("{path}: not a vibrogrind sweep table ({cause})", path = .path.display())]
    Parquet { path: PathBuf, cause: String },
    #[error(
        "{dir} holds results of another plan ({theirs}, this one is {ours}): give this plan its own --out folder",
        dir = .dir.display()
    )]
    OtherPlan {
        dir: PathBuf,
        theirs: String,
        ours: String,
    },
    #[error("{dir}: no results yet (no part files in {dir}/parts)", dir = .dir.display())]
    Empty { dir: PathBuf },
    #[error("{dir}: the sweep is incomplete: {missing} of {total} points missing ({list}); re-run the shards that hold them", dir = .dir.display())]
    Missing {
        dir: PathBuf,
        missing: usize,
        total: usize,
        list: String,
    },
    #[error("{dir}: points {list} are there more than once (a shard of another split?)", dir = .dir.display())]
    Duplicate { dir: PathBuf, list: String },
    #[error("no column `{0}` in the table (columns: {1})")]
    Column(String, String),
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> StudyError + '_ {
    move |cause| StudyError::Io {
        path: path.to_path_buf(),
        cause,
    }
}

/// What a shard run did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShardRun {
    /// The shard's points, those found already done, those run now, and how many of
    /// them failed.
    pub points: usize,
    pub already_done: usize,
    pub ran: usize,
    pub failed: usize,
    /// Wall time of the points run, summed (the simulation and analyses themselves).
    pub point_wall_s: f64,
}

/// The folder of the part files.
fn parts_dir(out: &Path) -> PathBuf {
    out.join("parts")
}

/// Runs the points of `shard` that `out` does not hold yet. `progress` hears
/// (points done, points to do).
pub fn run_shard(
    plan: &Plan,
    shard: Shard,
    out: &Path,
    progress: Option<&Progress>,
) -> Result<ShardRun, StudyError> {
    let parts = parts_dir(out);
    std::fs::create_dir_all(&parts).map_err(io(&parts))?;
    let existing = read_parts(out)?;
    if let Some(theirs) = existing
        .iter()
        .map(|t| &t.fingerprint)
        .find(|f| **f != plan.fingerprint)
    {
        return Err(StudyError::OtherPlan {
            dir: out.to_path_buf(),
            theirs: theirs.clone(),
            ours: plan.fingerprint.clone(),
        });
    }
    let done: std::collections::HashSet<u64> = existing
        .iter()
        .flat_map(|t| t.rows.iter().map(|r| r.point))
        .collect();
    let mine: Vec<Point> = plan
        .points()
        .into_iter()
        .filter(|p| shard.takes(p))
        .collect();
    let todo: Vec<Point> = mine
        .iter()
        .filter(|p| !done.contains(&(p.index as u64)))
        .cloned()
        .collect();
    let twins = Twins::default();
    let chunk = CHUNK_PER_CORE * rayon::current_num_threads().max(1);
    let first_part = next_part_number(&parts, shard)?;
    let mut run = ShardRun {
        points: mine.len(),
        already_done: mine.len() - todo.len(),
        ran: 0,
        failed: 0,
        point_wall_s: 0.0,
    };
    for (part, batch) in (first_part..).zip(todo.chunks(chunk)) {
        let base = run.ran;
        let offset = Progress::new({
            let progress = progress.cloned();
            let total = todo.len() as f64;
            move |done, _| {
                if let Some(p) = &progress {
                    p.report(base as f64 + done, total);
                }
            }
        });
        let rows = evaluate_with(plan, batch, &twins, Some(&offset));
        run.ran += rows.len();
        run.failed += rows.iter().filter(|r| r.error.is_some()).count();
        run.point_wall_s += rows.iter().map(|r| r.wall_s).sum::<f64>();
        let table = Table {
            axes: plan.paths().iter().map(ToString::to_string).collect(),
            fingerprint: plan.fingerprint.clone(),
            plan_points: plan.points_len() as u64,
            rows,
        };
        let file = parts.join(format!(
            "shard-{:05}-of-{:05}.part-{part:05}.parquet",
            shard.index, shard.count
        ));
        table.write(&file)?;
    }
    Ok(run)
}

/// Evaluates `points` of `plan` on all cores and gives their rows in the points'
/// order, writing nothing: what a shard writes, and what the report's β map shows.
pub fn evaluate_points(plan: &Plan, points: &[Point], progress: Option<&Progress>) -> Vec<Row> {
    evaluate_with(plan, points, &Twins::default(), progress)
}

fn evaluate_with(
    plan: &Plan,
    points: &[Point],
    twins: &Twins,
    progress: Option<&Progress>,
) -> Vec<Row> {
    run_jobs(points, progress, |p| evaluate(plan, p, twins))
        .into_iter()
        .map(|f| Row {
            wall_s: f.wall_s,
            ..f.result
        })
        .collect()
}

fn next_part_number(parts: &Path, shard: Shard) -> Result<usize, StudyError> {
    let prefix = format!("shard-{:05}-of-{:05}.part-", shard.index, shard.count);
    let mut next = 0;
    for entry in std::fs::read_dir(parts).map_err(io(parts))? {
        let name = entry
            .map_err(io(parts))?
            .file_name()
            .to_string_lossy()
            .into_owned();
        if let Some(n) = name
            .strip_prefix(&prefix)
            .and_then(|r| r.strip_suffix(".parquet"))
            .and_then(|n| n.parse::<usize>().ok())
        {
            next = next.max(n + 1);
        }
    }
    Ok(next)
}

/// The conventional twins of β, run once per distinct twin scene: a conventional run
/// without events never uses the exciter (its force is zero in that mode,
/// model/mod.rs), so twins that differ only in the exciter's settings are one run.
#[derive(Default)]
struct Twins(Mutex<HashMap<String, Arc<TwinRun>>>);

/// A conventional twin's metrics, run by the first point that needs them.
type TwinRun = OnceLock<Result<RunMetrics, String>>;

impl Twins {
    fn get(&self, plan: &Plan, scene: &crate::scene::Scene) -> Result<RunMetrics, String> {
        let mut twin = scene.with_mode(Mode::Conventional);
        if twin.events.is_empty() {
            twin.exciter = plan.base.exciter.clone();
        }
        let key = serde_json::to_string(&twin).unwrap_or_default();
        let cell = Arc::clone(
            self.0
                .lock()
                .unwrap_or_else(PoisonError::into_inner)
                .entry(key)
                .or_default(),
        );
        cell.get_or_init(|| {
            Job::metrics(twin, Mode::Conventional)
                .run()
                .map(|r| r.metrics)
                .map_err(|e| format!("the conventional twin: {e}"))
        })
        .clone()
    }
}

/// One point: its scene, the run and the analyses asked for.
fn evaluate(plan: &Plan, point: &Point, twins: &Twins) -> Row {
    let mut row = Row {
        point: point.index as u64,
        values: point.values.clone(),
        results: [None; RESULT_COLUMNS.len()],
        pass_rms_z_um: None,
        wall_s: 0.0,
        error: None,
    };
    if let Err(e) = fill(plan, point, twins, &mut row) {
        row.results = [None; RESULT_COLUMNS.len()];
        row.pass_rms_z_um = None;
        row.error = Some(e);
    }
    row
}

fn fill(plan: &Plan, point: &Point, twins: &Twins, row: &mut Row) -> Result<(), String> {
    let scene = plan.scene(point).map_err(|e| e.to_string())?;
    let wants = |q| plan.compute.contains(&q);
    let runs = [
        Quantity::Metrics,
        Quantity::PassRms,
        Quantity::Beta,
        Quantity::Chatter,
    ];
    if runs.into_iter().any(wants) {
        // The chatter needs each pass's report (its spectra and its analysis); the
        // metrics come with it, from the same run.
        let m = if wants(Quantity::Chatter) {
            let mut run = crate::session::reports(&scene, &[scene.mode], false, None, |_, _| {})
                .map_err(|e| e.to_string())?
                .runs
                .remove(0);
            if let Some(last) = run.passes.pop() {
                row.results[11] = last.root().map(|r| r.chatter_frequency_hz);
                row.results[12] = last.chatter.map(|c| c.amplitude_um);
                row.results[13] = last.remark.as_ref().and(last.metrics.dominant_frequency_hz);
            }
            run.metrics
        } else {
            Job::metrics(scene.clone(), scene.mode)
                .run()
                .map_err(|e| e.to_string())?
                .metrics
        };
        if wants(Quantity::Metrics) {
            row.results[0] = Some(m.mean_fn_n);
            row.results[1] = Some(m.mean_ft_n);
            row.results[2] = Some(m.actual_depth_um);
            row.results[3] = Some(m.material_removed_mm3);
            row.results[4] = m.g_ratio;
            row.results[5] = Some(m.final_rms_z_um()).filter(|v| v.is_finite());
            row.results[6] = m.final_pass().and_then(|p| p.dominant_frequency_hz);
        }
        if wants(Quantity::PassRms) {
            row.pass_rms_z_um = Some(m.passes.iter().map(|p| p.rms_z_rel_um).collect());
        }
        if wants(Quantity::Beta) {
            row.results[7] = Some(m.beta_against(&twins.get(plan, &scene)?));
        }
    }
    if wants(Quantity::Gain) {
        let s = stability::analyse(&scene, &stability::Options::default())
            .map_err(|e| e.to_string())?;
        row.results[8] = Some(s.gain_per_pass);
        row.results[9] = Some(s.chatter_frequency_hz);
        row.results[10] = s.margin;
    }
    Ok(())
}

/// Rows with the columns that name them.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// The axes' parameter paths.
    pub axes: Vec<String>,
    pub fingerprint: String,
    /// Points in the whole plan.
    pub plan_points: u64,
    pub rows: Vec<Row>,
}

impl Table {
    fn schema(&self) -> Schema {
        let mut fields = vec![Field::new("point", DataType::UInt64, false)];
        fields.extend(
            self.axes
                .iter()
                .map(|a| Field::new(a, DataType::Float64, false)),
        );
        fields.extend(
            RESULT_COLUMNS
                .iter()
                .map(|c| Field::new(*c, DataType::Float64, true)),
        );
        fields.push(Field::new(
            "pass_rms_z_um",
            DataType::List(Arc::new(Field::new("item", DataType::Float64, true))),
            true,
        ));
        fields.push(Field::new("wall_s", DataType::Float64, false));
        fields.push(Field::new("status", DataType::Utf8, false));
        fields.push(Field::new("error", DataType::Utf8, true));
        fields.push(Field::new("plan", DataType::Utf8, false));
        fields.push(Field::new("plan_points", DataType::UInt64, false));
        Schema::new(fields)
    }

    /// Writes the table as Parquet, atomically (a `.tmp` file renamed), so that a
    /// killed run leaves no half file that a resume would trust.
    pub fn write(&self, file: &Path) -> Result<(), StudyError> {
        let bad = |cause: String| StudyError::Parquet {
            path: file.to_path_buf(),
            cause,
        };
        let schema = Arc::new(self.schema());
        let mut columns: Vec<ArrayRef> = vec![Arc::new(UInt64Array::from_iter_values(
            self.rows.iter().map(|r| r.point),
        ))];
        for k in 0..self.axes.len() {
            columns.push(Arc::new(Float64Array::from_iter_values(
                self.rows.iter().map(|r| r.values[k]),
            )));
        }
        for k in 0..RESULT_COLUMNS.len() {
            columns.push(Arc::new(Float64Array::from_iter(
                self.rows.iter().map(|r| r.results[k]),
            )));
        }
        let mut lists = ListBuilder::new(Float64Builder::new());
        for r in &self.rows {
            match &r.pass_rms_z_um {
                Some(v) => {
                    lists.values().append_slice(v);
                    lists.append(true);
                }
                None => lists.append(false),
            }
        }
        columns.push(Arc::new(lists.finish()));
        columns.push(Arc::new(Float64Array::from_iter_values(
            self.rows.iter().map(|r| r.wall_s),
        )));
        let mut status = StringBuilder::new();
        let mut error = StringBuilder::new();
        let mut plan = StringBuilder::new();
        for r in &self.rows {
            status.append_value(if r.error.is_some() { "failed" } else { "ok" });
            error.append_option(r.error.as_deref());
            plan.append_value(&self.fingerprint);
        }
        columns.push(Arc::new(status.finish()));
        columns.push(Arc::new(error.finish()));
        columns.push(Arc::new(plan.finish()));
        let mut total = UInt64Builder::new();
        for _ in &self.rows {
            total.append_value(self.plan_points);
        }
        columns.push(Arc::new(total.finish()));
        let batch =
            RecordBatch::try_new(Arc::clone(&schema), columns).map_err(|e| bad(e.to_string()))?;
        let tmp = file.with_extension("parquet.tmp");
        let handle = std::fs::File::create(&tmp).map_err(io(&tmp))?;
        let mut writer = parquet::arrow::ArrowWriter::try_new(handle, schema, None)
            .map_err(|e| bad(e.to_string()))?;
        writer.write(&batch).map_err(|e| bad(e.to_string()))?;
        writer.close().map_err(|e| bad(e.to_string()))?;
        std::fs::rename(&tmp, file).map_err(io(file))
    }

    /// Reads a table written by [`Table::write`].
    pub fn read(file: &Path) -> Result<Self, StudyError> {
        let bad = |cause: String| StudyError::Parquet {
            path: file.to_path_buf(),
            cause,
        };
        let handle = std::fs::File::open(file).map_err(io(file))?;
        let reader = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(handle)
            .map_err(|e| bad(e.to_string()))?
            .build()
            .map_err(|e| bad(e.to_string()))?;
        let mut table: Option<Table> = None;
        for batch in reader {
            let batch = batch.map_err(|e| bad(e.to_string()))?;
            let schema = batch.schema();
            let names: Vec<&str> = schema.fields().iter().map(|f| f.name().as_str()).collect();
            let first_result = names
                .iter()
                .position(|n| *n == RESULT_COLUMNS[0])
                .ok_or_else(|| bad("no result columns".into()))?;
            let axes: Vec<String> = names[1..first_result]
                .iter()
                .map(ToString::to_string)
                .collect();
            let point: UInt64Array = column(&batch, "point").map_err(&bad)?;
            let values: Vec<Float64Array> = axes
                .iter()
                .map(|a| column(&batch, a))
                .collect::<Result<_, _>>()
                .map_err(&bad)?;
            let results: Vec<Float64Array> = RESULT_COLUMNS
                .iter()
                .map(|c| column(&batch, c))
                .collect::<Result<_, _>>()
                .map_err(&bad)?;
            let lists: ListArray = column(&batch, "pass_rms_z_um").map_err(&bad)?;
            let (wall, error, plan, total): (Float64Array, StringArray, StringArray, UInt64Array) = (
                column(&batch, "wall_s").map_err(&bad)?,
                column(&batch, "error").map_err(&bad)?,
                column(&batch, "plan").map_err(&bad)?,
                column(&batch, "plan_points").map_err(&bad)?,
            );
            let t = table.get_or_insert_with(|| Table {
                axes: axes.clone(),
                fingerprint: if plan.is_empty() {
                    String::new()
                } else {
                    plan.value(0).to_string()
                },
                plan_points: if total.is_empty() { 0 } else { total.value(0) },
                rows: Vec::new(),
            });
            for i in 0..batch.num_rows() {
                let opt = |a: &Float64Array| (!a.is_null(i)).then(|| a.value(i));
                let mut res = [None; RESULT_COLUMNS.len()];
                for (k, a) in results.iter().enumerate() {
                    res[k] = opt(a);
                }
                let pass_rms = (!lists.is_null(i)).then(|| {
                    let v = lists.value(i);
                    v.as_any()
                        .downcast_ref::<Float64Array>()
                        .map(|a| a.values().to_vec())
                        .unwrap_or_default()
                });
                t.rows.push(Row {
                    point: point.value(i),
                    values: values.iter().map(|a| a.value(i)).collect(),
                    results: res,
                    pass_rms_z_um: pass_rms,
                    wall_s: wall.value(i),
                    error: (!error.is_null(i)).then(|| error.value(i).to_string()),
                });
            }
        }
        table.ok_or_else(|| bad("holds no rows".into()))
    }

    /// The values of a column (an axis or a result), by name.
    pub fn column(&self, name: &str) -> Result<Vec<Option<f64>>, StudyError> {
        if let Some(k) = self.axes.iter().position(|a| a == name) {
            return Ok(self.rows.iter().map(|r| Some(r.values[k])).collect());
        }
        if let Some(k) = RESULT_COLUMNS.iter().position(|c| *c == name) {
            return Ok(self.rows.iter().map(|r| r.results[k]).collect());
        }
        Err(StudyError::Column(
            name.to_string(),
            self.axes
                .iter()
                .map(String::as_str)
                .chain(RESULT_COLUMNS)
                .collect::<Vec<_>>()
                .join(", "),
        ))
    }

    /// The table as CSV: the per-pass RMS as `a;b;c`, a missing value empty.
    pub fn to_csv(&self) -> String {
        let mut out = String::from("point");
        for a in &self.axes {
            out.push_str(&format!(",{a}"));
        }
        for c in RESULT_COLUMNS {
            out.push_str(&format!(",{c}"));
        }
        out.push_str(",pass_rms_z_um,wall_s,status,error\n");
        for r in &self.rows {
            out.push_str(&r.point.to_string());
            for v in &r.values {
                out.push_str(&format!(",{v}"));
            }
            for v in &r.results {
                out.push(',');
                if let Some(v) = v {
                    out.push_str(&v.to_string());
                }
            }
            out.push(',');
            if let Some(v) = &r.pass_rms_z_um {
                out.push_str(
                    &v.iter()
                        .map(ToString::to_string)
                        .collect::<Vec<_>>()
                        .join(";"),
                );
            }
            let status = if r.error.is_some() { "failed" } else { "ok" };
            let error = r.error.as_deref().unwrap_or_default().replace('"', "'");
            out.push_str(&format!(",{},{status},\"{error}\"\n", r.wall_s));
        }
        out
    }
}

/// The column `name` of `batch` as the array type `T`, or what is wrong with it.
fn column<T: Array + Clone + 'static>(batch: &RecordBatch, name: &str) -> Result<T, String> {
    batch
        .column_by_name(name)
        .ok_or_else(|| format!("no column `{name}`"))?
        .as_any()
        .downcast_ref::<T>()
        .cloned()
        .ok_or_else(|| format!("`{name}` is not a column of {}", std::any::type_name::<T>()))
}

/// Every part file in `out`, in name order.
fn read_parts(out: &Path) -> Result<Vec<Table>, StudyError> {
    let parts = parts_dir(out);
    if !parts.is_dir() {
        return Ok(Vec::new());
    }
    let mut files: Vec<PathBuf> = std::fs::read_dir(&parts)
        .map_err(io(&parts))?
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "parquet"))
        .collect();
    files.sort();
    files.iter().map(|f| Table::read(f)).collect()
}

/// Combines the part files of `out` into one table in point order, checking that
/// every point of the plan is there exactly once.
pub fn merge(out: &Path) -> Result<Table, StudyError> {
    let tables = read_parts(out)?;
    let Some(first) = tables.first() else {
        return Err(StudyError::Empty {
            dir: out.to_path_buf(),
        });
    };
    if let Some(other) = tables.iter().find(|t| t.fingerprint != first.fingerprint) {
        return Err(StudyError::OtherPlan {
            dir: out.to_path_buf(),
            theirs: other.fingerprint.clone(),
            ours: first.fingerprint.clone(),
        });
    }
    let mut merged = Table {
        axes: first.axes.clone(),
        fingerprint: first.fingerprint.clone(),
        plan_points: first.plan_points,
        rows: tables.into_iter().flat_map(|t| t.rows).collect(),
    };
    merged.rows.sort_by_key(|r| r.point);
    let mut count: BTreeMap<u64, usize> = BTreeMap::new();
    for r in &merged.rows {
        *count.entry(r.point).or_default() += 1;
    }
    let twice: Vec<u64> = count
        .iter()
        .filter(|(_, n)| **n > 1)
        .map(|(p, _)| *p)
        .collect();
    if !twice.is_empty() {
        return Err(StudyError::Duplicate {
            dir: out.to_path_buf(),
            list: ranges(&twice),
        });
    }
    let missing: Vec<u64> = (0..merged.plan_points)
        .filter(|p| !count.contains_key(p))
        .collect();
    if !missing.is_empty() {
        return Err(StudyError::Missing {
            dir: out.to_path_buf(),
            missing: missing.len(),
            total: merged.plan_points as usize,
            list: ranges(&missing),
        });
    }
    Ok(merged)
}

/// Sorted point numbers as `0-4, 9, 12-13`, at most 20 ranges.
fn ranges(points: &[u64]) -> String {
    let mut out: Vec<String> = Vec::new();
    let mut i = 0;
    while i < points.len() {
        let start = points[i];
        while i + 1 < points.len() && points[i + 1] == points[i] + 1 {
            i += 1;
        }
        out.push(if points[i] == start {
            start.to_string()
        } else {
            format!("{start}-{}", points[i])
        });
        i += 1;
    }
    if out.len() > 20 {
        let more = out.len() - 20;
        out.truncate(20);
        out.push(format!("and {more} more ranges"));
    }
    out.join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_are_compact() {
        assert_eq!(ranges(&[0, 1, 2, 5, 7, 8]), "0-2, 5, 7-8");
    }

    #[test]
    fn shards_come_from_slurm_or_kubernetes() {
        let env = |vars: &'static [(&'static str, &'static str)]| {
            move |k: &str| {
                vars.iter()
                    .find(|(n, _)| *n == k)
                    .map(|(_, v)| v.to_string())
            }
        };
        assert_eq!(Shard::from_env(env(&[])).unwrap(), None);
        assert_eq!(
            Shard::from_env(env(&[
                ("SLURM_ARRAY_TASK_ID", "3"),
                ("SLURM_ARRAY_TASK_COUNT", "4")
            ]))
            .unwrap(),
            Some(Shard { index: 3, count: 4 })
        );
        assert_eq!(
            Shard::from_env(env(&[
                ("SLURM_ARRAY_TASK_ID", "12"),
                ("SLURM_ARRAY_TASK_MIN", "10"),
                ("SLURM_ARRAY_TASK_COUNT", "4")
            ]))
            .unwrap(),
            Some(Shard { index: 2, count: 4 })
        );
        assert_eq!(
            Shard::from_env(env(&[
                ("JOB_COMPLETION_INDEX", "1"),
                ("VIBROGRIND_SHARD_COUNT", "2")
            ]))
            .unwrap(),
            Some(Shard { index: 1, count: 2 })
        );
        assert!(Shard::from_env(env(&[("JOB_COMPLETION_INDEX", "1")])).is_err());
        assert!(
            Shard::from_env(env(&[
                ("SLURM_ARRAY_TASK_ID", "4"),
                ("SLURM_ARRAY_TASK_COUNT", "4")
            ]))
            .is_err()
        );
        assert!(Shard::parse("4/4").is_err() && Shard::parse("x").is_err());
        assert_eq!(Shard::parse("1/3").unwrap(), Shard { index: 1, count: 3 });
    }
}
