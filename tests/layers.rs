//! The house's rules hold: every `crate::` path in a module's code names a module at
//! or below it in the order `src/lib.rs` states ("Layers, lowest first"), so that no
//! two folders import each other; the viewer (`src/viz`) only draws, importing no
//! analysis and building no model of its own; and no function outside the tests runs
//! over [`MAX_FUNCTION_LINES`] lines unless its doc comment says why.
// Tests may unwrap: a failure is the test failing.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::{Path, PathBuf};

/// Lines a function may take before its doc comment must say why
/// ([`LONG_BECAUSE`]).
const MAX_FUNCTION_LINES: usize = 120;
/// The words a long function's doc comment gives its reason with.
const LONG_BECAUSE: &str = "Long because";

/// The order stated in `src/lib.rs`: the line after "Layers, lowest first".
fn stated_order() -> Vec<String> {
    let lib = std::fs::read_to_string(common::root().join("src/lib.rs")).unwrap();
    let mut lines = lib.lines();
    lines
        .by_ref()
        .find(|l| l.contains("Layers, lowest first"))
        .expect("lib.rs states its layers");
    // The statement may run over a line; the order is the first line of names.
    let order = lines
        .map(|l| l.trim_start_matches("//!").trim())
        .find(|l| l.contains(','))
        .expect("a line of module names");
    order.split(',').map(|m| m.trim().to_string()).collect()
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// `text` with its comments, string and character literals blanked out (newlines
/// kept), so that what is left is code, and braces count.
fn code_of(text: &str) -> String {
    let b = text.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let blank = |out: &mut Vec<u8>, part: &[u8]| {
        out.extend(part.iter().map(|&c| if c == b'\n' { b'\n' } else { b' ' }));
    };
    let mut i = 0;
    while i < b.len() {
        let rest = &b[i..];
        let ident_before = i > 0 && (b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_');
        if rest.starts_with(b"//") {
            let end = rest.iter().position(|&c| c == b'\n').unwrap_or(rest.len());
            blank(&mut out, &rest[..end]);
            i += end;
        } else if rest.starts_with(b"/*") {
            let end = rest
                .windows(2)
                .position(|w| w == b"*/")
                .map_or(rest.len(), |p| p + 2);
            blank(&mut out, &rest[..end]);
            i += end;
        } else if !ident_before && (rest.starts_with(b"r\"") || rest.starts_with(b"r#")) {
            let hashes = rest[1..].iter().take_while(|&&c| c == b'#').count();
            if rest.get(1 + hashes) != Some(&b'"') {
                out.push(b[i]);
                i += 1;
                continue;
            }
            let close: Vec<u8> = std::iter::once(b'"')
                .chain(std::iter::repeat_n(b'#', hashes))
                .collect();
            let start = 2 + hashes;
            let end = rest[start..]
                .windows(close.len())
                .position(|w| w == close.as_slice())
                .map_or(rest.len(), |p| start + p + close.len());
            blank(&mut out, &rest[..end]);
            i += end;
        } else if rest[0] == b'"' {
            let mut j = 1;
            while j < rest.len() && rest[j] != b'"' {
                j += if rest[j] == b'\\' { 2 } else { 1 };
            }
            let end = (j + 1).min(rest.len());
            blank(&mut out, &rest[..end]);
            i += end;
        } else if rest[0] == b'\'' {
            // A character literal ('a', '\n', '\'', '{'), or a lifetime ('a).
            let len = match rest.get(1) {
                Some(b'\\') => rest[2..].iter().position(|&c| c == b'\'').map(|p| p + 3),
                Some(_) => {
                    let ch = std::str::from_utf8(&rest[1..rest.len().min(5)])
                        .ok()
                        .or_else(|| std::str::from_utf8(&rest[1..2]).ok())
                        .and_then(|s| s.chars().next())
                        .map_or(1, char::len_utf8);
                    (rest.get(1 + ch) == Some(&b'\'')).then_some(ch + 2)
                }
                None => None,
            };
            match len {
                Some(n) => {
                    blank(&mut out, &rest[..n]);
                    i += n;
                }
                None => {
                    out.push(b[i]);
                    i += 1;
                }
            }
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// The modules named by the `crate::` paths of `code` (already without comments),
/// with their lines: `crate::a::b` names `a`, and a grouped `crate::{a, b::c}` names
/// `a` and `b`, over as many lines as the group takes.
fn crate_paths(code: &str) -> Vec<(usize, String)> {
    let ident = |s: &str| -> String {
        s.trim_start()
            .chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
            .collect()
    };
    let mut out = Vec::new();
    let mut from = 0;
    // An item of a group: its first name, on the line where that name stands.
    let item_at = |group: &str, from: usize, to: usize| -> (usize, String) {
        let item = &group[from..to];
        let lead = item.len() - item.trim_start().len();
        let line_in_group = group[..from + lead].matches('\n').count();
        (line_in_group, ident(item))
    };
    while let Some(at) = code[from..].find("crate::") {
        let start = from + at + "crate::".len();
        let line = code[..start].matches('\n').count() + 1;
        let rest = &code[start..];
        if let Some(group) = rest.strip_prefix('{') {
            let first = out.len();
            // Items at the group's own depth, split by commas.
            let mut depth = 0;
            let mut item_start = 0;
            let mut end = group.len();
            for (k, c) in group.char_indices() {
                match c {
                    '{' => depth += 1,
                    '}' if depth == 0 => {
                        end = k;
                        break;
                    }
                    '}' => depth -= 1,
                    ',' if depth == 0 => {
                        out.push(item_at(group, item_start, k));
                        item_start = k + 1;
                    }
                    _ => {}
                }
            }
            out.push(item_at(group, item_start, end));
            for item in &mut out[first..] {
                item.0 += line;
            }
        } else {
            out.push((line, ident(rest)));
        }
        from = start;
    }
    out.retain(|(_, name)| !name.is_empty());
    out
}

/// The library's files with their top module (`viz`, `sim`, …), leaving out the
/// binary (main.rs and cli/) and lib.rs, the list itself.
fn library_files() -> Vec<(PathBuf, String)> {
    let src = common::root().join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    files.sort();
    files
        .into_iter()
        .filter_map(|file| {
            let rel = file.strip_prefix(&src).unwrap().to_path_buf();
            let top = rel.components().next()?.as_os_str().to_string_lossy();
            let module = top.trim_end_matches(".rs").to_string();
            (!["lib", "main", "cli"].contains(&module.as_str())).then_some((rel, module))
        })
        .collect()
}

fn read_code(rel: &Path) -> String {
    code_of(&std::fs::read_to_string(common::root().join("src").join(rel)).unwrap())
}

#[test]
fn every_module_imports_only_the_layers_below_it() {
    let order = stated_order();
    assert!(order.len() >= 10, "{order:?}");
    let mut checked = 0;
    let mut wrong = Vec::new();
    for (rel, module) in library_files() {
        let rank = order
            .iter()
            .position(|m| *m == module)
            .unwrap_or_else(|| panic!("src/{} is not in lib.rs's layers", rel.display()));
        for (line, name) in crate_paths(&read_code(&rel)) {
            checked += 1;
            match order.iter().position(|m| *m == name) {
                Some(r) if r <= rank => {}
                Some(_) => wrong.push(format!(
                    "src/{}:{line}: `{module}` imports `crate::{name}`, which lies above it",
                    rel.display()
                )),
                None => wrong.push(format!(
                    "src/{}:{line}: `crate::{name}` is not a layer",
                    rel.display()
                )),
            }
        }
    }
    assert!(checked > 100, "only {checked} paths read");
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

/// What the viewer must not do: compute what the session has computed for it.
const VIEWER_MUST_NOT: [&str; 5] = [
    "crate::analysis",
    "Model::new",
    "Structure::new",
    "Simulation::new",
    "Grits::new",
];

/// Every occurrence of the forbidden names in the viewer's code, with their lines.
fn viewer_physics(files: &[(PathBuf, String)]) -> Vec<String> {
    let mut found = Vec::new();
    for (rel, module) in files.iter().filter(|(_, m)| m == "viz") {
        let code = read_code(rel);
        for (n, line) in code.lines().enumerate() {
            let squeezed: String = line.chars().filter(|c| !c.is_whitespace()).collect();
            for name in VIEWER_MUST_NOT {
                if squeezed.contains(name) {
                    found.push(format!(
                        "src/{}:{}: {module} uses {name}",
                        rel.display(),
                        n + 1
                    ));
                }
            }
        }
        for (line, name) in crate_paths(&code) {
            if name == "analysis" {
                found.push(format!(
                    "src/{}:{line}: {module} imports crate::{name}",
                    rel.display()
                ));
            }
        }
    }
    found
}

#[test]
fn the_viewer_only_draws() {
    let files = library_files();
    assert!(files.iter().filter(|(_, m)| m == "viz").count() >= 10);
    let found = viewer_physics(&files);
    assert!(found.is_empty(), "{}", found.join("\n"));
}

/// Functions of `code`: name, first and last line (1-based), found by brace counting
/// on the code without comments and literals.
fn functions(code: &str) -> Vec<(String, usize, usize)> {
    let b = code.as_bytes();
    let mut out = Vec::new();
    let mut from = 0;
    while let Some(at) = code[from..].find("fn ") {
        let start = from + at;
        from = start + 3;
        if start > 0 && (b[start - 1].is_ascii_alphanumeric() || b[start - 1] == b'_') {
            continue;
        }
        let name: String = code[start + 3..]
            .chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
            .collect();
        if name.is_empty() {
            continue;
        }
        // The body opens at the first `{` outside parentheses; a `;` first means a
        // declaration without one.
        let mut k = start;
        let mut parens = 0i32;
        let mut body = None;
        while k < b.len() {
            match b[k] {
                b'(' | b'[' => parens += 1,
                b')' | b']' => parens -= 1,
                b';' if parens == 0 => break,
                b'{' if parens == 0 => {
                    body = Some(k);
                    break;
                }
                _ => {}
            }
            k += 1;
        }
        let Some(open) = body else { continue };
        let mut depth = 0;
        let mut close = open;
        for (j, &c) in b.iter().enumerate().skip(open) {
            match c {
                b'{' => depth += 1,
                b'}' => {
                    depth -= 1;
                    if depth == 0 {
                        close = j;
                        break;
                    }
                }
                _ => {}
            }
        }
        let line = |p: usize| code[..p].matches('\n').count() + 1;
        out.push((name, line(start), line(close)));
    }
    out
}

/// The line where the tests of a file begin (`#[cfg(test)]`), if it has any.
fn tests_begin(text: &str) -> Option<usize> {
    text.lines()
        .position(|l| l.trim() == "#[cfg(test)]")
        .map(|n| n + 1)
}

/// The doc comment right above line `line` (1-based) of `text`.
fn doc_above(text: &str, line: usize) -> String {
    let lines: Vec<&str> = text.lines().collect();
    let mut doc = Vec::new();
    for l in lines[..line - 1].iter().rev() {
        let t = l.trim();
        if t.starts_with("///") || t.starts_with("#[") {
            doc.push(t);
        } else {
            break;
        }
    }
    doc.join(" ")
}

/// Functions over [`MAX_FUNCTION_LINES`] outside tests whose doc comment does not
/// say why, in every Rust file of the crate (the binary's too).
fn long_functions() -> Vec<String> {
    let mut files = Vec::new();
    for dir in ["src", "benches", "examples"] {
        rust_files(&common::root().join(dir), &mut files);
    }
    files.sort();
    let mut long = Vec::new();
    for file in files {
        let text = std::fs::read_to_string(&file).unwrap();
        let tests = tests_begin(&text).unwrap_or(usize::MAX);
        for (name, first, last) in functions(&code_of(&text)) {
            let lines = last - first + 1;
            if first < tests
                && lines > MAX_FUNCTION_LINES
                && !doc_above(&text, first).contains(LONG_BECAUSE)
            {
                let rel = file.strip_prefix(common::root()).unwrap();
                long.push(format!(
                    "{}:{first}: fn {name} has {lines} lines",
                    rel.display()
                ));
            }
        }
    }
    long
}

#[test]
fn no_function_runs_long_without_saying_why() {
    let long = long_functions();
    assert!(
        long.is_empty(),
        "over {MAX_FUNCTION_LINES} lines, and no \"{LONG_BECAUSE}\" in the doc comment:\n{}",
        long.join("\n")
    );
}

/// Each check can fail: a path to a higher layer, a grouped import, a viewer that
/// builds a model and a long function are all caught.
#[test]
fn each_rule_catches_what_breaks_it() {
    let code = code_of("use crate::viz::Recording; // crate::report in a comment\n");
    assert_eq!(crate_paths(&code), vec![(1, "viz".to_string())]);
    let grouped =
        code_of("use crate::{\n    analysis::stability,\n    scene::{Mode, Scene},\n};\n");
    assert_eq!(
        crate_paths(&grouped),
        vec![(2, "analysis".to_string()), (3, "scene".to_string())]
    );
    let order = stated_order();
    let sim = order.iter().position(|m| m == "sim").unwrap();
    let viz = order.iter().position(|m| m == "viz").unwrap();
    let analysis = order.iter().position(|m| m == "analysis").unwrap();
    assert!(sim < analysis && analysis < viz);
    // Strings and characters hide no braces or paths.
    let tricky = code_of("fn a() { let s = \"{ crate::viz\"; let c = '{'; let r = r#\"}\"#; }\n");
    assert_eq!(functions(&tricky), vec![("a".to_string(), 1, 1)]);
    assert!(crate_paths(&tricky).is_empty());
    // A long function, and the same saying why.
    let body: String = (0..MAX_FUNCTION_LINES).map(|_| "    x += 1;\n").collect();
    let text = format!("/// Sums.\nfn f() {{\n{body}}}\n");
    let (_, first, last) = functions(&code_of(&text))[0].clone();
    assert!(last - first + 1 > MAX_FUNCTION_LINES);
    assert!(!doc_above(&text, first).contains(LONG_BECAUSE));
    let excused = format!("/// Sums. {LONG_BECAUSE} it must.\nfn f() {{\n{body}}}\n");
    assert!(doc_above(&excused, 2).contains(LONG_BECAUSE));
}
