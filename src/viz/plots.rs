//! Time series at full simulation rate, buffered per run and sent in columns.

use rerun::{RecordingStream, Scalars, TimeColumn};

use crate::scene::Mode;
use crate::sim::{LiveStats, Sample};

/// Samples gathered before a batch goes out, at most: every batch is a chunk of the
/// recording, and each chunk costs memory until the file's footer is written, so a
/// run at full speed sends few, large ones (a file-only recording sends its batches
/// when it waits for its writer, see `viz::log_session`).
pub const BATCH: usize = 32768;
/// A batch to a viewer goes out after this much wall time at the latest, so that the
/// plots follow the run closely.
pub const BATCH_WALL: std::time::Duration = std::time::Duration::from_millis(100);

/// One plotted quantity: entity name, legend with unit, and its value in a sample.
pub struct Quantity {
    pub name: &'static str,
    pub legend: &'static str,
    pub value: fn(&Sample) -> f64,
}

/// Everything plotted for each run, in the order of the layout.
pub const QUANTITIES: [Quantity; 8] = [
    Quantity {
        name: "z_rel",
        legend: "wheel − workpiece, z (µm)",
        value: |s| s.z_rel_m * 1e6,
    },
    Quantity {
        name: "x_rel",
        legend: "wheel − workpiece, x (µm)",
        value: |s| s.x_rel_m * 1e6,
    },
    Quantity {
        name: "wheel_z",
        legend: "wheel at the contact z3 (µm)",
        value: |s| s.z3_m * 1e6,
    },
    Quantity {
        name: "workpiece_z",
        legend: "workpiece at the contact (µm)",
        value: |s| s.z_work_m * 1e6,
    },
    Quantity {
        name: "f_n",
        legend: "normal force F_n (N)",
        value: |s| s.f_n_n,
    },
    Quantity {
        name: "f_t",
        legend: "tangential force F_t (N)",
        value: |s| s.f_t_n,
    },
    Quantity {
        name: "depth",
        legend: "actual depth of cut (µm)",
        value: |s| s.depth_m * 1e6,
    },
    Quantity {
        name: "v_w",
        legend: "workpiece speed (m/min)",
        value: |s| s.v_w_m_per_s * 60.0,
    },
];

/// Derived series: the running mean of F_n, and in compare mode the running β.
pub const MEAN_FN: &str = "mean_f_n";
pub const BETA: &str = "beta";

/// Entity path of a plotted series of one run.
pub fn path(name: &str, mode: Mode) -> String {
    format!("plots/{name}/{}", mode.name())
}

/// Buffered series of one run.
pub struct Series {
    mode: Mode,
    times: Vec<f64>,
    values: Vec<Vec<f64>>,
    mean: Vec<f64>,
    beta_times: Vec<f64>,
    beta: Vec<f64>,
    /// When the last batch went out.
    flushed: std::time::Instant,
    /// Whether a viewer watches: then a batch also goes out after [`BATCH_WALL`].
    watched: bool,
}

impl Series {
    pub fn new(mode: Mode, watched: bool) -> Self {
        Self {
            mode,
            times: Vec::with_capacity(BATCH),
            values: QUANTITIES
                .iter()
                .map(|_| Vec::with_capacity(BATCH))
                .collect(),
            mean: Vec::with_capacity(BATCH),
            beta_times: Vec::new(),
            beta: Vec::new(),
            flushed: std::time::Instant::now(),
            watched,
        }
    }

    /// Whether a batch is due: [`BATCH`] samples, or, with a viewer, [`BATCH_WALL`]
    /// since the last.
    pub fn due(&self) -> bool {
        self.times.len() >= BATCH || (self.watched && self.flushed.elapsed() >= BATCH_WALL)
    }

    /// Buffers a sample and the stream's live figures at it.
    pub fn push(&mut self, s: &Sample, stats: &LiveStats) {
        self.times.push(s.t_s);
        for (q, v) in QUANTITIES.iter().zip(&mut self.values) {
            v.push((q.value)(s));
        }
        self.mean.push(stats.mean_fn_n);
        if let Some(beta) = stats.beta {
            self.beta_times.push(s.t_s);
            self.beta.push(beta);
        }
    }

    pub fn flush(&mut self, rec: &RecordingStream) -> Result<(), rerun::RecordingStreamError> {
        self.flushed = std::time::Instant::now();
        if !self.times.is_empty() {
            let time = || TimeColumn::new_duration_secs("sim_time", self.times.iter().copied());
            for (q, v) in QUANTITIES.iter().zip(&mut self.values) {
                let column = Scalars::new(std::mem::take(v)).columns_of_unit_batches()?;
                rec.send_columns(path(q.name, self.mode), [time()], column)?;
            }
            let column = Scalars::new(std::mem::take(&mut self.mean)).columns_of_unit_batches()?;
            rec.send_columns(path(MEAN_FN, self.mode), [time()], column)?;
            self.times.clear();
        }
        if !self.beta.is_empty() {
            let time =
                TimeColumn::new_duration_secs("sim_time", std::mem::take(&mut self.beta_times));
            let column = Scalars::new(std::mem::take(&mut self.beta)).columns_of_unit_batches()?;
            rec.send_columns(format!("plots/{BETA}"), [time], column)?;
        }
        Ok(())
    }
}
