//! `vibrogrind class`: the URLs come first, the run waits for the teacher's start, the
//! control page needs the token (403 without it, and nothing changes), a change from
//! the page is the run's change, and a key after the end says why it does nothing.
//! `scripts/class-check.sh` drives the page in a real browser.
#![cfg(feature = "web")]
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{TcpListener, TcpStream};
use std::process::{Command, Stdio};
use std::sync::mpsc::channel;
use std::time::{Duration, Instant};

use common::root;

/// A port P with P, P + 1 and P + 2 free on loopback.
fn free_ports() -> u16 {
    let base = 24_000 + (std::process::id() % 300) as u16 * 9;
    (base..base + 300)
        .step_by(3)
        .find(|&p| (p..p + 3).all(|q| TcpListener::bind(("127.0.0.1", q)).is_ok()))
        .unwrap()
}

/// One HTTP/1.1 request: the status code and the body.
fn http(port: u16, method: &str, path: &str, body: &str) -> (u16, String) {
    let mut s = TcpStream::connect(("127.0.0.1", port)).unwrap();
    write!(
        s,
        "{method} {path} HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n\
         Content-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    )
    .unwrap();
    let mut all = String::new();
    s.read_to_string(&mut all).unwrap();
    let (head, body) = all.split_once("\r\n\r\n").unwrap();
    let code = head.split_whitespace().nth(1).unwrap().parse().unwrap();
    (code, body.to_string())
}

fn state(port: u16, token: &str) -> serde_json::Value {
    let (code, body) = http(port, "GET", &format!("/api/state?token={token}"), "");
    assert_eq!(code, 200, "{body}");
    serde_json::from_str(&body).unwrap()
}

fn command(port: u16, body: &str) -> (u16, serde_json::Value) {
    let (code, text) = http(port, "POST", "/api/command", body);
    (code, serde_json::from_str(&text).unwrap())
}

fn wait_for(what: &str, test: impl Fn() -> bool) {
    let start = Instant::now();
    while !test() {
        assert!(start.elapsed() < Duration::from_secs(60), "{what}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn the_class_page_controls_the_run_with_the_token_only() {
    let dir = std::env::temp_dir().join("vibrogrind-tests/class");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let scene = dir.join("short.toml");
    std::fs::write(
        &scene,
        format!(
            "extends = \"{}\"\nt_end_s = 0.3\n\
             [[captions]]\nt_s = 0.0\ntext = \"**Watch** the depth.\"\n\
             [[captions]]\nt_s = 0.16\ntext = \"The first pass cut {{depth_um}} µm.\"\n",
            root().join("scenes/paper-conventional.toml").display()
        ),
    )
    .unwrap();
    let port = free_ports();
    let controls = dir.join("controls.toml");
    let mut child = Command::new(env!("CARGO_BIN_EXE_vibrogrind"))
        .args([
            "class",
            scene.to_str().unwrap(),
            "--port",
            &port.to_string(),
        ])
        .args([
            "--speed",
            "0.1",
            "--record-controls",
            controls.to_str().unwrap(),
        ])
        .current_dir(&dir)
        .stdin(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let (tx, lines) = channel();
    let stderr = child.stderr.take().unwrap();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    // The URLs come first: the teacher's with its token, then the students'.
    let mut seen = Vec::new();
    while !seen.iter().any(|l: &String| l.contains("students open")) {
        seen.push(lines.recv_timeout(Duration::from_secs(60)).unwrap());
    }
    let teacher = seen.iter().find(|l| l.contains("teacher")).unwrap();
    let token = teacher.rsplit("token=").next().unwrap().trim().to_string();
    assert_eq!(token.len(), 32, "{teacher}");
    let class = port + 2;
    assert!(
        seen.iter()
            .any(|l| l.contains(&format!("http://127.0.0.1:{class}/")))
    );

    // The page, and the run waiting for its start.
    let (code, page) = http(class, "GET", "/", "");
    assert_eq!(code, 200);
    assert!(page.contains("api/command"));
    std::thread::sleep(Duration::from_millis(500));
    let watching = state(class, "");
    assert_eq!(watching["teacher"], false);
    assert_eq!(watching["may_control"], false);
    assert_eq!(watching["started"], false);
    assert_eq!(state(class, &token)["teacher"], true);

    // Without the token: 403, and nothing happens.
    let (code, answer) = command(class, r#"{"action": "start"}"#);
    assert_eq!(code, 403, "{answer}");
    std::thread::sleep(Duration::from_millis(300));
    assert_eq!(state(class, "")["started"], false);

    let with = |body: &str| format!(r#"{{"token": "{token}", {body}}}"#);
    assert_eq!(command(class, &with(r#""action": "start""#)).0, 200);
    wait_for("the run reports", || {
        state(class, "")["t_s"].as_f64().unwrap() > 0.02
    });
    // A student's change is refused; the teacher's goes through.
    let student_set = r#"{"action": "set", "name": "wheel_speed_m_per_s", "value": 40}"#;
    assert_eq!(command(class, student_set).0, 403);
    let (code, answer) = command(class, &with(r#""action": "key", "key": "W""#));
    assert_eq!(code, 200, "{answer}");
    assert_eq!(answer["ok"], true, "{answer}");
    wait_for("the change", || {
        state(class, "")["controls"]
            .as_array()
            .unwrap()
            .iter()
            .any(|c| c["name"] == "wheel_speed_m_per_s" && c["shown"] == "31 m/s")
    });
    // A depth in spark-out (from 0.15 s) is not applied, and the page says why. The
    // run is paused for it (1.3 s before its end at this pace), so that the refusal
    // cannot race the end on a loaded machine.
    wait_for("spark-out", || {
        state(class, "")["t_s"].as_f64().unwrap() > 0.17
    });
    assert_eq!(command(class, &with(r#""action": "pause""#)).0, 200);
    wait_for("the pause", || state(class, "")["paused"] == true);
    let paused_at_s = state(class, "")["t_s"].as_f64().unwrap();
    assert!(paused_at_s < 0.3, "the run ended before its pause");
    command(class, &with(r#""action": "key", "key": "D""#));
    wait_for("the refusal", || {
        state(class, "")["last_change"]
            .as_str()
            .is_some_and(|t| t.contains("not applied") && t.contains("spark-out"))
    });
    assert_eq!(state(class, "")["t_s"].as_f64().unwrap(), paused_at_s);
    assert_eq!(command(class, &with(r#""action": "pause""#)).0, 200);
    // After the end a key says why it does nothing.
    wait_for("the end", || state(class, "")["ended"] == true);
    // The page's last report is the run's end, not the report before it.
    let end_s = state(class, "")["t_s"].as_f64().unwrap();
    assert!(
        (end_s - 0.3).abs() < 1e-9,
        "the page's last time is {end_s} s"
    );
    // The caption in force is the lesson's, with the run's own figure in it.
    let caption = state(class, "")["caption"].as_str().unwrap().to_string();
    assert!(
        caption.starts_with("The first pass cut ") && !caption.contains('…'),
        "{caption}"
    );
    let depth_um: f64 = caption["The first pass cut ".len()..]
        .split_whitespace()
        .next()
        .unwrap()
        .parse()
        .unwrap_or_else(|_| panic!("no figure in `{caption}`"));
    assert!(depth_um > 0.0 && depth_um < 5.0, "{caption}");
    let (_, answer) = command(class, &with(r#""action": "key", "key": "W""#));
    assert_eq!(answer["ok"], false);
    assert!(
        answer["note"].as_str().unwrap().contains("ended"),
        "{answer}"
    );

    Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(child.wait().unwrap().success());
    let rest: Vec<String> = lines.try_iter().collect();
    seen.extend(rest);
    let log = seen.join("\n");
    assert!(log.contains("class: wheel speed 31 m/s at t = "), "{log}");
    assert!(log.contains("not applied: the depth of cut"), "{log}");
    let recorded = std::fs::read_to_string(&controls).unwrap();
    assert!(recorded.contains("wheel_speed_m_per_s = 31"), "{recorded}");
    assert!(!recorded.contains("depth_of_cut_mm"), "{recorded}");
}
