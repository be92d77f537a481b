//! The reproduction report: `report.md`, an SVG per figure and a CSV of every plotted
//! series, written into one folder.

use std::path::Path;

/// Appends a formatted line to a `String`: `writeln!` without a `Result` to drop, as
/// growing a `String` cannot fail.
macro_rules! put {
    ($dst:expr, $($arg:tt)*) => {{
        $dst.push_str(&format!($($arg)*));
        $dst.push('\n');
    }};
}

pub mod fit;
pub mod page;
pub mod stability;
pub mod svg;
pub mod work_precision;

pub use stability::{
    check_text, floquet_check_text, margin_text, summary_markdown, write_stability,
};

use crate::reproduce::{self, Claim, Reproduction, Run, paper};
use crate::sim::Sample;
use svg::{HeatMap, Line, Plot};

const CONVENTIONAL: &str = "#d95f02";
const VIBRATORY: &str = "#1f78b4";
const PALETTE: [&str; 6] = [
    "#1f78b4", "#33a02c", "#6a3d9a", "#e31a1c", "#b15928", "#a6cee3",
];

fn write(out: &Path, name: &str, text: &str) -> std::io::Result<()> {
    std::fs::write(out.join(name), text)
}

fn series(run: &Run, f: fn(&Sample) -> f64) -> Vec<(f64, f64)> {
    run.samples.iter().map(|s| (s.t_s, f(s))).collect()
}

fn time_plot(
    out: &Path,
    name: &str,
    title: &str,
    y_label: &str,
    r: &Reproduction,
    f: fn(&Sample) -> f64,
) -> std::io::Result<()> {
    let plot = Plot {
        title,
        x_label: "t (s)",
        y_label,
        lines: vec![
            Line {
                label: "conventional",
                color: CONVENTIONAL,
                points: series(&r.conventional, f),
                dashed: false,
            },
            Line {
                label: "vibratory",
                color: VIBRATORY,
                points: series(&r.vibratory, f),
                dashed: false,
            },
        ],
        markers: Vec::new(),
        log_y: false,
        equal_aspect: false,
        legend_clear: false,
        log_x: false,
    };
    write(out, name, &plot.to_svg())
}

/// Per pass of the paper runs: RMS and p-p of z_rel conventional, the same vibratory,
/// RMS with the gyroscopic term off (both modes), mean F_n (both modes).
fn pass_rows(r: &Reproduction) -> Vec<(u32, [f64; 8])> {
    let (cm, vm) = (&r.conventional.metrics, &r.vibratory.metrics);
    let gyro_off =
        |m: &crate::sim::RunMetrics, k: usize| m.passes.get(k).map_or(f64::NAN, |p| p.rms_z_rel_um);
    cm.passes
        .iter()
        .zip(&vm.passes)
        .enumerate()
        .map(|(k, (c, v))| {
            (
                c.pass,
                [
                    c.rms_z_rel_um,
                    c.p2p_z_rel_um,
                    v.rms_z_rel_um,
                    v.p2p_z_rel_um,
                    gyro_off(&r.gyro_off_conventional, k),
                    gyro_off(&r.gyro_off_vibratory, k),
                    c.mean_fn_n,
                    v.mean_fn_n,
                ],
            )
        })
        .collect()
}

/// Writes the report and its files into `out` (created if missing), figure by figure.
pub fn write_report(r: &Reproduction, out: &Path) -> std::io::Result<()> {
    std::fs::create_dir_all(out)?;
    fig5(r, out)?;
    fig7(r, out)?;
    paper_runs(r, out)?;
    depth_sweep(r, out)?;
    wheel_life(r, out)?;
    beta_map(r, out)?;
    let stability_md = stability::study_section(&r.stability, out)?;
    // Every figure of the report as data, for scripts and the claims check.
    let json = serde_json::to_string_pretty(r).map_err(std::io::Error::other)?;
    write(out, "report.json", &json)?;
    write(out, "report.md", &markdown(r, &stability_md))
}

