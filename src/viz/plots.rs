//! Time series, buffered per run and sent in columns, at [`PLOT_INTERVAL_S`]: five
//! thousand points per second draw the 630 Hz tilt mode with eight per period and
//! keep a compare recording under 10 MB per simulated second (tests/recording.rs);
//! the spectra and every figure come from the simulation's own samples.

use rerun::{RecordingStream, Scalars, TimeColumn};

use crate::scene::Mode;
use crate::session::LiveStats;
use crate::sim::Sample;

/// Samples gathered before a batch goes out, at most: every batch is a chunk of the
/// recording, and each chunk costs memory until the file's footer is written, so a
/// run at full speed sends few, large ones (a file-only recording sends its batches
/// when it waits for its writer, see `viz::log_session`).
pub const BATCH: usize = 32768;
/// A batch to a viewer goes out after this much wall time at the latest, so that the
/// plots follow the run closely.
pub const BATCH_WALL: std::time::Duration = std::time::Duration::from_millis(100);

/// The time between plotted points (the paper's step is half of it).
pub const PLOT_INTERVAL_S: f64 = 2e-4;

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

/// Derived series: the running mean of F_n, the relative z less its running mean
/// over the pass (the dynamic part, on its own axis), and in compare mode the running
/// β and the differences vibratory − conventional.
pub const MEAN_FN: &str = "mean_f_n";
pub const DYNAMIC_Z_REL: &str = "z_rel_dynamic";
pub const BETA: &str = "beta";
pub const DIFFERENCE: &str = "difference";
/// The quantities whose difference is plotted: name, legend, value.
pub const DIFFERENCES: [(&str, &str); 2] = [
    ("z_rel", "z_rel vibratory − conventional (µm)"),
    ("f_n", "F_n vibratory − conventional (N)"),
];

/// Entity path of a plotted series of one run.
pub fn path(name: &str, mode: Mode) -> String {
    run_path(name, mode.name())
}

/// The leaf of the control run's series, beside the modes'.
pub const CONTROL: &str = "control";

/// Entity path of a plotted series of a run by its leaf: a mode's name, or
/// [`CONTROL`].
pub fn run_path(name: &str, run: &str) -> String {
    format!("{}/{name}/{run}", super::paths::PLOTS)
}

/// Buffered series of one run.
pub struct Series {
    /// The run's leaf in the series' paths: its mode's name, or [`CONTROL`].
    run: &'static str,
    times: Vec<f64>,
    /// The time of the last plotted point, if any.
    last_t_s: Option<f64>,
    values: Vec<Vec<f64>>,
    mean: Vec<f64>,
    dynamic: Vec<f64>,
    beta_times: Vec<f64>,
    beta: Vec<f64>,
    /// When the last batch went out.
    flushed: std::time::Instant,
    /// Whether a viewer watches: then a batch also goes out after [`BATCH_WALL`].
    watched: bool,
}

