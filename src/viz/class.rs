//! A class run from the browser (`vibrogrind class`): beside the web viewer, a control
//! page that every student opens and only the teacher's copy (its URL carries a token
//! printed in the terminal) may use, until the teacher hands the controls over.
//!
//! The page is plain HTML and JavaScript shipped inside the binary (`class.html`);
//! it builds its controls from [`CONTROLS`], so that a new control needs no new HTML.
//! Every change it asks for becomes the same [`Command`] the terminal's keys send,
//! checked the same way; a request without the token gets HTTP 403 and changes
//! nothing. The server is axum on a tokio runtime of its own.

use std::net::{IpAddr, TcpListener};
use std::sync::{Arc, Mutex, PoisonError};

use axum::extract::{Query, State};
use axum::http::StatusCode;
use axum::response::{Html, IntoResponse, Json, Response};
use axum::routing::{get, post};
use crossbeam_channel::{Receiver, Sender};
use serde::{Deserialize, Serialize};

use crate::scene::{CONTROLS, Caption, ControlRow, Kind, limits};
use crate::session::{Command, Pace, Status};

/// The control page.
const PAGE: &str = include_str!("class.html");

/// What the class asks of the run: the teacher's start, or a command for it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Request {
    Start,
    Command(Command),
}

/// What the page and the terminal know of the run.
#[derive(Debug, Default)]
struct Shared {
    started: bool,
    ended: bool,
    status: Option<Status>,
    last_change: Option<String>,
    students_control: bool,
}

/// The server's state behind its routes.
#[derive(Clone)]
struct App {
    shared: Arc<Mutex<Shared>>,
    requests: Sender<Request>,
    token: Arc<str>,
    scene: Arc<str>,
    viewer_url: Arc<str>,
    student_url: Arc<str>,
    captions: Arc<[Caption]>,
    /// Each control's value when the run starts: the sliders reach three times it.
    initial: Arc<[f64]>,
    /// Where each refusal and change is said in the terminal too.
    said: Sender<String>,
}

impl App {
    fn lock(&self) -> std::sync::MutexGuard<'_, Shared> {
        self.shared.lock().unwrap_or_else(PoisonError::into_inner)
    }
}

/// A running class server; it stops when dropped.
pub struct ClassServer {
    shared: Arc<Mutex<Shared>>,
    requests: Receiver<Request>,
    said: Receiver<String>,
    stop: Option<tokio::sync::oneshot::Sender<()>>,
    thread: Option<std::thread::JoinHandle<()>>,
    pub teacher_url: String,
    pub student_url: String,
}

impl std::fmt::Debug for ClassServer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ClassServer")
            .field("student_url", &self.student_url)
            .finish_non_exhaustive()
    }
}

/// What the class page is about.
#[derive(Debug, Clone)]
pub struct ClassOptions {
    pub bind: IpAddr,
    pub port: u16,
    /// The host in the URLs printed (this machine's address as others reach it).
    pub host: String,
    pub token: String,
    pub scene: String,
    pub viewer_url: String,
    pub captions: Vec<Caption>,
    /// Each row of [`CONTROLS`]'s value in the scene.
    pub initial: Vec<f64>,
}

