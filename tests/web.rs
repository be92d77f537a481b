//! The web viewer served from the process (`run --web`, `view --web`, and the
//! fallback when no native viewer starts), checked without a browser: the HTTP server
//! answers with the viewer and nothing else, the gRPC stream gives every client the
//! whole recording from its start, the servers bind loopback by default, and bad
//! ports and bad files get one clear line. `scripts/web-check.sh` checks the page in
//! a real browser.
#![cfg(feature = "web")]
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{IpAddr, TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::{Receiver, channel};
use std::time::{Duration, Instant};

use common::root;

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join("vibrogrind-tests/web");
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// A short compare scene in `dir`.
fn short_scene(dir: &Path) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let file = dir.join("short.toml");
    std::fs::write(
        &file,
        format!(
            "extends = \"{}\"\nt_end_s = 0.05\n",
            root().join("scenes/paper-compare.toml").display()
        ),
    )
    .unwrap();
    file
}

/// A port P with P and P + 1 free on loopback, different for each caller.
fn free_ports() -> u16 {
    use std::sync::atomic::{AtomicU16, Ordering};
    static NEXT: AtomicU16 = AtomicU16::new(0);
    let base = 20_000 + (std::process::id() % 500) as u16 * 40;
    loop {
        let p = base + NEXT.fetch_add(2, Ordering::Relaxed);
        if TcpListener::bind(("127.0.0.1", p)).is_ok()
            && TcpListener::bind(("127.0.0.1", p + 1)).is_ok()
        {
            return p;
        }
    }
}

/// A running `vibrogrind` whose stderr lines arrive on a channel.
struct Served {
    child: Child,
    lines: Receiver<String>,
    seen: Vec<String>,
}

impl Served {
    fn start(args: &[&str], dir: &Path, path: Option<&str>) -> Self {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_vibrogrind"));
        cmd.args(args)
            .current_dir(dir)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped());
        if let Some(path) = path {
            cmd.env("PATH", path);
        }
        let mut child = cmd.spawn().unwrap();
        let stderr = child.stderr.take().unwrap();
        let (tx, lines) = channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        Self {
            child,
            lines,
            seen: Vec::new(),
        }
    }

    /// The first stderr line containing `text`, waiting up to a minute.
    fn wait_for(&mut self, text: &str) -> String {
        if let Some(l) = self.seen.iter().find(|l| l.contains(text)) {
            return l.clone();
        }
        let deadline = Instant::now() + Duration::from_secs(60);
        while let Some(left) = deadline.checked_duration_since(Instant::now()) {
            match self.lines.recv_timeout(left) {
                Ok(line) => {
                    self.seen.push(line.clone());
                    if line.contains(text) {
                        return line;
                    }
                }
                Err(_) => break,
            }
        }
        panic!("no line with `{text}` in:\n{}", self.seen.join("\n"));
    }

    /// Ctrl-C, then the exit status and the remaining stderr.
    fn interrupt(mut self) -> (std::process::ExitStatus, String) {
        let sent = Command::new("kill")
            .args(["-INT", &self.child.id().to_string()])
            .status()
            .unwrap();
        assert!(sent.success());
        let status = self.child.wait().unwrap();
        self.seen.extend(self.lines.try_iter());
        (status, self.seen.join("\n"))
    }
}

/// A plain HTTP/1.0 GET: the status code and the body.
fn get(port: u16, path: &str) -> (u16, Vec<u8>) {
    let mut s = TcpStream::connect(("127.0.0.1", port)).unwrap();
    write!(s, "GET {path} HTTP/1.0\r\nHost: 127.0.0.1\r\n\r\n").unwrap();
    let mut all = Vec::new();
    s.read_to_end(&mut all).unwrap();
    let head_end = all.windows(4).position(|w| w == b"\r\n\r\n").unwrap();
    let head = String::from_utf8_lossy(&all[..head_end]);
    let code = head.split_whitespace().nth(1).unwrap().parse().unwrap();
    (code, all[head_end + 4..].to_vec())
}

