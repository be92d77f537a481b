//! The default layout (blueprint), the series styles, and the text panels.

use super::paths;
use rerun::blueprint::components::PanelState;
use rerun::blueprint::{
    BarChartView, Blueprint, BlueprintActivation, BlueprintPanel, ContainerLike, Grid, Horizontal,
    SelectionPanel, Spatial2DView, Spatial3DView, StateTimelineView, Tabs, TextDocumentView,
    TextLogView, TimePanel, TimeSeriesView, Vertical,
};
use rerun::external::re_sdk_types::blueprint::archetypes::{
    Background, EyeControls3D, LineGrid3D, PlotLegend, TextLogColumns, TimeAxis, VisualBounds2D,
};
use rerun::external::re_sdk_types::blueprint::components::{BackgroundKind, PlayState};
use rerun::log::LogMsg;
use rerun::{
    EntityPath, RecordingStream, RecordingStreamBuilder, RecordingStreamError, SeriesLines,
    StoreKind, TextDocument, TextLog,
};

use super::plots::{self, BETA, DIFFERENCE, DIFFERENCES, DYNAMIC_Z_REL, MEAN_FN, QUANTITIES};
use super::pose::{
    CLOSE_UP_MAGNIFICATION, CONTACT_FORCE_SCALE_M_PER_N, MACHINE_FORCE_SCALE_M_PER_N,
};
use super::style::{color, lane_x};
use super::{APP_ID, Shown};
use crate::parts::nominal;
use crate::scene::{CONTROLS, ControlState, Mode, Scene, View};
use crate::session::{Exaggeration, shown_factor};
use crate::sim::RunMetrics;

/// The control run's colour in the plots: apart from both modes'.
const CONTROL_GREY: [u8; 3] = [150, 150, 150];

fn series_view(title: &str, names: &[&str]) -> TimeSeriesView {
    TimeSeriesView::new(title)
        .with_contents(names.iter().map(|n| format!("/{}/{n}/**", paths::PLOTS)))
}

/// The machine view's first camera (in the frame of `/machine`, metres): the machines
/// seen from the operator's side (−y, where the wheels face), a little from the right
/// and above the table; both side by side, or the one of a single mode closer.
fn eye(modes: &[Mode]) -> ([f32; 3], [f32; 3]) {
    match modes {
        [mode] => {
            let x = lane_x(*mode);
            ([x + 0.65, -1.85, 1.6], [x, 0.0, 1.05])
        }
        _ => ([0.55, -2.45, 1.75], [0.0, 0.0, 1.0]),
    }
}

/// The close-up's camera, in its magnified frame at the contact point (which rides
/// with the work under the wheel): 7 mm in front of the wheel's face (true size),
/// looking along the spindle axis and a little down, so that about 8 mm of the zone
/// fills the view and the relief's colours show on the top face.
fn contact_eye() -> ([f32; 3], [f32; 3]) {
    let m = CLOSE_UP_MAGNIFICATION as f32;
    let face = 0.5 * nominal::WHEEL_WIDTH_M as f32;
    (
        [0.0, m * (face + 0.007), m * 0.0022],
        [0.0, m * (face - 0.0005), m * -0.0004],
    )
}

/// The surface view's camera, in the frame of the workpiece's top face: above its
/// middle, tilted a little towards the operator's side so that the heights read.
fn surface_eye() -> ([f32; 3], [f32; 3]) {
    ([0.0, 0.008, 0.04], [0.0, 0.0, 0.0])
}

/// Plots of fast motion show the last 50 ms at the time cursor (a rolling window as
/// the run goes, scrolled back when scrubbing; zooming out shows the whole run). It is
/// the time axis's view range, which rerun 0.36 recommends for this: a visible time
/// range would also drop the data outside the window, so that zooming out showed
/// nothing more.
const ROLLING_WINDOW_NS: i64 = 50_000_000;