impl ClassServer {
    /// Serves the control page on `opts.port`, or says why not.
    pub fn start(opts: ClassOptions) -> Result<Self, super::web::WebError> {
        let listener = TcpListener::bind((opts.bind, opts.port)).map_err(|e| {
            if e.kind() == std::io::ErrorKind::AddrInUse {
                super::web::WebError::PortInUse {
                    bind: opts.bind,
                    port: opts.port,
                }
            } else {
                super::web::WebError::Listen {
                    bind: opts.bind,
                    port: opts.port,
                    cause: e,
                }
            }
        })?;
        let viewer = |e: std::io::Error| super::web::WebError::Viewer(e.to_string());
        listener.set_nonblocking(true).map_err(viewer)?;
        let base = format!("http://{}:{}/", opts.host, opts.port);
        let student_url = base.clone();
        let teacher_url = format!("{base}?token={}", opts.token);
        let shared = Arc::new(Mutex::new(Shared::default()));
        let (requests_tx, requests) = crossbeam_channel::unbounded();
        let (said_tx, said) = crossbeam_channel::unbounded();
        let app = App {
            shared: Arc::clone(&shared),
            requests: requests_tx,
            token: opts.token.into(),
            scene: opts.scene.into(),
            viewer_url: opts.viewer_url.into(),
            student_url: student_url.clone().into(),
            captions: opts.captions.into(),
            initial: opts.initial.into(),
            said: said_tx,
        };
        let router = axum::Router::new()
            .route("/", get(page))
            .route("/api/state", get(state))
            .route("/api/command", post(command))
            .with_state(app);
        let runtime = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .map_err(viewer)?;
        let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
        let thread = std::thread::Builder::new()
            .name("vibrogrind-class".into())
            .spawn(move || {
                runtime.block_on(async move {
                    let Ok(listener) = tokio::net::TcpListener::from_std(listener) else {
                        return;
                    };
                    let _ = axum::serve(listener, router)
                        .with_graceful_shutdown(async {
                            stopped.await.ok();
                        })
                        .await;
                });
            })
            .map_err(viewer)?;
        Ok(Self {
            shared,
            requests,
            said,
            stop: Some(stop),
            thread: Some(thread),
            teacher_url,
            student_url,
        })
    }

    /// The class's requests, in the order they came.
    pub fn requests(&self) -> &Receiver<Request> {
        &self.requests
    }

    /// What the page answered (a refusal, a change), to say in the terminal too.
    pub fn said(&self) -> &Receiver<String> {
        &self.said
    }

    /// The run has started (the page stops offering the start).
    pub fn started(&self) {
        self.lock().started = true;
    }

    /// The run's latest status; a refusal in it (a change the run did not apply) is
    /// the page's last change.
    pub fn status(&self, status: Status) {
        let mut shared = self.lock();
        let before = shared.status.as_ref().and_then(|s| s.message.as_ref());
        if let Some(why) = status.message.as_ref().filter(|m| Some(*m) != before) {
            shared.last_change = Some(format!("not applied: {why}"));
        }
        shared.status = Some(status);
    }

    /// The run has ended: every later request is answered with why it does nothing.
    pub fn ended(&self) {
        self.lock().ended = true;
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Shared> {
        self.shared.lock().unwrap_or_else(PoisonError::into_inner)
    }
}

impl Drop for ClassServer {
    fn drop(&mut self) {
        if let Some(stop) = self.stop.take() {
            stop.send(()).ok();
        }
        if let Some(thread) = self.thread.take() {
            thread.join().ok();
        }
    }
}

async fn page() -> Html<&'static str> {
    Html(PAGE)
}

#[derive(Deserialize)]
struct TokenQuery {
    #[serde(default)]
    token: String,
}

/// One control as the page draws it.
#[derive(Serialize)]
struct ControlView {
    name: &'static str,
    label: &'static str,
    kind: &'static str,
    keys: Vec<String>,
    unit: &'static str,
    value: f64,
    shown: String,
    min: f64,
    max: f64,
    step: f64,
    step_shown: String,
}

#[derive(Serialize)]
struct StateView {
    scene: String,
    viewer_url: String,
    student_url: String,
    teacher: bool,
    may_control: bool,
    students_control: bool,
    started: bool,
    ended: bool,
    paused: bool,
    t_s: f64,
    t_end_s: f64,
    speed: String,
    controls: Vec<ControlView>,
    last_change: Option<String>,
    caption: Option<String>,
}