/// Reads the stream as a browser does (gRPC-web over HTTP/1.1) until it has been
/// quiet for two seconds, and gives the number of messages received.
fn stream_messages(port: u16) -> usize {
    let mut s = TcpStream::connect(("127.0.0.1", port)).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(2))).unwrap();
    write!(
        s,
        "POST /rerun.sdk_comms.v1alpha1.MessageProxyService/ReadMessages HTTP/1.1\r\n\
         Host: 127.0.0.1:{port}\r\nContent-Type: application/grpc-web+proto\r\n\
         X-Grpc-Web: 1\r\nContent-Length: 5\r\n\r\n"
    )
    .unwrap();
    s.write_all(&[0; 5]).unwrap();
    let mut all = Vec::new();
    let mut buf = [0u8; 1 << 16];
    loop {
        match s.read(&mut buf) {
            Ok(0) | Err(_) => break,
            Ok(n) => all.extend_from_slice(&buf[..n]),
        }
    }
    let head_end = all
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .expect("an HTTP answer");
    let head = String::from_utf8_lossy(&all[..head_end]).to_lowercase();
    assert!(head.starts_with("http/1.1 200"), "{head}");
    assert!(head.contains("transfer-encoding: chunked"), "{head}");
    // Undo the chunked transfer encoding, then count the gRPC-web data frames.
    let mut body = Vec::new();
    let mut rest = &all[head_end + 4..];
    while let Some(eol) = rest.windows(2).position(|w| w == b"\r\n") {
        let size =
            usize::from_str_radix(std::str::from_utf8(&rest[..eol]).unwrap().trim(), 16).unwrap();
        let start = eol + 2;
        if size == 0 || rest.len() < start + size {
            body.extend_from_slice(&rest[start.min(rest.len())..rest.len().min(start + size)]);
            break;
        }
        body.extend_from_slice(&rest[start..start + size]);
        rest = &rest[(start + size + 2).min(rest.len())..];
    }
    let mut frames = 0;
    let mut at = 0;
    while at + 5 <= body.len() {
        let len = u32::from_be_bytes(body[at + 1..at + 5].try_into().unwrap()) as usize;
        if body[at] == 0 && at + 5 + len <= body.len() {
            frames += 1;
        }
        at += 5 + len;
    }
    frames
}

/// Messages in a saved recording.
fn file_messages(file: &Path) -> usize {
    let reader = BufReader::new(std::fs::File::open(file).unwrap());
    rerun::external::re_log_encoding::DecoderApp::decode_lazy(reader)
        .map(Result::unwrap)
        .count()
}

/// This machine's address on its default route, if it has one besides loopback.
fn lan_address() -> Option<IpAddr> {
    let s = std::net::UdpSocket::bind("0.0.0.0:0").ok()?;
    s.connect(("192.0.2.1", 9)).ok()?;
    let ip = s.local_addr().ok()?.ip();
    (!ip.is_loopback()).then_some(ip)
}

/// `run` of a short scene in folder `name` at full speed without the panel, on a
/// free port, with `extra` arguments and `path` as PATH: the folder, the port and
/// the running process.
fn run_served(name: &str, extra: &[&str], path: Option<&str>) -> (PathBuf, u16, Served) {
    let dir = temp(name);
    // Each run numbers its own recording: start from none.
    let _ = std::fs::remove_dir_all(dir.join("recordings"));
    let scene = short_scene(&dir);
    let port = free_ports();
    let p = port.to_string();
    let mut args = vec![
        "run",
        scene.to_str().unwrap(),
        "--port",
        &p,
        "--speed",
        "max",
        "--no-controls",
    ];
    args.extend_from_slice(extra);
    let served = Served::start(&args, &dir, path);
    (dir, port, served)
}

