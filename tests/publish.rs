//! `vibrogrind publish`: the folder a static host serves holds an index with each
//! recording's lesson title and first caption, the pinned viewer's files (its page
//! with a policy that keeps it on its own site) and byte-identical copies of the
//! recordings; bad input gets one line and writes nothing. `scripts/publish-check.sh`
//! opens the page in a real browser.
#![cfg(feature = "web")]
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use common::root;

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir()
        .join("vibrogrind-tests/publish")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn vibrogrind(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_vibrogrind"))
        .args(args)
        .output()
        .unwrap()
}

/// A shipped scene cut to `t_end_s` with `extra` keys, saved as `dir/name.rrd`.
fn saved(dir: &Path, scene: &str, t_end_s: f64, extra: &str, name: &str) -> PathBuf {
    let toml = dir.join(format!("{name}.toml"));
    std::fs::write(
        &toml,
        format!(
            "extends = \"{}\"\nt_end_s = {t_end_s}\n{extra}\n",
            root().join("scenes").join(scene).display()
        ),
    )
    .unwrap();
    let file = dir.join(format!("{name}.rrd"));
    let out = vibrogrind(&[
        "run",
        toml.to_str().unwrap(),
        "--save",
        file.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    file
}

#[test]
fn a_page_lists_each_lesson_and_ships_the_viewer_and_the_recordings() {
    let dir = temp("page");
    let lesson = saved(&dir, "lesson-depth-step.toml", 0.35, "", "depth-step");
    let plain = saved(&dir, "paper-compare.toml", 0.05, "captions = []", "compare");
    let site = dir.join("site");
    let out = vibrogrind(&[
        "publish",
        lesson.to_str().unwrap(),
        plain.to_str().unwrap(),
        "--out",
        site.to_str().unwrap(),
    ]);
    let said = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        said.contains("depth-step.rrd: A step in the depth of cut."),
        "{said}"
    );
    assert!(said.contains("compare.rrd: no lesson"), "{said}");

    let index = std::fs::read_to_string(site.join("index.html")).unwrap();
    // The lesson's title and its first caption (as plain text); the other recording
    // is listed by its name.
    assert!(
        index.contains("<h2>A step in the depth of cut.</h2>"),
        "{index}"
    );
    assert!(index.contains("Four infeed passes at a set depth of 5 µm each"));
    assert!(!index.contains("**"));
    assert!(index.contains("<h2>compare</h2>"));
    assert!(index.contains("0.35 s of simulated grinding"));
    for name in ["depth-step.rrd", "compare.rrd"] {
        assert!(index.contains(&format!("data-rrd=\"recordings/{name}\"")));
        assert!(index.contains(&format!("href=\"recordings/{name}\" download")));
    }
    // Each copy is the recording itself.
    for (file, name) in [(&lesson, "depth-step.rrd"), (&plain, "compare.rrd")] {
        assert_eq!(
            std::fs::read(site.join("recordings").join(name)).unwrap(),
            std::fs::read(file).unwrap()
        );
    }
    // The viewer's files, its page with the policy before anything it loads.
    let wasm = std::fs::read(site.join("viewer/re_viewer_bg.wasm")).unwrap();
    assert_eq!(&wasm[..4], b"\0asm");
    assert!(
        std::fs::read_to_string(site.join("viewer/re_viewer.js"))
            .unwrap()
            .contains("wasm_bindgen")
    );
    let page = std::fs::read_to_string(site.join("viewer/index.html")).unwrap();
    let policy = page.find("Content-Security-Policy").expect("the policy");
    assert!(policy < page.find("<script").unwrap());
    assert!(policy < page.find("fonts.googleapis.com").unwrap());
    assert!(page.contains("connect-src 'self'"));
}

#[test]
fn bad_input_gets_one_line_and_writes_nothing() {
    let dir = temp("bad");
    let good = saved(&dir, "paper-conventional.toml", 0.02, "", "good");
    let text = dir.join("notes.rrd");
    std::fs::write(&text, "not a recording").unwrap();
    std::fs::create_dir_all(dir.join("other")).unwrap();
    let twin = dir.join("other/good.rrd");
    std::fs::copy(&good, &twin).unwrap();
    let missing = dir.join("missing.rrd");
    let site = dir.join("site");
    let cases: [(Vec<&Path>, String); 3] = [
        (
            vec![&good, &text],
            format!("{} is not a Rerun recording", text.display()),
        ),
        (
            vec![&good, &twin],
            format!(
                "{} and {} have the same file name",
                good.display(),
                twin.display()
            ),
        ),
        (
            vec![&missing],
            format!("{} cannot be read", missing.display()),
        ),
    ];
    for (files, expected) in cases {
        let mut args = vec!["publish"];
        args.extend(files.iter().map(|f| f.to_str().unwrap()));
        args.extend(["--out", site.to_str().unwrap()]);
        let out = vibrogrind(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        assert!(err.contains(&expected), "{err}");
        assert!(!site.exists(), "{expected}: the page was written");
    }
}