fn control_view(row: &ControlRow, status: Option<&Status>, initial: f64) -> ControlView {
    let state = status.and_then(|s| s.runs.first()).map(|r| r.controls);
    let value = state.map_or(initial, |s| (row.get)(&s));
    let shown = state.map_or_else(|| limits::shown(initial), |s| row.shown(&s));
    match row.kind {
        Kind::Switch { key, .. } => ControlView {
            name: row.name,
            label: row.label,
            kind: "switch",
            keys: vec![key.to_string()],
            unit: "",
            value,
            shown,
            min: 0.0,
            max: 1.0,
            step: 1.0,
            step_shown: String::new(),
        },
        Kind::Number {
            unit,
            scene_key,
            keys: (lower, raise),
            step,
            ..
        } => {
            let limit = limits::limit(scene_key);
            let lo = limit.map_or(0.0, |l| l.lo.max(0.0));
            // A slider over the whole range of a limit would be too coarse to use.
            let reach = if initial.is_finite() && initial > 0.0 {
                3.0 * initial
            } else {
                20.0 * step
            };
            let hi = limit.map_or(reach, |l| l.hi.min(reach));
            ControlView {
                name: row.name,
                label: row.label,
                kind: "number",
                keys: vec![lower.to_string(), raise.to_string()],
                unit,
                value,
                shown,
                min: lo,
                max: hi,
                step,
                step_shown: format!("{} {unit}", limits::shown(step)),
            }
        }
    }
}

async fn state(State(app): State<App>, Query(q): Query<TokenQuery>) -> Json<StateView> {
    let teacher = q.token == *app.token;
    let shared = app.lock();
    let status = shared.status.as_ref();
    let t_s = status.map_or(0.0, |s| s.t_s);
    // The session's caption with the runs' figures; before the runs have all
    // reached the next one, the scene's, its figures still to come.
    let filled = status.and_then(|s| s.caption.clone());
    let scene_caption = app.captions.iter().rfind(|c| c.t_s <= t_s + 1e-9);
    let caption = match (filled, scene_caption) {
        (Some((t, text)), Some(c)) if t + 1e-9 >= c.t_s => Some(caption_text(&text)),
        (_, Some(c)) => Some(caption_text(&c.text)),
        (Some((_, text)), None) => Some(caption_text(&text)),
        (None, None) => None,
    };
    Json(StateView {
        scene: app.scene.to_string(),
        viewer_url: app.viewer_url.to_string(),
        student_url: app.student_url.to_string(),
        teacher,
        may_control: teacher || shared.students_control,
        students_control: shared.students_control,
        started: shared.started,
        ended: shared.ended,
        paused: status.is_some_and(|s| s.paused),
        t_s,
        t_end_s: status.map_or(0.0, |s| s.t_end_s),
        speed: status.map_or_else(String::new, |s| match s.pace {
            Pace::Max => "as fast as it goes".into(),
            Pace::Speed(v) => format!("{} × real time", limits::shown(v)),
        }),
        controls: CONTROLS
            .iter()
            .zip(app.initial.iter())
            .map(|(row, &v)| control_view(row, status, v))
            .collect(),
        last_change: shared.last_change.clone(),
        caption,
    })
}

/// A caption as the page shows it: its emphasis marks removed, and the
/// placeholders of one the runs have not yet reached as an ellipsis.
fn caption_text(text: &str) -> String {
    let mut out = String::new();
    let mut in_placeholder = false;
    for c in text.chars() {
        match c {
            '{' => {
                in_placeholder = true;
                out.push('…');
            }
            '}' => in_placeholder = false,
            '*' => {}
            _ if !in_placeholder => out.push(c),
            _ => {}
        }
    }
    out
}

#[derive(Deserialize)]
struct CommandBody {
    #[serde(default)]
    token: String,
    action: String,
    #[serde(default)]
    key: Option<String>,
    #[serde(default)]
    name: Option<String>,
    #[serde(default)]
    value: Option<f64>,
    #[serde(default)]
    on: Option<bool>,
}