/// Fig. 7: the idle spindle's frequency response, by sweep and receptance.
fn fig7(r: &Reproduction, out: &Path) -> std::io::Result<()> {
    let mut csv = String::from(
        "freq_hz,amp_sweep_x_m_per_n,amp_modal_x_m_per_n,amp_sweep_z_m_per_n,amp_modal_z_m_per_n\n",
    );
    for (x, z) in r.frf_x.points.iter().zip(&r.frf_z.points) {
        put!(
            csv,
            "{},{:e},{:e},{:e},{:e}",
            x.freq_hz,
            x.amp_sweep_m_per_n,
            x.amp_modal_m_per_n,
            z.amp_sweep_m_per_n,
            z.amp_modal_m_per_n
        );
    }
    write(out, "frf.csv", &csv)?;
    let pts = |f: &crate::analysis::frf::Frf, sweep: bool| -> Vec<(f64, f64)> {
        f.points
            .iter()
            .map(|p| {
                (
                    p.freq_hz,
                    if sweep {
                        p.amp_sweep_m_per_n
                    } else {
                        p.amp_modal_m_per_n
                    },
                )
            })
            .collect()
    };
    let frf = Plot {
        title: "Fig. 7: idle spindle, response at the contact point",
        x_label: "frequency (Hz)",
        y_label: "amplitude per force (m/N)",
        lines: vec![
            Line {
                label: "x, time-domain sweep",
                color: CONVENTIONAL,
                points: pts(&r.frf_x, true),
                dashed: false,
            },
            Line {
                label: "x, receptance",
                color: "#7f2704",
                points: pts(&r.frf_x, false),
                dashed: true,
            },
            Line {
                label: "z, time-domain sweep",
                color: VIBRATORY,
                points: pts(&r.frf_z, true),
                dashed: false,
            },
            Line {
                label: "z, receptance",
                color: "#08306b",
                points: pts(&r.frf_z, false),
                dashed: true,
            },
        ],
        markers: vec![
            (paper::RESONANCE_X_HZ, "paper x 140 Hz".into()),
            (paper::RESONANCE_Z_HZ, "paper z 160 Hz".into()),
            (
                r.frf_x.peak_modal_hz,
                format!("model x {:.1}", r.frf_x.peak_modal_hz),
            ),
            (
                r.frf_z.peak_modal_hz,
                format!("model z {:.1}", r.frf_z.peak_modal_hz),
            ),
        ],
        log_y: true,
        equal_aspect: false,
        legend_clear: false,
        log_x: false,
    };
    write(out, "frf.svg", &frf.to_svg())?;
    Ok(())
}

/// Figs. 9–11: the paper's runs, their samples and their passes.
fn paper_runs(r: &Reproduction, out: &Path) -> std::io::Result<()> {
    time_plot(
        out,
        "fig9-wheel-z.svg",
        "Fig. 9: wheel at the contact, z3",
        "z3 (µm)",
        r,
        |s| s.z3_m * 1e6,
    )?;
    time_plot(
        out,
        "fig10-workpiece-z.svg",
        "Fig. 10: workpiece at the contact, z",
        "z (µm)",
        r,
        |s| s.z_work_m * 1e6,
    )?;
    time_plot(
        out,
        "fig11-relative-z.svg",
        "Fig. 11: wheel relative to workpiece, z",
        "z3 − z_work (µm)",
        r,
        |s| s.z_rel_m * 1e6,
    )?;
    let mut csv = String::from(
        "t_s,pass,conv_z3_m,conv_z_work_m,conv_z_rel_m,conv_f_n_n,vib_z3_m,vib_z_work_m,vib_z_rel_m,vib_f_n_n\n",
    );
    for (c, v) in r.conventional.samples.iter().zip(&r.vibratory.samples) {
        put!(
            csv,
            "{},{},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e}",
            c.t_s,
            c.pass,
            c.z3_m,
            c.z_work_m,
            c.z_rel_m,
            c.f_n_n,
            v.z3_m,
            v.z_work_m,
            v.z_rel_m,
            v.f_n_n
        );
    }
    write(out, "paper-runs.csv", &csv)?;
    let mut passes = String::from(
        "pass,conv_rms_z_rel_um,conv_p2p_z_rel_um,vib_rms_z_rel_um,vib_p2p_z_rel_um,conv_gyro_off_rms_um,vib_gyro_off_rms_um,conv_mean_fn_n,vib_mean_fn_n\n",
    );
    for (pass, row) in pass_rows(r) {
        let values: Vec<String> = row.iter().map(|v| format!("{v:.6}")).collect();
        put!(passes, "{pass},{}", values.join(","));
    }
    write(out, "passes.csv", &passes)?;
    Ok(())
}