#[test]
fn run_web_serves_the_viewer_and_streams_the_whole_run_to_every_browser() {
    let (dir, port, mut served) = run_served("run", &["--web"], None);
    let url = format!(
        "http://127.0.0.1:{port}/?url=rerun%2Bhttp%3A%2F%2F127%2E0%2E0%2E1%3A{}%2Fproxy",
        port + 1
    );
    let line = served.wait_for("watch at");
    assert!(line.contains(&url), "{line}");
    assert!(line.contains("until Ctrl-C"), "{line}");
    served.wait_for("still serving");

    // The viewer's page and wasm, and nothing else.
    let (code, page) = get(port, "/");
    assert_eq!(code, 200);
    assert!(String::from_utf8_lossy(&page).contains("re_viewer"));
    let (code, wasm) = get(port, "/re_viewer_bg.wasm");
    assert_eq!(code, 200);
    assert_eq!(&wasm[..4], b"\0asm");
    for path in [
        "/recordings/short.rrd",
        "/../../etc/passwd",
        "/short.toml",
        "/src/",
    ] {
        assert_eq!(get(port, path).0, 404, "{path}");
    }

    // Two browsers joining after the run each get all of it, as the file has it.
    let copy = dir.join("recordings/short-0001.rrd");
    let in_file = file_messages(&copy);
    let first = stream_messages(port + 1);
    let second = stream_messages(port + 1);
    assert!(in_file > 10, "{in_file}");
    assert_eq!(first, second);
    assert!(
        first >= in_file,
        "the stream gave {first} messages, the file has {in_file}"
    );

    // Loopback only by default: this machine's network address does not answer.
    if let Some(ip) = lan_address() {
        assert!(TcpStream::connect_timeout(&(ip, port).into(), Duration::from_secs(1)).is_err());
        assert!(
            TcpStream::connect_timeout(&(ip, port + 1).into(), Duration::from_secs(1)).is_err()
        );
    }

    let (status, err) = served.interrupt();
    assert!(status.success(), "{err}");
}

#[test]
fn a_port_in_use_is_one_line_naming_the_option() {
    let dir = temp("busy");
    let scene = short_scene(&dir);
    let port = free_ports();
    let _taken = TcpListener::bind(("127.0.0.1", port + 1)).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_vibrogrind"))
        .args([
            "run",
            scene.to_str().unwrap(),
            "--web",
            "--port",
            &port.to_string(),
        ])
        .stdin(Stdio::null())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(
        err.contains(&format!(
            "port {} on 127.0.0.1 is in use (choose another with --port)",
            port + 1
        )),
        "{err}"
    );
}

#[test]
fn without_a_native_viewer_the_run_is_served_to_browsers_in_one_line() {
    // A PATH without `rerun`.
    let (_, port, mut served) = run_served("fallback", &[], Some("/usr/bin:/bin"));
    let line = served.wait_for("no native Rerun viewer");
    assert!(line.contains("`rerun` is not on PATH"), "{line}");
    assert!(
        line.contains(&format!("http://127.0.0.1:{port}/?url=")),
        "{line}"
    );
    assert!(line.contains("pip install rerun-sdk==0.36.3"), "{line}");
    assert!(line.contains("recordings/short-0001.rrd"), "{line}");
    served.wait_for("still serving");
    assert!(stream_messages(port + 1) > 10);
    let (status, err) = served.interrupt();
    assert!(status.success(), "{err}");
    assert_eq!(err.matches("pip install").count(), 1, "{err}");
}