#[derive(Serialize)]
struct Answer {
    ok: bool,
    note: String,
}

fn answer(code: StatusCode, ok: bool, note: impl Into<String>) -> Response {
    (
        code,
        Json(Answer {
            ok,
            note: note.into(),
        }),
    )
        .into_response()
}

async fn command(State(app): State<App>, Json(body): Json<CommandBody>) -> Response {
    let teacher = body.token == *app.token;
    let mut shared = app.lock();
    if body.action == "handover" {
        if !teacher {
            return answer(
                StatusCode::FORBIDDEN,
                false,
                "only the teacher's page hands the controls over",
            );
        }
        shared.students_control = body.on.unwrap_or(false);
        let note = if shared.students_control {
            "the students' pages may change the run now"
        } else {
            "the controls are the teacher's again"
        };
        app.said.send(note.into()).ok();
        return answer(StatusCode::OK, true, note);
    }
    if !(teacher || shared.students_control) {
        return answer(
            StatusCode::FORBIDDEN,
            false,
            "this page watches only: the teacher controls the run",
        );
    }
    let t_s = shared.status.as_ref().map_or(0.0, |s| s.t_s);
    if shared.ended {
        let note = format!(
            "the run ended at t = {t_s:.3} s: nothing changes now (the viewer can still be scrubbed)"
        );
        app.said.send(note.clone()).ok();
        return answer(StatusCode::OK, false, note);
    }
    let request = match body.action.as_str() {
        "start" if shared.started => {
            return answer(StatusCode::OK, false, "the run has started already");
        }
        "start" => Request::Start,
        _ if !shared.started => {
            return answer(
                StatusCode::OK,
                false,
                "the run waits for its start: press Start first",
            );
        }
        "pause" => Request::Command(Command::TogglePause),
        "restart" => Request::Command(Command::Restart),
        "faster" | "slower" => {
            let Some(Pace::Speed(v)) = shared.status.as_ref().map(|s| s.pace) else {
                return answer(
                    StatusCode::OK,
                    false,
                    "the run goes as fast as it can: its speed is not set",
                );
            };
            let v = if body.action == "faster" {
                v * 2.0
            } else {
                v / 2.0
            };
            Request::Command(Command::Speed(Pace::Speed(v)))
        }
        "key" | "set" => {
            let Some(state) = shared
                .status
                .as_ref()
                .and_then(|s| s.runs.first())
                .map(|r| r.controls)
            else {
                return answer(StatusCode::OK, false, "the run has not reported yet");
            };
            let control = match (body.action.as_str(), &body.key, &body.name, body.value) {
                ("key", Some(key), _, _) => key
                    .chars()
                    .next()
                    .and_then(|c| CONTROLS.iter().find_map(|r| r.on_key(c, &state))),
                ("set", _, Some(name), Some(v)) => ControlRow::named(name).map(|r| (r.set)(v)),
                _ => None,
            };
            let Some(control) = control else {
                return answer(StatusCode::BAD_REQUEST, false, "no such control");
            };
            if let Err(why) = control.check() {
                let note = format!("refused: {why}");
                app.said.send(note.clone()).ok();
                return answer(StatusCode::OK, false, note);
            }
            let change = format!("{} at t = {t_s:.3} s", control.describe());
            shared.last_change = Some(change.clone());
            app.said.send(change.clone()).ok();
            Request::Command(Command::Control(control))
        }
        _ => return answer(StatusCode::BAD_REQUEST, false, "no such action"),
    };
    drop(shared);
    if app.requests.send(request).is_err() {
        return answer(StatusCode::OK, false, "the run is over");
    }
    answer(StatusCode::OK, true, "")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_caption_hides_its_placeholders() {
        assert_eq!(
            caption_text("The first pass cut {depth_um} µm, **not** 5 µm"),
            "The first pass cut … µm, not 5 µm"
        );
    }
}