/// Figs. 12–15: the depth-of-cut sweep at the experiment's settings.
fn depth_sweep(r: &Reproduction, out: &Path) -> std::io::Result<()> {
    let sw = &r.depth_sweep;
    let width_mm = r.width_mm;
    let mut csv = String::from(
        "depth_um,frequency_hz,mode,mean_fn_n,specific_fn_n_per_mm,beta,actual_depth_um,material_removed_mm3\n",
    );
    for (d, c) in sw.depths_um.iter().zip(&sw.conventional) {
        put!(
            csv,
            "{d},,conventional,{:.5},{:.5},1,{:.5},{:.5}",
            c.mean_fn_n,
            c.mean_fn_n / width_mm,
            c.actual_depth_um,
            c.material_removed_mm3
        );
    }
    for (f, row) in sw.frequencies_hz.iter().zip(&sw.vibratory) {
        for ((d, v), c) in sw.depths_um.iter().zip(row).zip(&sw.conventional) {
            put!(
                csv,
                "{d},{f},vibratory,{:.5},{:.5},{:.6},{:.5},{:.5}",
                v.mean_fn_n,
                v.mean_fn_n / width_mm,
                v.beta_against(c),
                v.actual_depth_um,
                v.material_removed_mm3
            );
        }
    }
    write(out, "depth-sweep.csv", &csv)?;
    let sweep_plot =
        |name: &str,
         title: &str,
         y_label: &str,
         conv: Option<&dyn Fn(&crate::sim::RunMetrics) -> f64>,
         vib: &dyn Fn(&crate::sim::RunMetrics, &crate::sim::RunMetrics) -> f64| {
            let mut lines = Vec::new();
            if let Some(f) = conv {
                lines.push(Line {
                    label: "conventional",
                    color: CONVENTIONAL,
                    points: sw
                        .depths_um
                        .iter()
                        .zip(&sw.conventional)
                        .map(|(d, c)| (*d, f(c)))
                        .collect(),
                    dashed: false,
                });
            }
            let labels: Vec<String> = sw
                .frequencies_hz
                .iter()
                .map(|f| format!("vibratory {f:.0} Hz"))
                .collect();
            for (k, row) in sw.vibratory.iter().enumerate() {
                lines.push(Line {
                    label: &labels[k],
                    color: PALETTE[k % PALETTE.len()],
                    points: sw
                        .depths_um
                        .iter()
                        .zip(row)
                        .zip(&sw.conventional)
                        .map(|((d, v), c)| (*d, vib(v, c)))
                        .collect(),
                    dashed: true,
                });
            }
            let plot = Plot {
                title,
                x_label: "set depth of cut (µm)",
                y_label,
                lines,
                markers: Vec::new(),
                log_y: false,
                equal_aspect: false,
                legend_clear: false,
                log_x: false,
            };
            write(out, name, &plot.to_svg())
        };
    sweep_plot(
        "fig12-specific-force.svg",
        "Fig. 12: specific normal force, one pass, 35 m/s",
        "F_n / b_D (N/mm)",
        Some(&|c| c.mean_fn_n / width_mm),
        &|v, _| v.mean_fn_n / width_mm,
    )?;
    sweep_plot(
        "fig13-beta.svg",
        "Fig. 13: dynamic relief β",
        "β = F_n vib / F_n conv",
        None,
        &|v, c| v.beta_against(c),
    )?;
    sweep_plot(
        "fig14-actual-depth.svg",
        "Fig. 14: actual depth of cut removed in the pass",
        "actual depth (µm)",
        Some(&|c| c.actual_depth_um),
        &|v, _| v.actual_depth_um,
    )?;
    sweep_plot(
        "fig15-material.svg",
        "Fig. 15: material removed in the pass",
        "material removed (mm³)",
        Some(&|c| c.material_removed_mm3),
        &|v, _| v.material_removed_mm3,
    )?;
    Ok(())
}

/// Fig. 16: the wheel's life in both modes.
fn wheel_life(r: &Reproduction, out: &Path) -> std::io::Result<()> {
    let (lc, lv) = (&r.wheel_life_conventional, &r.wheel_life_vibratory);
    let mut csv = String::from(
        "mode,passes,set_depth_um,actual_depth_um,material_removed_mm3,wheel_wear_mm3,g_ratio\n",
    );
    for m in [lc, lv] {
        put!(
            csv,
            "{},{},{:.3},{:.3},{:.4},{:.6},{:.4}",
            m.mode,
            r.wheel_life_passes,
            m.set_depth_um,
            m.actual_depth_um,
            m.material_removed_mm3,
            m.wheel_wear_mm3,
            m.g_ratio.unwrap_or(f64::NAN)
        );
    }
    write(out, "wheel-life.csv", &csv)?;
    Ok(())
}