/// A short compare run saved as `name` in `dir`.
fn saved_recording(dir: &Path, name: &str) -> PathBuf {
    let file = dir.join(name);
    let scene = short_scene(dir);
    let out = Command::new(env!("CARGO_BIN_EXE_vibrogrind"))
        .args([
            "run",
            scene.to_str().unwrap(),
            "--save",
            file.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    file
}

#[test]
fn view_serves_a_saved_recording_with_everything_in_it() {
    let dir = temp("view");
    let file = saved_recording(&dir, "saved.rrd");
    let port = free_ports();
    let mut served = Served::start(
        &[
            "view",
            file.to_str().unwrap(),
            "--web",
            "--port",
            &port.to_string(),
        ],
        &dir,
        None,
    );
    let line = served.wait_for("served at");
    assert!(
        line.contains(&format!("http://127.0.0.1:{port}/?url=")),
        "{line}"
    );
    assert!(stream_messages(port + 1) >= file_messages(&file));
    let (status, err) = served.interrupt();
    assert!(status.success(), "{err}");
}

/// Each bad file gets one line that names it and says what is wrong.
#[test]
fn view_refuses_what_is_not_a_whole_recording_in_one_line() {
    let dir = temp("view-bad");
    let good = saved_recording(&dir, "good.rrd");
    let bytes = std::fs::read(&good).unwrap();
    let text = dir.join("scene.rrd");
    std::fs::write(&text, "extends = \"paper-compare.toml\"\n").unwrap();
    let cut = dir.join("cut.rrd");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let empty = dir.join("empty.rrd");
    std::fs::write(&empty, b"").unwrap();
    // The stream header's version bytes (major, minor, patch, meta) after the FourCC.
    let other = dir.join("other-version.rrd");
    let mut patched = bytes.clone();
    patched[4..8].copy_from_slice(&[0, 30, 0, 0]);
    std::fs::write(&other, &patched).unwrap();
    let cases: [(&Path, &str); 6] = [
        (&text, "is not a Rerun recording"),
        (&cut, "is cut short"),
        (&empty, "holds no data"),
        (&other, "was written by Rerun 0.30.0"),
        (&dir.join("missing.rrd"), "cannot be read"),
        (&dir, "is not a file"),
    ];
    for (file, expected) in cases {
        let mut child = Command::new(env!("CARGO_BIN_EXE_vibrogrind"))
            .args([
                "view",
                file.to_str().unwrap(),
                "--web",
                "--port",
                &free_ports().to_string(),
            ])
            .stdin(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // A file taken for a recording would be served until Ctrl-C.
        let start = Instant::now();
        while child.try_wait().unwrap().is_none() {
            if start.elapsed() > Duration::from_secs(30) {
                child.kill().unwrap();
                panic!("{} was served instead of refused", file.display());
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{}: {err}", file.display());
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        assert!(err.contains(&file.display().to_string()), "{err}");
        assert!(err.contains(expected), "{}: {err}", file.display());
        assert!(!err.contains("panicked"), "{err}");
    }
}

/// A raw gRPC-web call with one empty message, as a browser would send it: the
/// whole answer, lower case.
fn grpc_web_call(port: u16, method: &str) -> String {
    let mut s = TcpStream::connect(("127.0.0.1", port)).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(2))).unwrap();
    write!(
        s,
        "POST /rerun.sdk_comms.v1alpha1.MessageProxyService/{method} HTTP/1.1\r\n\
         Host: 127.0.0.1:{port}\r\nContent-Type: application/grpc-web+proto\r\n\
         X-Grpc-Web: 1\r\nContent-Length: 5\r\nConnection: close\r\n\r\n"
    )
    .unwrap();
    s.write_all(&[0; 5]).unwrap();
    let mut all = Vec::new();
    let _ = s.read_to_end(&mut all);
    String::from_utf8_lossy(&all).to_lowercase()
}

/// Anyone who reaches the stream's port can read it, no one can add to it: a
/// recording logged there with the Rerun SDK (as `rr.connect_grpc` would) is
/// refused, and a browser that opens afterwards gets the lesson alone.
#[test]
fn the_stream_refuses_writes_from_anyone_else() {
    let dir = temp("read-only");
    let file = saved_recording(&dir, "lesson.rrd");
    let port = free_ports();
    let mut served = Served::start(
        &[
            "view",
            file.to_str().unwrap(),
            "--web",
            "--port",
            &port.to_string(),
        ],
        &dir,
        None,
    );
    served.wait_for("served at");
    let before = stream_messages(port + 1);
    assert!(before >= file_messages(&file));

    // The Rerun SDK's own client, as a stranger on the network would use it.
    let intruder = rerun::RecordingStreamBuilder::new("intruder")
        .recording_id("intruder")
        .connect_grpc_opts(format!("rerun+http://127.0.0.1:{}/proxy", port + 1))
        .unwrap();
    for i in 0..20 {
        intruder
            .log(
                format!("intruder/{i}"),
                &rerun::TextDocument::new("not the lesson"),
            )
            .unwrap();
    }
    let _ = intruder.flush_blocking();
    drop(intruder);
    // Both write calls are refused by name.
    for method in ["WriteMessages", "WriteTable"] {
        let answer = grpc_web_call(port + 1, method);
        assert!(answer.contains("grpc-status: 7"), "{method}: {answer}");
        assert!(answer.contains("read-only"), "{method}: {answer}");
    }
    let after = stream_messages(port + 1);
    assert_eq!(after, before, "the stream took messages from someone else");
    let (status, err) = served.interrupt();
    assert!(status.success(), "{err}");
}
