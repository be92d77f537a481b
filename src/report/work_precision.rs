//! The work-precision diagram as CSV and as two SVG charts: the error in z_rel
//! against the wall time and against the right-hand-side evaluations, a line per
//! family of settings, with the presets' goals drawn in: their errors as dashed
//! lines, their real-time factors on the wall-time chart, and where each preset
//! (`Solver::PRESETS`) lies on the evaluations chart. Beside it, each run's error in
//! time, as CSV and as a chart of a few settings with the pass starts marked.

use crate::analysis::work_precision::{ERROR_WINDOW_S, Point, WorkPrecision};
use crate::scene::Solver;

use super::svg::{Line, Plot};

/// What the work is measured in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Work {
    WallTime,
    Evaluations,
}

/// The error goals drawn as dashed lines: the `accurate` and `reference` presets'.
pub const GOALS_UM: [(f64, &str); 2] = [(1e-4, "1e-4 µm: accurate"), (1e-7, "1e-7 µm: reference")];

/// The real-time factors marked on the wall-time chart: the two presets' goals.
pub const REALTIME_GOALS: [f64; 2] = [200.0, 20.0];

/// One row per point, with a header.
pub fn csv(wp: &WorkPrecision) -> String {
    let mut out = String::from(
        "method,step_s,rtol,atol,steps,rhs_evaluations,wall_s,wall_s_min,realtime_factor,error_z_rel_um,error_at_s,failed\n",
    );
    let opt = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v:e}"));
    for p in &wp.points {
        let realtime = if p.wall_s > 0.0 {
            format!("{:.1}", wp.sim_time_s / p.wall_s)
        } else {
            String::new()
        };
        out.push_str(&format!(
            "{},{:e},{},{},{},{},{:.6},{:.6},{realtime},{:.3e},{:.4},{}\n",
            p.method,
            p.step_s,
            opt(p.rtol),
            opt(p.atol),
            p.steps,
            p.rhs_evaluations,
            p.wall_s,
            p.wall_s_min,
            p.error_z_rel_um,
            p.error_at_s,
            p.failed.as_deref().unwrap_or("").replace(',', ";"),
        ));
    }
    out
}

/// The chart of the error against `work`, titled after `scene_name`.
pub fn diagram(wp: &WorkPrecision, scene_name: &str, work: Work) -> String {
    let x = |p: &Point| match work {
        Work::WallTime => p.wall_s,
        Work::Evaluations => p.rhs_evaluations as f64,
    };
    let family = |method: &str| -> Vec<(f64, f64)> {
        wp.points
            .iter()
            .filter(|p| p.method == method && p.failed.is_none() && p.error_z_rel_um > 0.0)
            .map(|p| (x(p), p.error_z_rel_um))
            .collect()
    };
    let (fixed, adaptive) = (family("fixed"), family("adaptive"));
    let markers: Vec<(f64, String)> = match work {
        Work::WallTime => REALTIME_GOALS
            .iter()
            .map(|f| (wp.sim_time_s / f, format!("{f:.0}× real time")))
            .collect(),
        Work::Evaluations => Solver::PRESETS
            .iter()
            .filter_map(|(name, _)| {
                let p = wp
                    .points
                    .iter()
                    .find(|p| p.failed.is_none() && p.solver().preset_name() == Some(name))?;
                Some((x(p), format!("{name}, {:e} s", p.step_s)))
            })
            .collect(),
    };
    // The goal lines span the data and the markers, so that every marker is drawn.
    let (x0, x1) = fixed
        .iter()
        .chain(&adaptive)
        .map(|p| p.0)
        .chain(markers.iter().map(|m| m.0))
        .fold((f64::MAX, f64::MIN), |(a, b), v| (a.min(v), b.max(v)));
    let (x0, x1) = (0.9 * x0, 1.1 * x1);
    let step_of = |p: &Point| format!("{:e}", p.step_s);
    let largest_adaptive = wp
        .points
        .iter()
        .find(|p| p.method == "adaptive")
        .map_or_else(String::new, step_of);
    let adaptive_label = format!("DOPRI5 adaptive, h ≤ {largest_adaptive} s");
    let mut lines = vec![
        Line {
            label: "DOPRI5 fixed steps",
            color: "#1f77b4",
            points: fixed,
            dashed: false,
        },
        Line {
            label: &adaptive_label,
            color: "#d62728",
            points: adaptive,
            dashed: false,
        },
    ];
    for (goal, label) in GOALS_UM {
        lines.push(Line {
            label,
            color: "#777",
            points: vec![(x0, goal), (x1, goal)],
            dashed: true,
        });
    }
    let title = format!(
        "{scene_name}, {}: error in z_rel against {}",
        wp.mode,
        match work {
            Work::WallTime => "wall time",
            Work::Evaluations => "evaluations",
        }
    );
    Plot {
        title: &title,
        x_label: match work {
            Work::WallTime => "wall time of the run (s, median)",
            Work::Evaluations => "right-hand-side evaluations",
        },
        y_label: "largest |z_rel − z_rel,ref| (µm)",
        lines,
        markers,
        log_y: true,
        log_x: true,
        equal_aspect: false,
        legend_clear: false,
    }
    .to_svg()
}