/// The β map over the exciter's frequency and amplitude, and the final RMS.
fn beta_map(r: &Reproduction, out: &Path) -> std::io::Result<()> {
    let bm = &r.beta_map;
    let mut csv = String::from("amplitude_um,frequency_hz,beta,final_rms_z_rel_um\n");
    for (a, (brow, rrow)) in bm
        .amplitudes_um
        .iter()
        .zip(bm.beta.iter().zip(&bm.final_rms_z_um))
    {
        for (f, (b, rms)) in bm.frequencies_hz.iter().zip(brow.iter().zip(rrow)) {
            put!(csv, "{a},{f},{b:.6},{rms:.6}");
        }
    }
    write(out, "beta-map.csv", &csv)?;
    let map = |name: &str, title: &str, label: &str, values: &Vec<Vec<f64>>| {
        let h = HeatMap {
            title,
            x_label: "vibration frequency (Hz)",
            y_label: "vibration amplitude (µm)",
            xs: bm.frequencies_hz.clone(),
            ys: bm.amplitudes_um.clone(),
            values: values.clone(),
            value_label: label,
            marker: None,
            diverging: None,
            contour: Vec::new(),
            contour_label: "",
        };
        write(out, name, &h.to_svg())
    };
    map(
        "beta-map.svg",
        "β over vibration frequency and amplitude (paper settings)",
        "β",
        &bm.beta,
    )?;
    map(
        "rms-map.svg",
        "final RMS of relative z over vibration frequency and amplitude",
        "RMS (µm)",
        &bm.final_rms_z_um,
    )?;
    Ok(())
}

/// The claims table, in markdown: each claim of the paper, its value, the model's and
/// the verdict (the report and the recording show the same table).
pub fn claims_table(claims: &[Claim]) -> String {
    let mut md = String::from("| claim | paper | model | verdict |\n|---|---|---|---|\n");
    for c in claims {
        put!(
            md,
            "| {} | {} | {} | **{}** |",
            c.claim,
            c.paper,
            c.model,
            c.verdict.text()
        );
    }
    md
}

/// How far the figures can be trusted: the paper runs at the paper's step and two
/// halvings of it (`vibrogrind converge`).
fn accuracy_section(md: &mut String, r: &Reproduction) {
    put!(md, "## Numerical accuracy\n");
    put!(
        md,
        "Each paper run at the paper's fixed step h = 1e-4 s and at h/2 and h/4, compared at \
         common times (`vibrogrind converge`): the largest differences over the run, their \
         ratio (2^5 = 32 for a 5th-order method), the lowest ratio around the pass starts and \
         the Richardson estimate of the error of the figures in this report.\n"
    );
    put!(
        md,
        "| run | quantity | h vs h/2 | h/2 vs h/4 | ratio | at pass starts | error at h |\n|---|---|---|---|---|---|---|"
    );
    for (name, c) in &r.accuracy {
        for q in &c.quantities {
            put!(
                md,
                "| {name} | {} | {:.2e} | {:.2e} | {:.1} | {} | {} |",
                q.quantity,
                q.difference_1,
                q.difference_2,
                q.ratio,
                q.pass_start_ratio_text(),
                q.error_text()
            );
        }
    }
    put!(
        md,
        "\nPer-pass figures are integrated from the samples by the trapezoidal rule (2nd \
         order), hence their lower ratio. The β map's corner (its largest amplitude and \
         frequency) cuts intermittently: every loss and regain of contact is located and \
         stepped onto, but the contact law (F ∝ a^ε) is weakly singular there, so the order \
         drops and the paper's step is far less accurate than in the paper runs; its \
         figures carry the error shown, and a study of such cases needs a smaller step \
         (check it with `vibrogrind converge`).\n"
    );
}