impl Series {
    pub fn new(run: &'static str, watched: bool) -> Self {
        Self {
            run,
            times: Vec::with_capacity(BATCH),
            last_t_s: None,
            values: QUANTITIES
                .iter()
                .map(|_| Vec::with_capacity(BATCH))
                .collect(),
            mean: Vec::with_capacity(BATCH),
            dynamic: Vec::with_capacity(BATCH),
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

    /// Buffers a sample and the stream's live figures at it, if it is due: at least
    /// [`PLOT_INTERVAL_S`] after the last point (a restart, back in time, always is).
    /// Says whether it was plotted.
    pub fn push(&mut self, s: &Sample, stats: &LiveStats) -> bool {
        // The tolerance keeps every other step of 1e-4 s despite rounding in t.
        let due = self
            .last_t_s
            .is_none_or(|last| s.t_s < last || s.t_s - last >= PLOT_INTERVAL_S * (1.0 - 1e-6));
        if !due {
            return false;
        }
        self.last_t_s = Some(s.t_s);
        self.times.push(s.t_s);
        for (q, v) in QUANTITIES.iter().zip(&mut self.values) {
            v.push((q.value)(s));
        }
        self.mean.push(stats.mean_fn_n);
        self.dynamic
            .push((s.z_rel_m - stats.z_rel_pass_mean_m) * 1e6);
        if let Some(beta) = stats.beta {
            self.beta_times.push(s.t_s);
            self.beta.push(beta);
        }
        true
    }

    pub fn flush(&mut self, rec: &RecordingStream) -> Result<(), rerun::RecordingStreamError> {
        self.flushed = std::time::Instant::now();
        if !self.times.is_empty() {
            let time = || {
                TimeColumn::new_duration_secs(super::paths::TIMELINE, self.times.iter().copied())
            };
            for (q, v) in QUANTITIES.iter().zip(&mut self.values) {
                let column = Scalars::new(std::mem::take(v)).columns_of_unit_batches()?;
                rec.send_columns(run_path(q.name, self.run), [time()], column)?;
            }
            for (name, values) in [
                (MEAN_FN, &mut self.mean),
                (DYNAMIC_Z_REL, &mut self.dynamic),
            ] {
                let column = Scalars::new(std::mem::take(values)).columns_of_unit_batches()?;
                rec.send_columns(run_path(name, self.run), [time()], column)?;
            }
            self.times.clear();
        }
        if !self.beta.is_empty() {
            let time = TimeColumn::new_duration_secs(
                super::paths::TIMELINE,
                std::mem::take(&mut self.beta_times),
            );
            let column = Scalars::new(std::mem::take(&mut self.beta)).columns_of_unit_batches()?;
            rec.send_columns(format!("{}/{BETA}", super::paths::PLOTS), [time], column)?;
        }
        Ok(())
    }
}

/// The differences vibratory − conventional at the vibratory run's sample times, the
/// conventional run interpolated between its samples (the two runs need not step
/// together).
#[derive(Debug, Default)]
pub struct Difference {
    /// Conventional samples not yet passed by the vibratory run: t, z_rel (µm), F_n.
    conventional: std::collections::VecDeque<(f64, [f64; 2])>,
    vibratory: std::collections::VecDeque<(f64, [f64; 2])>,
    times: Vec<f64>,
    values: [Vec<f64>; 2],
}

impl Difference {
    pub fn push(&mut self, mode: Mode, s: &Sample) {
        let entry = (s.t_s, [s.z_rel_m * 1e6, s.f_n_n]);
        match mode {
            Mode::Conventional => self.conventional.push_back(entry),
            Mode::Vibratory => self.vibratory.push_back(entry),
        }
        while let (Some(&(t, v)), Some(&(t_end, _))) =
            (self.vibratory.front(), self.conventional.back())
        {
            if t > t_end {
                break;
            }
            // The conventional samples that bracket t (older ones are done with).
            while self.conventional.len() > 1 && self.conventional[1].0 <= t {
                self.conventional.pop_front();
            }
            let (t0, c0) = self.conventional[0];
            let c = match self.conventional.get(1) {
                Some(&(t1, c1)) if t1 > t0 && t >= t0 => {
                    let k = (t - t0) / (t1 - t0);
                    [c0[0] + k * (c1[0] - c0[0]), c0[1] + k * (c1[1] - c0[1])]
                }
                _ => c0,
            };
            self.vibratory.pop_front();
            if t >= t0 {
                self.times.push(t);
                self.values[0].push(v[0] - c[0]);
                self.values[1].push(v[1] - c[1]);
            }
        }
    }

    /// A restart: the runs start again together.
    pub fn clear(&mut self) {
        self.conventional.clear();
        self.vibratory.clear();
    }

    pub fn flush(&mut self, rec: &RecordingStream) -> Result<(), rerun::RecordingStreamError> {
        if self.times.is_empty() {
            return Ok(());
        }
        let times = std::mem::take(&mut self.times);
        for ((name, _), values) in DIFFERENCES.iter().zip(&mut self.values) {
            let time = TimeColumn::new_duration_secs(super::paths::TIMELINE, times.iter().copied());
            let column = Scalars::new(std::mem::take(values)).columns_of_unit_batches()?;
            rec.send_columns(
                format!("{}/{DIFFERENCE}/{name}", super::paths::PLOTS),
                [time],
                column,
            )?;
        }
        Ok(())
    }
}