/// The fixed steps drawn in the chart of the error in time (s): twice `accurate`'s,
/// and the three presets'.
pub const IN_TIME_STEPS_S: [f64; 4] = [3e-4, 1.5e-4, 1e-4, 4e-5];

/// The adaptive tolerance drawn in the chart of the error in time: the one whose
/// error is nearest `accurate`'s on the paper runs.
pub const IN_TIME_RTOL: f64 = 1e-5;

/// A point's name in a legend: its method, step or tolerance, and its preset if it is
/// one.
fn setting_name(p: &Point) -> String {
    let base = match p.rtol {
        Some(rtol) => format!("adaptive rtol {rtol:e}"),
        None => format!("fixed {:e} s", p.step_s),
    };
    match p.solver().preset_name() {
        Some(name) => format!("{base} ({name})"),
        None => base,
    }
}

/// The error in time: a row per window (its start), a column per setting that ran.
pub fn in_time_csv(wp: &WorkPrecision) -> String {
    let ran: Vec<&Point> = wp.points.iter().filter(|p| p.failed.is_none()).collect();
    let mut out = String::from("window_start_s");
    for p in &ran {
        let column = match p.rtol {
            Some(rtol) => format!("adaptive_rtol_{rtol:e}_um"),
            None => format!("fixed_{:e}_s_um", p.step_s),
        };
        out.push_str(&format!(",{column}"));
    }
    out.push('\n');
    let windows = ran
        .iter()
        .map(|p| p.error_in_time_um.len())
        .max()
        .unwrap_or(0);
    for k in 0..windows {
        out.push_str(&format!("{:.3}", k as f64 * ERROR_WINDOW_S));
        for p in &ran {
            match p.error_in_time_um.get(k) {
                Some(e) => out.push_str(&format!(",{e:.3e}")),
                None => out.push(','),
            }
        }
        out.push('\n');
    }
    out
}

/// The chart of the error in time, titled after `scene_name`: the largest error of
/// each window for [`IN_TIME_STEPS_S`] and [`IN_TIME_RTOL`], with the pass starts
/// marked, and the `accurate` goal.
pub fn in_time_diagram(wp: &WorkPrecision, scene_name: &str) -> String {
    const COLORS: [&str; 5] = ["#9467bd", "#1f77b4", "#2ca02c", "#ff7f0e", "#d62728"];
    let drawn: Vec<&Point> = wp
        .points
        .iter()
        .filter(|p| p.failed.is_none())
        .filter(|p| {
            let near = |a: f64, b: f64| (a / b - 1.0).abs() < 1e-9;
            match p.rtol {
                Some(rtol) => near(rtol, IN_TIME_RTOL),
                None => IN_TIME_STEPS_S.iter().any(|&h| near(p.step_s, h)),
            }
        })
        .collect();
    let labels: Vec<String> = drawn.iter().map(|p| setting_name(p)).collect();
    let mut lines: Vec<Line> = drawn
        .iter()
        .zip(&labels)
        .zip(COLORS.iter().cycle())
        .map(|((p, label), color)| Line {
            label,
            color,
            // Each window's largest error at its middle; a window without error (a
            // run stepping onto the reference) cannot be drawn on a log axis.
            points: p
                .error_in_time_um
                .iter()
                .enumerate()
                .filter(|(_, e)| **e > 0.0)
                .map(|(k, &e)| ((k as f64 + 0.5) * ERROR_WINDOW_S, e))
                .collect(),
            dashed: false,
        })
        .collect();
    let (goal, goal_label) = GOALS_UM[0];
    lines.push(Line {
        label: goal_label,
        color: "#777",
        points: vec![(0.0, goal), (wp.sim_time_s, goal)],
        dashed: true,
    });
    let markers = wp
        .pass_starts_s
        .iter()
        .enumerate()
        .map(|(k, &t)| (t, format!("pass {}", k + 2)))
        .collect();
    let title = format!(
        "{scene_name}, {}: where the error in z_rel is made, and how it decays",
        wp.mode
    );
    let y_label = format!(
        "largest |z_rel − z_rel,ref| per {} ms (µm)",
        ERROR_WINDOW_S * 1e3
    );
    Plot {
        title: &title,
        x_label: "simulated time (s)",
        y_label: &y_label,
        lines,
        markers,
        log_y: true,
        log_x: false,
        equal_aspect: false,
        legend_clear: true,
    }
    .to_svg()
}