/// Fig. 5 from the model: one grit's chip along its path, the conventional run's and
/// the vibratory run's thinnest and thickest over one exciter period.
fn fig5(r: &Reproduction, out: &Path) -> std::io::Result<()> {
    use crate::analysis::kinematics::Chip;
    // The chip and a tenth of its length before it.
    let profile = |c: &Chip| -> Vec<(f64, f64)> {
        let margin = 0.1 * (c.exit_m - c.entry_m);
        c.nodes
            .iter()
            .filter(|n| n[0] >= c.entry_m - margin && n[0] <= c.exit_m + 0.5 * margin)
            .map(|n| ((n[0] - c.grit.along_m) * 1e3, (n[1] - n[2]).max(0.0) * 1e6))
            .collect()
    };
    let [(_, conv), (_, vib)] = &r.grit;
    fn by_thickness(chips: &[Chip]) -> (Option<&Chip>, Option<&Chip>) {
        let mut sorted: Vec<&Chip> = chips.iter().filter(|c| c.exists()).collect();
        sorted.sort_by(|a, b| a.max_thickness_m.total_cmp(&b.max_thickness_m));
        (sorted.first().copied(), sorted.last().copied())
    }
    let mut csv = String::from("case,along_mm,chip_thickness_um\n");
    let mut lines = Vec::new();
    let cases: Vec<(&str, &str, bool, Option<&Chip>)> = {
        let (thin, thick) = by_thickness(vib);
        vec![
            ("conventional", "#e67814", false, conv.first()),
            ("vibratory, thinnest over the period", "#1e78dc", true, thin),
            (
                "vibratory, thickest over the period",
                "#1e78dc",
                false,
                thick,
            ),
        ]
    };
    for (label, color, dashed, chip) in cases {
        let Some(chip) = chip else { continue };
        let points = profile(chip);
        for (x, h) in &points {
            put!(csv, "\"{label}\",{x},{h}");
        }
        lines.push(Line {
            label,
            color,
            points,
            dashed,
        });
    }
    write(out, "fig5-chip.csv", &csv)?;
    let plot = Plot {
        title: "Fig. 5 from the model: one grit's chip along its path, mid first pass",
        x_label: "along the workpiece from the grit's lowest point (mm)",
        y_label: "undeformed chip thickness (µm)",
        lines,
        markers: vec![],
        log_y: false,
        equal_aspect: false,
        legend_clear: false,
        log_x: false,
    };
    write(out, "fig5-chip.svg", &plot.to_svg())
}

/// The grit kinematics' figures beside the textbook's, for both runs.
fn grit_section(md: &mut String, r: &Reproduction) {
    let [(c, _), (v, _)] = &r.grit;
    put!(
        md,
        "## One grit's chip (Fig. 5)\n\nThe paper's Fig. 5 sketches one grain's path in up-grinding and the chip it cuts. From the model's motion (`vibrogrind kinematics`, docs/model.md §11), in the middle of the first pass (t = {:.4} s), grits {} mm apart:\n\n![Fig. 5](fig5-chip.svg)\n",
        c.t_s,
        c.grit_spacing_mm
    );
    put!(
        md,
        "| | conventional | vibratory at t | vibratory over one exciter period | textbook, conventional |\n|---|---|---|---|---|"
    );
    let range = |key: &str| {
        v.over_exciter_period
            .as_ref()
            .and_then(|o| o.get(key))
            .map_or("–".into(), |r| format!("{:.4} … {:.4}", r.min, r.max))
    };
    let angle = |a: Option<f64>| a.map_or("no chip".into(), |a| format!("{a:.3}"));
    put!(
        md,
        "| depth (µm) | {:.4} | {:.4} | {} | {:.4} |",
        c.depth_um,
        v.depth_um,
        range("depth_um"),
        c.depth_um
    );
    put!(
        md,
        "| contact length (mm) | {:.4} | {:.4} | {} | {:.4} |",
        c.contact_length_mm,
        v.contact_length_mm,
        range("contact_length_mm"),
        c.textbook.contact_length_mm
    );
    put!(
        md,
        "| largest chip thickness (µm) | {:.4} | {:.4} | {} | {:.4} |",
        c.max_chip_thickness_um,
        v.max_chip_thickness_um,
        range("max_chip_thickness_um"),
        c.textbook.max_chip_thickness_um
    );
    put!(
        md,
        "| mean chip thickness (µm) | {:.4} | {:.4} | {} | {:.4} |",
        c.mean_chip_thickness_um,
        v.mean_chip_thickness_um,
        range("mean_chip_thickness_um"),
        c.textbook.mean_chip_thickness_um
    );
    put!(
        md,
        "| profile line against n (°) | {} | {} | {} | 90° − √(a/d_s) rad |",
        angle(c.profile_angle_deg),
        angle(v.profile_angle_deg),
        range("profile_angle_deg")
    );
    let share = v.share_of_exciter_period.map_or(0.0, |s| s.without_chip);
    put!(
        md,
        "\nn is the {:.1} Hz mode, {:.1}° from the vertical. What the model says about the paper's argument: the vibration does modulate the chip, in step with the work speed (h_max ∝ v_w) and the depth, but it hardly turns its profile line: the chord of the grit's arc is tilted √(a/d_s) rad from the horizontal (half the contact angle), a tenth of a degree at these depths, and moves by hundredths of a degree over the period. Chips of 10–20 nm are thinner than a grain's cutting edge is round: such grits rub and plough as much as they cut. {:.0} % of the vibratory run's grits cut nothing over the period; at low work speeds a grit finds no material wherever the wheel rises faster than 2·v_w·√(a/d_s) (`scenes/lesson-grain-path.toml`).\n",
        c.main_mode_hz,
        c.main_mode_angle_deg,
        100.0 * share
    );
}