fn rolling_window() -> TimeAxis {
    use rerun::datatypes::{TimeInt, TimeRange, TimeRangeBoundary};
    TimeAxis::new().with_view_range(TimeRange {
        start: TimeRangeBoundary::CursorRelative(TimeInt(-ROLLING_WINDOW_NS)),
        end: TimeRangeBoundary::CursorRelative(TimeInt(0)),
    })
}

/// A view property the Rust builder has no setter for (the 3D camera, a plot's
/// legend): the view's blueprint path, the property archetype's name and the
/// property, logged at `{path}/{name}`.
type Property = (EntityPath, &'static str, Box<dyn rerun::AsComponents>);

/// Sends the default layout with its view properties as the recording's active
/// blueprint. rerun's builder has no setter for some properties (`EyeControls3D`,
/// `PlotLegend`), so the blueprint's messages are taken from a memory stream, and the
/// properties are logged into the same blueprint store under each view's path,
/// where the viewer looks for them.
pub fn send_blueprint(rec: &RecordingStream, shown: &Shown) -> Result<(), RecordingStreamError> {
    let (blueprint, properties) = blueprint(shown);
    let (memory, storage) = RecordingStreamBuilder::new(APP_ID).memory()?;
    blueprint.send(&memory, BlueprintActivation::default())?;
    let mut msgs: Vec<LogMsg> = storage
        .take()
        .into_iter()
        .filter(|m| m.store_id().kind() == StoreKind::Blueprint)
        .collect();
    let Some(LogMsg::BlueprintActivationCommand(activation)) = msgs.pop() else {
        // Not the shape rerun 0.36.3 gives: send it as it is, without the properties.
        return blueprint.send(rec, BlueprintActivation::default());
    };
    let (props, props_storage) = RecordingStreamBuilder::new(APP_ID)
        .recording_id(activation.blueprint_id.recording_id().clone())
        .blueprint()
        .memory()?;
    props.set_time_sequence("blueprint", 0);
    for (view, name, property) in &properties {
        props.log(format!("{view}/{name}"), property.as_ref())?;
    }
    msgs.extend(
        props_storage
            .take()
            .into_iter()
            .filter(|m| !matches!(m, LogMsg::SetStoreInfo(_))),
    );
    rec.send_blueprint(msgs, activation);
    Ok(())
}

/// The spectra of one signal: a key above, a chart per mode (columns) and window
/// (rows: each pass, the last moments). The charts' legends are hidden (the key
/// says what each colour is).
fn spectra_tab(
    signal: &str,
    legend: &str,
    modes: &[Mode],
    properties: &mut Vec<Property>,
) -> ContainerLike {
    let mut charts: Vec<ContainerLike> = Vec::new();
    for (window, over) in [
        (super::spectrum::Window::Pass, "each pass".to_string()),
        (
            super::spectrum::Window::Live,
            format!("last {:.1} s", super::spectrum::LIVE_WINDOW_S),
        ),
    ] {
        for &mode in modes {
            // The range in the title too: a narrow chart at one pixel per point
            // shows only the axis's 0 (the pinned viewer's tick labels).
            let view = BarChartView::new(format!(
                "{}, {over}: {legend}, 0 to {} Hz",
                mode.name(),
                crate::sim::spectrum::SHOWN_TO_HZ
            ))
            .with_origin(format!("/{}", super::spectrum::path(window, signal, mode)));
            if let ContainerLike::View(v) = ContainerLike::from(view) {
                properties.push((
                    v.blueprint_path(),
                    "PlotLegend",
                    Box::new(PlotLegend::new().with_visible(false)),
                ));
                charts.push(ContainerLike::View(v));
            }
        }
    }
    Vertical::new([
        TextDocumentView::new("what the marks are")
            .with_origin(paths::rooted(paths::SPECTRUM_KEY))
            .into(),
        Grid::new(charts)
            .with_grid_columns(modes.len().max(1) as u32)
            .into(),
    ])
    .with_row_shares([0.6, 3.0])
    .with_name(format!("spectra of {legend}"))
    .into()
}

/// A 3D view with its first camera and a plain background, as properties to log
/// beside the blueprint; `floor` shows the grid on z = 0 of its origin (the machine
/// view's floor; on the workpiece's face it would cross the relief).
fn spatial(
    view: Spatial3DView,
    (position, target): ([f32; 3], [f32; 3]),
    floor: bool,
    properties: &mut Vec<Property>,
) -> ContainerLike {
    let view = ContainerLike::from(view);
    if let ContainerLike::View(v) = &view {
        properties.push((
            v.blueprint_path(),
            "Background",
            Box::new(Background::new(BackgroundKind::SolidColor).with_color([44, 47, 52])),
        ));
        properties.push((
            v.blueprint_path(),
            "LineGrid3D",
            Box::new(LineGrid3D::new().with_visible(floor)),
        ));
        properties.push((
            v.blueprint_path(),
            "EyeControls3D",
            Box::new(
                EyeControls3D::new()
                    .with_position(position)
                    .with_look_target(target)
                    .with_eye_up([0.0, 0.0, 1.0]),
            ),
        ));
    }
    view
}

/// A plot of fast motion: the last 50 ms at the cursor.
fn rolling(view: TimeSeriesView, properties: &mut Vec<Property>) -> ContainerLike {
    let view = ContainerLike::from(view);
    if let ContainerLike::View(v) = &view {
        properties.push((v.blueprint_path(), "TimeAxis", Box::new(rolling_window())));
    }
    view
}

/// The factors of the views, as their titles give them.
fn machine_title(x: &Exaggeration) -> String {
    format!(
        "machine: deflections ×{}, exciter motion {}, forces {} mm/N",
        shown_factor(x.deflections),
        x.imposed_motion_words(),
        shown_factor(MACHINE_FORCE_SCALE_M_PER_N * 1e3)
    )
}

/// The scene and its results, with a lesson's captions in front of them.
fn text_tabs(lesson: bool) -> ContainerLike {
    let scene = TextDocumentView::new("scene and results").with_origin(paths::rooted(paths::INFO));
    if lesson {
        Tabs::new([
            TextDocumentView::new("lesson: what to watch now")
                .with_origin(paths::rooted(paths::LESSON))
                .into(),
            scene.into(),
        ])
        .into()
    } else {
        scene.into()
    }
}

/// The main area large on the left (the machine in 3D, the contact close-up, the
/// ground surface and the spectra one click away), with the verdict lane and the text
/// under it; plots grouped on the right; and the view properties to log beside it.
fn blueprint(shown: &Shown) -> (Blueprint, Vec<Property>) {
    let mut properties: Vec<Property> = Vec::new();
    // The events show their time and text only: the notes are long, and their
    // entity and level say nothing a student needs.
    let events =
        ContainerLike::from(TextLogView::new("events").with_origin(paths::rooted(paths::EVENTS)));
    if let ContainerLike::View(v) = &events {
        use rerun::external::re_sdk_types::blueprint::datatypes::{
            TextLogColumn, TextLogColumnKind,
        };
        let column = |kind, visible: bool| TextLogColumn {
            visible: visible.into(),
            kind,
        };
        properties.push((
            v.blueprint_path(),
            "TextLogColumns",
            Box::new(TextLogColumns::new().with_text_log_columns([
                column(TextLogColumnKind::EntityPath, false),
                column(TextLogColumnKind::LogLevel, false),
                column(TextLogColumnKind::Body, true),
            ])),
        ));
    }
    // The verdict lane needs two rows; the captions get the height.
    let left = Vertical::new([
        Tabs::new(main_tabs(shown, &mut properties)).into(),
        StateTimelineView::new(super::spectrum::VERDICT_TITLE)
            .with_origin(paths::rooted(paths::VERDICT))
            .into(),
        Horizontal::new([text_tabs(shown.lesson), events]).into(),
    ])
    .with_row_shares([3.0, 0.7, 1.5]);
    let right = plot_tabs(shown.modes.len() > 1, &mut properties);
    let blueprint =
        Blueprint::new(Horizontal::new([left.into(), right.into()]).with_column_shares([3.0, 2.0]))
            .with_time_panel(
                // Following the newest data: a live run's plots scroll with it, and a
                // saved one opens at its end.
                TimePanel::new()
                    .with_timeline(paths::TIMELINE)
                    .with_play_state(PlayState::Following)
                    .with_state(PanelState::Collapsed),
            )
            .with_blueprint_panel(BlueprintPanel::new().with_state(PanelState::Collapsed))
            .with_selection_panel(SelectionPanel::new().with_state(PanelState::Collapsed));
    (blueprint, properties)
}

/// The main area's tabs in their one order, [`View::ALL`]'s, turned so that the
/// first view shown leads (an active tab can name only a view).
fn main_tabs(shown: &Shown, properties: &mut Vec<Property>) -> Vec<ContainerLike> {
    let modes = shown.modes.as_slice();
    let mut tabs = vec![
        machine_tab(shown, properties),
        contact_tab(shown, properties),
        surface_tab(shown, properties),
        grit_tab(shown, properties),
    ];
    tabs.extend(
        super::spectrum::SIGNALS
            .iter()
            .map(|(signal, legend)| spectra_tab(signal, legend, modes, properties)),
    );
    let first = View::ALL
        .iter()
        .position(|v| *v == shown.first)
        .unwrap_or(0);
    tabs.rotate_left(first);
    tabs
}

/// Both machines in 3D; the close-up's marks and the relief's legend belong to their
/// own views.
fn machine_tab(shown: &Shown, properties: &mut Vec<Property>) -> ContainerLike {
    let modes = shown.modes.as_slice();
    let contents: Vec<String> = std::iter::once(format!("+ /{}/**", paths::MACHINE))
        .chain(modes.iter().flat_map(|m| {
            [
                format!("- /{}/{}/**", paths::machine(*m), paths::CONTACT),
                format!("- /{}/{}/**", paths::machine(*m), paths::SURFACE_LEGEND),
            ]
        }))
        .collect();
    spatial(
        Spatial3DView::new(machine_title(&shown.exaggeration))
            .with_origin(paths::rooted(paths::MACHINE))
            .with_contents(contents),
        eye(modes),
        true,
        properties,
    )
}

/// Each machine's contact close-up.
fn contact_tab(shown: &Shown, properties: &mut Vec<Property>) -> ContainerLike {
    let relief = shown_factor(shown.exaggeration.relief);
    let views: Vec<ContainerLike> = shown
        .modes
        .iter()
        .map(|m| {
            let root = paths::rooted(&paths::machine(*m));
            spatial(
                Spatial3DView::new(format!(
                    "contact, {}: the wheel's motion against the work, the relief and the wheel's waviness up to ×{relief}; forces {} mm/N",
                    m.name(),
                    shown_factor(CONTACT_FORCE_SCALE_M_PER_N * 1e3)
                ))
                .with_origin(format!("{root}/{}", paths::CONTACT))
                .with_contents([
                    format!("+ {root}/{}/**", paths::CONTACT),
                    format!("+ {root}/{}/**", paths::SURFACE),
                    format!("- {root}/{}/**", paths::SURFACE_LEGEND),
                ]),
                contact_eye(),
                false,
                properties,
            )
        })
        .collect();
    Horizontal::new(views).with_name("contact close-up").into()
}

/// Each workpiece's ground surface from above.
fn surface_tab(shown: &Shown, properties: &mut Vec<Property>) -> ContainerLike {
    let relief = shown_factor(shown.exaggeration.relief);
    let views: Vec<ContainerLike> = shown
        .modes
        .iter()
        .map(|m| {
            spatial(
                Spatial3DView::new(format!(
                    "ground surface, {}: heights up to ×{relief} from the pass's mean level (the legend says), one colour scale for both",
                    m.name()
                ))
                .with_origin(format!("/{}/{}", paths::machine(*m), paths::SURFACE)),
                surface_eye(),
                false,
                properties,
            )
        })
        .collect();
    Horizontal::new(views).with_name("ground surface").into()
}

/// Each run's grit and chip, on bounds that fit the drawing.
fn grit_tab(shown: &Shown, properties: &mut Vec<Property>) -> ContainerLike {
    let views: Vec<ContainerLike> = shown
        .modes
        .iter()
        .map(|m| {
            let view = ContainerLike::from(
                Spatial2DView::new(format!(
                    "one grit, {}: heights and the chip magnified (factors in the drawing)",
                    m.name(),
                ))
                .with_origin(format!("/{}", super::grit::root(*m))),
            );
            if let ContainerLike::View(v) = &view {
                let (x, y) = shown.grit.bounds_mm();
                // Dark in either theme: the work's surface is drawn in white.
                properties.push((
                    v.blueprint_path(),
                    "Background",
                    Box::new(Background::new(BackgroundKind::SolidColor).with_color([44, 47, 52])),
                ));
                properties.push((
                    v.blueprint_path(),
                    "VisualBounds2D",
                    Box::new(VisualBounds2D::new(rerun::datatypes::Range2D {
                        x_range: [f64::from(x[0]), f64::from(x[1])].into(),
                        y_range: [f64::from(y[0]), f64::from(y[1])].into(),
                    })),
                ));
            }
            view
        })
        .collect();
    Horizontal::new(views).with_name("one grit").into()
}

/// A plot of fast motion: the last 50 ms at the time cursor.
fn fast(title: &str, names: &[&str], properties: &mut Vec<Property>) -> ContainerLike {
    rolling(
        series_view(&format!("{title}, last 50 ms"), names),
        properties,
    )
}

/// The plots on the right, in three groups of tabs: the motion, the forces (with the
/// differences and β in a comparison), and the depth, the chip and the controls.
fn plot_tabs(compare: bool, properties: &mut Vec<Property>) -> Vertical {
    let mut motion = vec![
        fast(
            "relative z less its pass mean (µm)",
            &[DYNAMIC_Z_REL],
            properties,
        ),
        fast("relative z (µm)", &["z_rel"], properties),
        fast(
            "wheel z3 and workpiece z (µm)",
            &["wheel_z", "workpiece_z"],
            properties,
        ),
        fast("relative x (µm)", &["x_rel"], properties),
    ];
    let mut forces = vec![
        fast("F_n (N)", &["f_n"], properties),
        fast("F_t (N)", &["f_t"], properties),
        series_view("running mean F_n (N)", &[MEAN_FN]).into(),
    ];
    if compare {
        let [(z, z_legend), (f, f_legend)] = DIFFERENCES;
        let difference = |name: &str, legend: &str, properties: &mut Vec<Property>| {
            rolling(
                TimeSeriesView::new(format!("{legend}, last 50 ms"))
                    .with_contents([format!("/{}/{DIFFERENCE}/{name}", paths::PLOTS)]),
                properties,
            )
        };
        motion.insert(1, difference(z, z_legend, properties));
        forces.insert(0, difference(f, f_legend, properties));
        forces.push(series_view("running β = mean F_n vib / conv", &[BETA]).into());
    }
    let chip = [
        "one grit's largest chip thickness (µm)",
        "one grit's contact length (mm)",
        "chip's profile line against n (°)",
    ];
    // The depth's legend top right: its first passes, which lessons ask to watch, are
    // bottom left, and spark-out leaves the top right empty.
    let depth = ContainerLike::from(series_view("depth of cut (µm)", &["depth"]));
    if let ContainerLike::View(v) = &depth {
        properties.push((
            v.blueprint_path(),
            "PlotLegend",
            Box::new(PlotLegend::new().with_corner(
                rerun::external::re_sdk_types::blueprint::components::Corner2D::RightTop,
            )),
        ));
    }
    let mut rest = vec![depth];
    for (title, (name, _)) in chip.iter().zip(super::grit::SERIES) {
        rest.push(fast(title, &[name], properties));
    }
    rest.push(fast("workpiece speed (m/min)", &["v_w"], properties));
    rest.push(
        TimeSeriesView::new("controls (steps)")
            .with_origin(paths::rooted(paths::CONTROLS))
            .into(),
    );
    Vertical::new([
        Tabs::new(motion).into(),
        Tabs::new(forces).into(),
        Tabs::new(rest).into(),
    ])
}

/// Every series of a run: entity name and legend.
fn run_series() -> impl Iterator<Item = (&'static str, &'static str)> {
    QUANTITIES.iter().map(|q| (q.name, q.legend)).chain([
        (MEAN_FN, "running mean of F_n (N)"),
        (DYNAMIC_Z_REL, "z_rel less its pass mean (µm)"),
    ])
}

/// Names and colours of every series, logged once. Static: a plot of the last 50 ms
/// finds no name logged before its window (and then shows the entity's leaf only).
pub fn log_styles(rec: &RecordingStream) -> Result<(), RecordingStreamError> {
    for mode in [Mode::Conventional, Mode::Vibratory] {
        for (name, _) in run_series() {
            rec.log_static(
                plots::path(name, mode),
                &SeriesLines::update_fields()
                    .with_colors([color(mode)])
                    .with_widths([1.5]),
            )?;
        }
        log_run_names(rec, mode, mode.name())?;
    }
    for (name, legend) in run_series() {
        rec.log_static(
            plots::run_path(name, plots::CONTROL),
            &SeriesLines::new()
                .with_names([format!("control, without the scene's changes – {legend}")])
                .with_colors([CONTROL_GREY])
                .with_widths([1.5]),
        )?;
    }
    for mode in [Mode::Conventional, Mode::Vibratory] {
        for row in CONTROLS {
            rec.log_static(
                paths::control(row.plot.entity, mode),
                &SeriesLines::update_fields()
                    .with_colors([color(mode)])
                    .with_interpolation_mode(rerun::components::InterpolationMode::StepAfter),
            )?;
        }
    }
    for (name, legend) in DIFFERENCES {
        rec.log_static(
            format!("{}/{DIFFERENCE}/{name}", paths::PLOTS),
            &SeriesLines::new()
                .with_names([legend])
                .with_colors([[40, 160, 60]])
                .with_widths([1.5]),
        )?;
    }
    rec.log_static(
        format!("{}/{BETA}", paths::PLOTS),
        &SeriesLines::new()
            .with_names(["β (running)"])
            .with_colors([[40, 160, 60]])
            .with_widths([2.0]),
    )
}

/// The legends of a run's series, `run` naming it: its mode, or after a live
/// switch the mode and the switch. Static, and so the run's name over its whole
/// time line (a name logged in time would leave the 50 ms windows without one).
pub fn log_run_names(
    rec: &RecordingStream,
    mode: Mode,
    run: &str,
) -> Result<(), RecordingStreamError> {
    for (name, legend) in run_series() {
        rec.log_static(
            plots::path(name, mode),
            &SeriesLines::update_fields().with_names([format!("{run} – {legend}")]),
        )?;
    }
    for row in CONTROLS {
        rec.log_static(
            paths::control(row.plot.entity, mode),
            &SeriesLines::update_fields().with_names([format!("{run} – {}", row.plot.legend)]),
        )?;
    }
    Ok(())
}

pub fn log_controls(
    rec: &RecordingStream,
    mode: Mode,
    t_s: f64,
    state: &ControlState,
) -> Result<(), RecordingStreamError> {
    rec.set_duration_secs(paths::TIMELINE, t_s);
    for row in CONTROLS {
        rec.log(
            paths::control(row.plot.entity, mode),
            &rerun::Scalars::new([(row.get)(state) * row.plot.factor]),
        )?;
    }
    Ok(())
}

pub fn log_event(
    rec: &RecordingStream,
    t_s: f64,
    message: &str,
    warning: bool,
) -> Result<(), RecordingStreamError> {
    rec.set_duration_secs(paths::TIMELINE, t_s);
    let level = if warning { "WARN" } else { "INFO" };
    rec.log(paths::EVENTS, &TextLog::new(message).with_level(level))
}

fn scene_markdown(scene: &Scene, shown: &Shown) -> String {
    let p = &scene.process;
    let e = &scene.exciter;
    let amplitude = match (e.displacement_amplitude_um, e.force_amplitude_n) {
        (Some(x), _) => format!("{x} µm"),
        (None, Some(f)) => format!("A2 = {f} N"),
        (None, None) => "none".into(),
    };
    format!(
        "# vibrogrind\n\n\
         Conventional (orange) and vibratory (blue) surface grinding.\n\n\
         **Machine:** {factors}; the table's feed is true to scale and {travel}. \
         Arrows, all at {fscale} mm/N in front of the wheel: F_n (red) and F_t (amber) on the wheel at the contact, \
         unbalance (violet), gyroscopic force (teal) and exciter force (red, at the oscillating table); \
         one too small to see is magnified by a power of ten and its label says so (hover an arrow for its value).\n\n\
         **Contact close-up:** the wheel rides the workpiece at the contact, raised by the relative motion's dynamic part \
         (z_rel less its pass mean) ×{relief}, the scale of the relief it leaves, seen along the spindle about 8 mm wide; \
         the dark line on the workpiece's edge is the profile it leaves, the red arc the contact length √(a·d_s), \
         the blue ring on the rim the wheel's own waviness W(θ) ×{relief} (the second delay).\n\n\
         **Ground surface:** {line}, its heights ×{relief} from the mean level of the pass that left them, coloured \
         from purple below to green above on one scale for both machines, ±{range} µm at the start, widened in 1–2–5 \
         steps as the waviness grows so that at most {saturated}% of the surface saturates (its legend gives the range).\n\n\
         | parameter | value |\n|---|---|\n\
         | wheel | d_s = {d} mm, b_D = {b} mm, v_s = {vs} m/s, A_0 = {a0} µm |\n\
         | feed v0 | {v0} m/min |\n\
         | set depth a_n | {an} mm in {gp} pass(es), then spark-out |\n\
         | pass | {passes}; wheel revolution τ_s = {ts:.4} s |\n\
         | exciter (vibratory) | {amp} at {f} Hz{reaction} |\n\
         | eq. 13 | K·C = {kc} N/mm², ε = {eps}, μ = {mu} |\n\
         | contact k3 | {k3:.3e} N/m ({law:?}); filter over the contact length: {filter}; surface indexed by {surface} |\n\
         | solver | {solver}, to {t_end} s |\n",
        factors = shown.exaggeration.describe(),
        fscale = shown_factor(MACHINE_FORCE_SCALE_M_PER_N * 1e3),
        relief = shown_factor(shown.exaggeration.relief),
        range = super::relief::MIN_COLOR_RANGE_M * 1e6,
        saturated = super::relief::SATURATED_SHARE * 100.0,
        travel = match p.passes {
            crate::scene::PassPattern::Continuous => {
                "each pass starts the workpiece again at the wheel"
            }
            crate::scene::PassPattern::Reciprocating => {
                "the table runs past each end of the workpiece and reverses there"
            }
        },
        line = match p.surface {
            crate::scene::SurfaceIndex::Time => {
                "the surface the wheel leaves (ζ, placed by the table's travel in its pass)"
            }
            crate::scene::SurfaceIndex::Position => {
                "the surface the wheel leaves, and the model's own profile after each pass"
            }
        },
        d = scene.wheel.diameter_mm,
        b = scene.wheel.width_mm,
        vs = scene.wheel.speed_m_per_s,
        a0 = scene.wheel.eccentricity_um,
        v0 = p.feed_m_per_min,
        an = p.depth_of_cut_mm,
        gp = p.grinding_passes,
        passes = match (p.passes, p.overrun_mm) {
            (crate::scene::PassPattern::Reciprocating, Some(o)) => format!(
                "reciprocating, {o} mm overrun: a stroke of {:.4} s, one way {:.4} s over the work",
                (p.workpiece_length_mm + 3.0 * o) * 1e-3 / (p.feed_m_per_min / 60.0),
                crate::model::workpiece_delay_s(scene)
            ),
            _ => format!(
                "continuous, τ_p = {:.4} s",
                crate::model::workpiece_delay_s(scene)
            ),
        },
        ts = crate::model::wheel_delay_s(scene),
        amp = amplitude,
        f = e.frequency_hz,
        kc = p.force_coefficient_n_per_mm2,
        eps = p.epsilon,
        mu = p.force_ratio,
        k3 = scene.contact.k3_n_per_m,
        filter = scene.contact.filter.name(),
        surface = p.surface.name(),
        reaction = if e.reaction_on_table {
            ", its reaction on the grinder table"
        } else {
            ""
        },
        law = scene.contact.law,
        solver = scene.solver.describe(),
        t_end = scene.t_end_s,
    )
}

pub fn log_scene_text(
    rec: &RecordingStream,
    scene: &Scene,
    shown: &Shown,
) -> Result<(), RecordingStreamError> {
    rec.set_duration_secs(paths::TIMELINE, 0.0);
    rec.log(
        paths::INFO,
        &TextDocument::from_markdown(scene_markdown(scene, shown)),
    )
}

/// The scene text followed by the metrics of every run, logged at the end.
pub fn log_summary(
    rec: &RecordingStream,
    scene: &Scene,
    shown: &Shown,
    runs: &[(String, &RunMetrics)],
) -> Result<(), RecordingStreamError> {
    let mut md = scene_markdown(scene, shown);
    md.push_str("\n## Results\n\n| | ");
    md.push_str(
        &runs
            .iter()
            .map(|(title, _)| title.as_str())
            .collect::<Vec<_>>()
            .join(" | "),
    );
    md.push_str(" |\n|---|");
    md.push_str(&"---|".repeat(runs.len()));
    md.push('\n');
    let row = |md: &mut String, label: &str, f: &dyn Fn(&RunMetrics) -> String| {
        md.push_str(&format!("| {label} |"));
        for (_, m) in runs {
            md.push_str(&format!(" {} |", f(m)));
        }
        md.push('\n');
    };
    row(&mut md, "mean F_n (N)", &|m| format!("{:.3}", m.mean_fn_n));
    row(&mut md, "depth removed / set (µm)", &|m| {
        format!("{:.3} / {:.3}", m.actual_depth_um, m.set_depth_um)
    });
    row(&mut md, "material removed (mm³)", &|m| {
        format!("{:.4}", m.material_removed_mm3)
    });
    row(&mut md, "G-ratio", &|m| {
        m.g_ratio.map_or("–".into(), |g| format!("{g:.2}"))
    });
    let passes = runs.iter().map(|(_, m)| m.passes.len()).max().unwrap_or(0);
    for k in 0..passes {
        row(&mut md, &format!("pass {k}: RMS / p-p z_rel (µm)"), &|m| {
            m.passes.get(k).map_or("–".into(), |p| {
                format!("{:.4} / {:.4}", p.rms_z_rel_um, p.p2p_z_rel_um)
            })
        });
    }
    let of = |mode: Mode| runs.iter().find(|(_, m)| m.mode == mode).map(|(_, m)| *m);
    if let (Some(c), Some(v)) = (of(Mode::Conventional), of(Mode::Vibratory))
        && runs.len() == 2
        && c.mean_fn_n > 0.0
    {
        md.push_str(&format!(
            "\n**Dynamic relief β = {:.5}** (mean F_n vibratory / conventional). The paper measured β ≈ 0.5; \
             see docs/model.md for why the lumped model gives almost 1.\n",
            v.beta_against(c)
        ));
    }
    let t_end = runs.iter().map(|(_, m)| m.sim_time_s).fold(0.0, f64::max);
    rec.set_duration_secs(paths::TIMELINE, t_end);
    rec.log(paths::INFO, &TextDocument::from_markdown(md))
}
