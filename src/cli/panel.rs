//! The live control panel in the terminal, beside the viewer: keys become
//! [`Command`]s for the simulation thread, and its [`Status`] is drawn a few times a
//! second. Values out of range are refused here, with a message, and never sent.

use std::io::Write;
use std::time::Duration;

use crossbeam_channel::{Receiver, Sender};
use crossterm::event::{self, Event, KeyCode, KeyEventKind, KeyModifiers};
use crossterm::{cursor, execute, terminal};
use vibrogrind::scene::{CONTROLS, ControlRow};
use vibrogrind::session::{Command, Exaggeration, Pace, Status};

/// The keys of the panel itself, beside those of the controls (`CONTROLS`).
const PANEL_KEYS: &str = "x/X deflections /2 x2   o/O exciter motion /2 x2   z/Z relief /2 x2\r\n\
                          -/+ playback speed /2 x2   space pause/resume   r restart   q quit";

/// What every key does: the controls' keys, three to a line, then the panel's own.
fn help() -> String {
    let controls: Vec<String> = CONTROLS.iter().map(ControlRow::help).collect();
    let lines: Vec<String> = controls.chunks(3).map(|c| c.join("   ")).collect();
    format!("{}\r\n{PANEL_KEYS}", lines.join("\r\n"))
}

/// Restores the terminal however the panel ends.
struct RawMode;

impl Drop for RawMode {
    fn drop(&mut self) {
        let _ = terminal::disable_raw_mode();
        let _ = execute!(std::io::stdout(), cursor::Show);
        println!();
    }
}

/// Runs until the user quits or the run ends (the status channel closes).
pub fn run(
    commands: &Sender<Command>,
    status: &Receiver<Status>,
    exaggeration: Exaggeration,
) -> std::io::Result<()> {
    terminal::enable_raw_mode()?;
    let _raw = RawMode;
    execute!(std::io::stdout(), cursor::Hide)?;
    let mut last: Option<Status> = None;
    let mut note = String::new();
    let mut exaggeration = exaggeration;
    loop {
        match status.recv_timeout(Duration::from_millis(50)) {
            Ok(s) => last = Some(s),
            Err(crossbeam_channel::RecvTimeoutError::Disconnected) => return Ok(()),
            Err(crossbeam_channel::RecvTimeoutError::Timeout) => {}
        }
        while event::poll(Duration::ZERO)? {
            let Event::Key(key) = event::read()? else {
                continue;
            };
            if key.kind != KeyEventKind::Press {
                continue;
            }
            let ctrl_c =
                key.code == KeyCode::Char('c') && key.modifiers.contains(KeyModifiers::CONTROL);
            let command = match (key.code, &last) {
                _ if ctrl_c => Some(Command::Quit),
                (KeyCode::Char('q'), _) => Some(Command::Quit),
                (KeyCode::Char(' '), _) => Some(Command::TogglePause),
                (KeyCode::Char('r'), _) => Some(Command::Restart),
                (KeyCode::Char(c @ ('x' | 'X' | 'o' | 'O' | 'z' | 'Z')), _) => {
                    let f = if c.is_ascii_lowercase() { 0.5 } else { 2.0 };
                    let e = &mut exaggeration;
                    let factor = match c.to_ascii_lowercase() {
                        'x' => &mut e.deflections,
                        'o' => &mut e.imposed_motion,
                        _ => &mut e.relief,
                    };
                    // The exciter's motion may be drawn true to scale (×1), the rest not below.
                    *factor = (*factor * f).clamp(1.0, 1e6);
                    Some(Command::Exaggerate(exaggeration))
                }
                (KeyCode::Char(c @ ('+' | '-')), Some(s)) => match s.pace {
                    Pace::Speed(v) => Some(Command::Speed(Pace::Speed(if c == '+' {
                        v * 2.0
                    } else {
                        v / 2.0
                    }))),
                    Pace::Max => None,
                },
                (KeyCode::Char(c), Some(s)) => {
                    s.runs.first().map(|r| r.controls).and_then(|state| {
                        let control = CONTROLS.iter().find_map(|r| r.on_key(c, &state))?;
                        match control.check() {
                            Ok(()) => {
                                note = control.describe();
                                // Shown at once; the next report confirms it.
                                if let Some(s) = last.as_mut() {
                                    for run in &mut s.runs {
                                        run.controls = run.controls.with(control);
                                    }
                                }
                                Some(Command::Control(control))
                            }
                            Err(why) => {
                                note = format!("refused: {why}");
                                None
                            }
                        }
                    })
                }
                _ => None,
            };
            if let Some(command) = command {
                if commands.send(command).is_err() {
                    return Ok(());
                }
                if command == Command::Quit {
                    return Ok(());
                }
            }
        }
        if let Some(s) = &last {
            draw(s, &note, &exaggeration)?;
        }
    }
}

fn draw(s: &Status, note: &str, exaggeration: &Exaggeration) -> std::io::Result<()> {
    let mut out = std::io::stdout().lock();
    execute!(
        out,
        cursor::MoveTo(0, 0),
        terminal::Clear(terminal::ClearType::All)
    )?;
    let pace = match s.pace {
        Pace::Max => "max".to_string(),
        Pace::Speed(v) => format!("{v}x real time"),
    };
    write!(
        out,
        "vibrogrind  t = {:.4} / {} s  {}  playback {pace}  (real-time factor {:.3})\r\n3D view: {}\r\n\r\n",
        s.t_s,
        s.t_end_s,
        if s.paused { "PAUSED" } else { "running" },
        s.realtime_factor,
        exaggeration.describe()
    )?;
    for run in &s.runs {
        let values: Vec<String> = CONTROLS
            .iter()
            .map(|r| format!("{} {}", r.label, r.shown(&run.controls)))
            .collect();
        write!(
            out,
            "{:<13} {}\r\n{:<13} RMS z_rel (last 3 rev) {:.4} um   mean F_n {:.3} N\r\n",
            run.mode.name(),
            values.join("   "),
            "",
            run.rms_z_rel_um,
            run.mean_fn_n
        )?;
    }
    if let Some(beta) = s.beta {
        write!(out, "running beta = {beta:.5}\r\n")?;
    }
    let message = s.message.as_deref().map(|m| format!("refused: {m}"));
    write!(
        out,
        "\r\n{}\r\n\r\n{}\r\n",
        message.as_deref().unwrap_or(note),
        help()
    )?;
    out.flush()
}