fn markdown(r: &Reproduction, stability_md: &str) -> String {
    let mut md = String::new();
    put!(md, "# vibrogrind against the paper\n");
    if r.quick {
        put!(
            md,
            "> **A quick report** (`vibrogrind reproduce --quick`): a reduced set of cases \
             (3 depths and 2 frequencies in the sweep, a 2 × 2 β map, 6 passes of wheel \
             life, 14 twin passes), made to check the machinery. Its figures differ from \
             the full report's (β, the actual depth, the G-ratio) and must not be quoted; \
             run `vibrogrind reproduce` for those.\n"
        );
    }
    put!(
        md,
        "Made by `vibrogrind reproduce{}` in {:.1} s on {} cores from the shipped scenes, \
         every run at the paper scenes' solver setting, {}, except the frequency response's \
         at {} and the twin runs (their section), unless its section says otherwise. \
         Every figure has its CSV beside it, and `reproduce.rrd` holds all cases for the viewer. \
         Model and parameters: `docs/model.md`.\n",
        if r.quick { " --quick" } else { "" },
        r.wall_s,
        std::thread::available_parallelism().map_or(1, std::num::NonZero::get),
        r.base_scene.solver.describe(),
        r.frf_solver.describe()
    );
    put!(md, "## The paper's claims and what the model gives\n");
    md.push_str(&claims_table(&r.claims));
    put!(md, "\nWhy:\n");
    for c in &r.claims {
        put!(md, "* **{}** — {}", c.claim, c.reason);
    }
    put!(
        md,
        "\nThe defaults are never tuned to match. Each verdict follows one rule, the same \
         for both modes: a frequency agrees within {} Hz and in part within {} % of the \
         paper's; a waviness grows pass by pass where the rightmost characteristic root at \
         the pass's own mean depth has a gain above 1 (docs/model.md §8, confirmed by twin \
         runs; the runs' RMS ratios are quoted beside it, for both modes, and the reasons \
         say why a 1 s run cannot show the growth); a difference between two runs counts \
         above {} % and above its refinement error. A claim made over many points (the \
         depth sweep) is judged point by point: it agrees where every point shows it, in \
         part where some do, and disagrees where none does; points where the wheel leaves \
         the work for more than {:.0} % of the pass are judged as a regime of their own.\n",
        reproduce::FREQ_CLOSE_HZ,
        100.0 * reproduce::FREQ_ROUGH,
        100.0 * reproduce::SIGNIFICANT,
        100.0 * reproduce::INTERMITTENT,
    );

    accuracy_section(&mut md, r);

    grit_section(&mut md, r);

    frf_section(&mut md, r);
    runs_section(&mut md, r);
    sweep_section(&mut md, r);
    life_section(&mut md, r);
    map_section(&mut md, r);
    what_if_section(&mut md, r);
    md.push('\n');
    md.push_str(stability_md);
    md.push('\n');
    put!(
        md,
        "## Time per case\n\n| case | wall time summed over its runs (s) |\n|---|---|"
    );
    for (case, t) in &r.timings {
        put!(md, "| {case} | {t:.2} |");
    }
    md
}

/// The idle spindle's frequency response (Fig. 7).
fn frf_section(md: &mut String, r: &Reproduction) {
    put!(*md, "## Frequency response (Fig. 7)\n\n![FRF](frf.svg)\n");
    put!(
        *md,
        "Idle, non-rotating spindle, unit harmonic force at the contact point; time-domain sweep \
         (steady-state amplitude of the full model) and receptance of the same M, C, K. Peaks: \
         x {:.2} Hz (sweep {:.2} Hz), z {:.2} Hz (sweep {:.2} Hz); the paper: 140 Hz (x), 160 Hz (z).\n",
        r.frf_x.peak_modal_hz,
        r.frf_x.peak_sweep_hz,
        r.frf_z.peak_modal_hz,
        r.frf_z.peak_sweep_hz
    );
}

/// The paper's two runs (Figs. 9–11) and their passes.
fn runs_section(md: &mut String, r: &Reproduction) {
    let s = &r.base_scene;
    put!(*md, "## Conventional and vibratory runs (Figs. 9–11)\n");
    put!(
        *md,
        "A_0 = {} µm, v0 = {} m/min, a_n = {} µm, d_s = {} mm; vibratory: {} µm at {} Hz. One pass at full depth, then spark-out to t = {} s.\n",
        s.wheel.eccentricity_um,
        s.process.feed_m_per_min,
        1e3 * s.process.depth_of_cut_mm,
        s.wheel.diameter_mm,
        s.exciter.displacement_amplitude_um.unwrap_or(f64::NAN),
        s.exciter.frequency_hz,
        s.t_end_s
    );
    put!(
        *md,
        "![Fig. 9](fig9-wheel-z.svg)\n\n![Fig. 10](fig10-workpiece-z.svg)\n\n![Fig. 11](fig11-relative-z.svg)\n"
    );
    put!(
        *md,
        "| pass | RMS z_rel conv (µm) | p-p conv (µm) | RMS z_rel vib (µm) | p-p vib (µm) | RMS conv, gyro off | RMS vib, gyro off |\n|---|---|---|---|---|---|---|"
    );
    for (pass, row) in pass_rows(r) {
        let values: Vec<String> = row[..6].iter().map(|v| format!("{v:.4}")).collect();
        put!(*md, "| {pass} | {} |", values.join(" | "));
    }
    let (cm, vm) = (&r.conventional.metrics, &r.vibratory.metrics);
    put!(
        *md,
        "\nMean F_n {:.3} N (conventional), {:.3} N (vibratory): β = {:.5}. Depth removed {:.3} µm and {:.3} µm of the {} µm set.\n",
        cm.mean_fn_n,
        vm.mean_fn_n,
        vm.beta_against(cm),
        cm.actual_depth_um,
        vm.actual_depth_um,
        1e3 * r.base_scene.process.depth_of_cut_mm
    );
    put!(
        *md,
        "The conventional run again for 3 s: in each complete pass, the run's own line at \
         the rightmost root (fitted over the whole pass) and its growth beside the gain \
         the pass before predicts at its depth; the Hann-windowed peak of the pass beside \
         it (docs/model.md §8.8).\n"
    );
    put!(
        *md,
        "| pass | mean depth (µm) | out of contact | root (Hz) | line at root (µm) | growth | predicted gain | Hann peak (Hz) | peak (µm) |\n|---|---|---|---|---|---|---|---|---|"
    );
    let or_dash =
        |v: Option<f64>, digits: usize| v.map_or("–".to_string(), |v| format!("{v:.digits$}"));
    for p in &r.long_passes {
        put!(
            *md,
            "| {} | {:.4} | {:.1} % | {:.2} | {:.4} | {} | {} | {} | {} |",
            p.pass,
            p.mean_depth_um,
            100.0 * p.out_of_contact_share,
            p.root_hz,
            p.line_amplitude_um,
            or_dash(p.line_growth, 4),
            or_dash(p.predicted_gain, 4),
            or_dash(p.dominant_hz, 1),
            or_dash(p.dominant_amplitude_um, 4)
        );
    }
    md.push('\n');
}

/// The depth-of-cut sweep (Figs. 12–15).
fn sweep_section(md: &mut String, r: &Reproduction) {
    let sw = &r.depth_sweep;
    put!(
        *md,
        "## Depth-of-cut sweep (Figs. 12–15)\n\nOne pass at each set depth, wheel {} m/s, vibration {} µm at {}.\n",
        sw.wheel_speed_m_per_s,
        sw.amplitude_um,
        sw.frequencies_hz
            .iter()
            .map(|f| format!("{f:.0}"))
            .collect::<Vec<_>>()
            .join(", ")
            + " Hz"
    );
    put!(
        *md,
        "![Fig. 12](fig12-specific-force.svg)\n\n![Fig. 13](fig13-beta.svg)\n\n![Fig. 14](fig14-actual-depth.svg)\n\n![Fig. 15](fig15-material.svg)\n"
    );
    put!(
        *md,
        "The actual depth, vibratory against conventional, at each point (change, its \
         refinement error, the share of the pass out of contact; **bold** where vibration \
         removes more by the report's rule):\n"
    );
    let mut head = String::from("| set depth (µm) |");
    let mut rule = String::from("|---|");
    for f in &sw.frequencies_hz {
        head.push_str(&format!(" {f:.0} Hz |"));
        rule.push_str("---|");
    }
    put!(*md, "{head}\n{rule}");
    let points = sw.points();
    for (d, depth) in sw.depths_um.iter().enumerate() {
        let mut line = format!("| {depth:.0} |");
        for p in points.iter().skip(d).step_by(sw.depths_um.len()) {
            let cell = format!("{:+.2} ± {:.2} %", 100.0 * p.change, 100.0 * p.error);
            let cell = if p.removes_more() {
                format!("**{cell}**")
            } else {
                cell
            };
            line.push_str(&format!(" {cell}, {:.1} % out |", 100.0 * p.out_of_contact));
        }
        put!(*md, "{line}");
    }
    md.push('\n');
}

/// The wheel's life (Fig. 16).
fn life_section(md: &mut String, r: &Reproduction) {
    let (lc, lv) = (&r.wheel_life_conventional, &r.wheel_life_vibratory);
    put!(
        *md,
        "## Wheel life (Fig. 16)\n\n{} passes of 10 µm (35 m/s; vibratory 15 µm at 200 Hz), Archard wear law of `docs/model.md`.\n",
        r.wheel_life_passes
    );
    put!(
        *md,
        "| mode | set (µm) | removed (µm) | material (mm³) | wheel wear (mm³) | G-ratio |\n|---|---|---|---|---|---|"
    );
    for m in [lc, lv] {
        put!(
            *md,
            "| {} | {:.1} | {:.2} | {:.3} | {:.5} | {:.3} |",
            m.mode,
            m.set_depth_um,
            m.actual_depth_um,
            m.material_removed_mm3,
            m.wheel_wear_mm3,
            m.g_ratio.unwrap_or(f64::NAN)
        );
    }
}

/// β and the final vibration over the exciter's frequency and amplitude.
fn map_section(md: &mut String, r: &Reproduction) {
    let bm = &r.beta_map;
    put!(
        *md,
        "\n## β and final vibration over frequency × amplitude\n\nPaper process settings (1 s, one pass at 5 µm, spark-out), the points of the sweep plan `sweeps/beta-map.toml` run by the sweep engine (`vibrogrind sweep sweeps/beta-map.toml --out DIR` gives the same table). The conventional run's final RMS is {:.4} µm.\n\n![β map](beta-map.svg)\n\n![RMS map](rms-map.svg)\n",
        bm.conventional_final_rms_z_um
    );
}

/// The what-if of less bearing damping.
fn what_if_section(md: &mut String, r: &Reproduction) {
    let (wc, wv) = (&r.what_if_conventional, &r.what_if_vibratory);
    put!(
        *md,
        "## What if the bearings damped less?\n\n`scenes/{}`: bearing dampers of {} N·s/m instead of Table 1's {}/{} N·s/m (x/z).\n\n| pass | RMS z_rel conv (µm) | RMS z_rel vib (µm) |\n|---|---|---|",
        reproduce::WHAT_IF_SCENE,
        r.what_if_scene.spindle.c4x_ns_per_m,
        r.base_scene.spindle.c4x_ns_per_m,
        r.base_scene.spindle.c4z_ns_per_m
    );
    for (c, v) in wc.passes.iter().zip(&wv.passes) {
        put!(
            *md,
            "| {} | {:.4} | {:.4} |",
            c.pass,
            c.rms_z_rel_um,
            v.rms_z_rel_um
        );
    }
}
