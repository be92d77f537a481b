//! Every figure the docs publish is checked: each one a reader may act on (a gain, a
//! frequency, an RMS, β, an error, a removal, a loudness, a size, a time) in README.md,
//! docs/*.md and the scenes' comments and captions is either generated (a file the
//! registry names, like docs/reproduction.md, which `vibrogrind reproduce` writes),
//! registered in `docs/claims.toml` with the command that gives it, an input of a
//! shipped scene (read from the scene), a bound of the limits table, or listed there as
//! fixed with the reason it is not a result (a constant of the code, a figure cited from
//! the paper or the literature).
//!
//! The check runs each registered command once (two at a time), finds each quoted text
//! in its file, and compares each braced figure with its value: within half a unit of
//! its last printed digit, within a stated tolerance, or for a benchmark's time or size
//! within a factor of two of what this machine measures. A second pass scans the files
//! for figures with units and names every one that none of the above accounts for.
// Tests may unwrap: a failure is the test failing.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use serde::Deserialize;
use serde_json::Value;

/// The registry, `docs/claims.toml`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Registry {
    /// Files whose figures are made by a command (exempt from the scan).
    generated: Vec<String>,
    /// Logs of dated measurements, each saying where and when it was measured: not
    /// re-run, and exempt from the scan.
    history: Vec<String>,
    /// The files scanned: paths, or a folder with `*.md` / `*.toml`.
    files: Vec<String>,
    /// Scenes whose inputs count besides the shipped ones (the registry's own runs).
    input_scenes: Vec<String>,
    /// Each command once, by name: `vibrogrind` and its arguments, or a table whose
    /// `json` names the file the command writes.
    commands: BTreeMap<String, CommandSpec>,
    #[serde(default)]
    claim: Vec<Claim>,
    #[serde(default)]
    fixed: Vec<Fixed>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
enum CommandSpec {
    Args(String),
    WritesFile { run: String, json: String },
}

impl CommandSpec {
    fn args(&self) -> &str {
        match self {
            CommandSpec::Args(a) => a,
            CommandSpec::WritesFile { run, .. } => run,
        }
    }
}

/// A quoted text of a file, its figures in braces, and an expression per figure.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Claim {
    file: String,
    quote: String,
    values: Vec<String>,
    /// Half a unit of the figure's last printed digit when absent; an absolute
    /// tolerance; `[lo, hi]`, the range the value must lie in (for a figure in words or
    /// a bound); or "bench" (within a factor of two of the measurement).
    #[serde(default)]
    tolerance: Option<toml::Value>,
}

/// Figures that are not results, with the reason.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Fixed {
    file: String,
    quote: String,
    why: String,
}

fn registry() -> Registry {
    let path = common::root().join("docs/claims.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    toml::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

// ---------------------------------------------------------------------------------
// Figures in text

/// A quote's text without its braces, and the byte ranges of its braced figures in it.
/// `{{` and `}}` are literal braces.
fn unbrace(quote: &str) -> (String, Vec<std::ops::Range<usize>>) {
    let mut text = String::new();
    let mut figures = Vec::new();
    let mut open = None;
    let mut chars = quote.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '{' if chars.peek() == Some(&'{') => {
                chars.next();
                text.push('{');
            }
            '}' if chars.peek() == Some(&'}') && open.is_none() => {
                chars.next();
                text.push('}');
            }
            '{' => open = Some(text.len()),
            '}' => {
                if let Some(start) = open.take() {
                    figures.push(start..text.len());
                }
            }
            c => text.push(c),
        }
    }
    (text, figures)
}

/// A figure as printed, as a number: `−7e-5`, `+2.0e-3`, `41 269`, `1,2` is not one.
fn number(figure: &str) -> Option<f64> {
    let clean: String = figure
        .chars()
        .filter(|c| !c.is_whitespace() && *c != '\u{2009}' && *c != '\u{202f}')
        .map(|c| if c == '−' { '-' } else { c })
        .collect();
    clean.trim_start_matches('+').parse().ok()
}

/// Half a unit of the last digit a figure prints: `170.2` → 0.05, `2.0e-3` → 5e-5.
fn rounding(figure: &str) -> f64 {
    let clean: String = figure
        .chars()
        .filter(|c| !c.is_whitespace())
        .map(|c| c.to_ascii_lowercase())
        .collect();
    let (mantissa, exponent) = match clean.split_once('e') {
        Some((m, e)) => (
            m.to_string(),
            e.replace('−', "-").parse::<i32>().unwrap_or(0),
        ),
        None => (clean.clone(), 0),
    };
    let decimals = mantissa
        .split_once('.')
        .map_or(0, |(_, d)| d.chars().filter(char::is_ascii_digit).count());
    0.5 * 10f64.powi(exponent - decimals as i32)
}

/// A file's text, whitespace collapsed (quotes are found in it), with where each of
/// its bytes stood in the file and whether the scan for figures reads it: markdown
/// without its code, link targets and comments; a scene's comments and captions.
struct Prose {
    text: String,
    /// Byte offset in the file of each byte of `text`.
    origin: Vec<usize>,
    /// Whether each byte of `text` is prose the scan reads.
    scanned: Vec<bool>,
    file_text: String,
}

impl Prose {
    fn of(path: &Path) -> Self {
        let file_text = std::fs::read_to_string(path).unwrap();
        let toml = path.extension().is_some_and(|e| e == "toml");
        let kept = if toml {
            toml_prose(&file_text)
        } else {
            markdown_prose(&file_text)
        };
        let mut text = String::new();
        let mut origin = Vec::new();
        let mut scanned = Vec::new();
        let mut space = true;
        for (i, c) in file_text.char_indices() {
            // A comment's `#` is no part of its prose, so that a quote may run on
            // over the comment's next line.
            if c.is_whitespace() || (toml && c == '#' && kept[i]) {
                if !space {
                    text.push(' ');
                    origin.push(i);
                    scanned.push(false);
                    space = true;
                }
                continue;
            }
            let at = text.len();
            text.push(c);
            origin.extend(std::iter::repeat_n(i, text.len() - at));
            scanned.extend(std::iter::repeat_n(kept[i], text.len() - at));
            space = false;
        }
        Self {
            text,
            origin,
            scanned,
            file_text,
        }
    }

    /// The 1-based line of byte `at` of the prose.
    fn line(&self, at: usize) -> usize {
        let i = self.origin.get(at).copied().unwrap_or(0);
        self.file_text[..i].matches('\n').count() + 1
    }
}

/// Which bytes of markdown are prose: not in fenced code, inline code, a link's
/// target, an HTML comment or an indented formula line (four spaces).
fn markdown_prose(text: &str) -> Vec<bool> {
    let mut kept = vec![true; text.len() + 1];
    let mut fenced = false;
    let mut offset = 0;
    for line in text.split_inclusive('\n') {
        let trimmed = line.trim_start();
        let fence = trimmed.starts_with("```");
        if fence || fenced || (line.starts_with("    ") && !trimmed.starts_with(['*', '-', '|'])) {
            kept[offset..offset + line.len()].fill(false);
        }
        if fence {
            fenced = !fenced;
        }
        offset += line.len();
    }
    let bytes = text.as_bytes();
    let mut i = 0;
    let mut code = None;
    while i < bytes.len() {
        match bytes[i] {
            b'`' => match code.take() {
                Some(start) => kept[start..=i].fill(false),
                None => code = Some(i),
            },
            b'\n' => code = None,
            b']' if code.is_none() && bytes.get(i + 1) == Some(&b'(') => {
                let end = text[i..].find(')').map_or(i, |e| i + e);
                kept[i..=end].fill(false);
                i = end;
            }
            b'<' if text[i..].starts_with("<!--") => {
                let end = text[i..].find("-->").map_or(text.len() - 1, |e| i + e + 2);
                kept[i..=end].fill(false);
                i = end;
            }
            _ => {}
        }
        i += 1;
    }
    kept
}

/// Which bytes of a scene are prose: its comments, and the text of its captions.
fn toml_prose(text: &str) -> Vec<bool> {
    let mut kept = vec![false; text.len() + 1];
    let mut offset = 0;
    for line in text.split_inclusive('\n') {
        let mut in_string = false;
        for (i, c) in line.char_indices() {
            match c {
                '"' => in_string = !in_string,
                '#' if !in_string => {
                    kept[offset + i..offset + line.len()].fill(true);
                    break;
                }
                _ => {}
            }
        }
        if let Some(rest) = line.trim_start().strip_prefix("text = \"") {
            let start = offset + line.len() - rest.len();
            let end = rest.rfind('"').map_or(start, |e| start + e);
            kept[start..end].fill(true);
        }
        offset += line.len();
    }
    kept
}

/// Units a published figure may carry, longest first where one begins another.
const UNITS: &[&str] = &[
    "dBFS",
    "dB",
    "kHz",
    "Hz",
    "µm",
    "um",
    "nm",
    "mm³/(N·m)",
    "mm³",
    "mm",
    "m/min",
    "m/s",
    "N·s/m",
    "N s/m",
    "N/mm²",
    "N/m",
    "N",
    "µs",
    "ms",
    "s",
    "%",
    "MB",
    "MiB",
    "GB",
    "GiB",
    "kB",
    "KB",
    "°",
    "kg·m²",
    "kg",
    "points/s",
];

/// A figure found in prose: where it is and its number.
#[derive(Debug, Clone, PartialEq)]
struct Found {
    at: std::ops::Range<usize>,
    value: f64,
    unit: String,
}

/// The figures with a unit in `text`, a factor `×1.14`, or a β: each number whose
/// digits are followed by a unit (or preceded by `×`, or by `β =` / `β ≈`).
fn figures(text: &str) -> Vec<Found> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let starts_number = b[i].is_ascii_digit()
            && (i == 0
                || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'.' || b[i - 1] == b'_'));
        if !starts_number {
            i += 1;
            continue;
        }
        let start = i;
        while i < b.len() && (b[i].is_ascii_digit() || b[i] == b'.') {
            i += 1;
        }
        // An exponent: e-5, e+3, e−5.
        if i < b.len() && (b[i] == b'e' || b[i] == b'E') {
            let rest = &text[i + 1..];
            let sign = if rest.starts_with('−') {
                '−'.len_utf8()
            } else {
                usize::from(rest.starts_with(['-', '+']))
            };
            if rest[sign..].starts_with(|c: char| c.is_ascii_digit()) {
                i += 1 + sign;
                while i < b.len() && b[i].is_ascii_digit() {
                    i += 1;
                }
            }
        }
        let digits = text[start..i].trim_end_matches('.');
        let end = start + digits.len();
        let Some(value) = number(digits) else {
            continue;
        };
        let before = text[..start].trim_end();
        let after = text[end..].trim_start_matches([' ', '\u{a0}', '\u{2009}', '\u{202f}']);
        let unit = UNITS
            .iter()
            .find(|u| {
                after.starts_with(**u)
                    && !after[u.len()..].starts_with(|c: char| c.is_alphanumeric() || c == '_')
            })
            .map(|u| (*u).to_string());
        let factor = before.ends_with('×');
        let beta = before.ends_with("β =") || before.ends_with("β ≈") || before.ends_with("β=");
        let (value, unit) = match (unit, factor || beta) {
            (Some(u), _) => (value, u),
            (None, true) => (value, if factor { "×" } else { "β" }.to_string()),
            (None, false) => continue,
        };
        // A sign written before it belongs to it.
        let signed = if before.ends_with('−') || before.ends_with('-') {
            let word = before.trim_end_matches(['−', '-']);
            word.is_empty() || word.ends_with([' ', '(', ',', '/', '='])
        } else {
            false
        };
        out.push(Found {
            at: start..end,
            value: if signed { -value } else { value },
            unit,
        });
    }
    out
}

// ---------------------------------------------------------------------------------
// Values: commands, JSON paths and expressions

/// Runs every command once, two at a time and then the benchmarks one at a time (so
/// that they time an otherwise idle machine), and parses what each prints (or the file
/// it writes) as JSON; a stream of JSON objects becomes an array.
fn run_commands(
    commands: &BTreeMap<String, CommandSpec>,
) -> BTreeMap<String, Result<Value, String>> {
    let is_bench = |spec: &CommandSpec| spec.args().starts_with("bench ");
    let mut results = BTreeMap::new();
    for (bench, workers) in [(false, 2), (true, 1)] {
        let todo: Vec<(&String, &CommandSpec)> = commands
            .iter()
            .filter(|(_, s)| is_bench(s) == bench)
            .collect();
        results.append(&mut run_some(&todo, workers));
    }
    results
}

fn run_some(
    todo: &[(&String, &CommandSpec)],
    workers: usize,
) -> BTreeMap<String, Result<Value, String>> {
    let bin = std::env::var_os("VIBROGRIND_CLAIMS_BIN").map_or_else(
        || PathBuf::from(env!("CARGO_BIN_EXE_vibrogrind")),
        PathBuf::from,
    );
    let next = std::sync::atomic::AtomicUsize::new(0);
    let results = std::sync::Mutex::new(BTreeMap::new());
    std::thread::scope(|s| {
        for _ in 0..workers {
            s.spawn(|| {
                loop {
                    let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    let Some((name, spec)) = todo.get(k) else {
                        break;
                    };
                    let started = std::time::Instant::now();
                    // `{out}` in a command is a folder of its own for what it writes.
                    let scratch = std::env::temp_dir()
                        .join(format!("vibrogrind-claims-{}-{name}", std::process::id()));
                    std::fs::create_dir_all(&scratch).unwrap();
                    let fill = |s: &str| s.replace("{out}", &scratch.to_string_lossy());
                    let out = Command::new(&bin)
                        .args(fill(spec.args()).split_whitespace())
                        .current_dir(common::root())
                        .env("RAYON_NUM_THREADS", "1")
                        .env("RERUN_ANALYTICS", "off")
                        .output();
                    let parsed = match out {
                        Err(e) => Err(format!("cannot run: {e}")),
                        Ok(o) if !o.status.success() => Err(format!(
                            "exit {:?}: {}",
                            o.status.code(),
                            String::from_utf8_lossy(&o.stderr).trim()
                        )),
                        Ok(o) => {
                            let text = match spec {
                                CommandSpec::Args(_) => {
                                    Ok(String::from_utf8_lossy(&o.stdout).into_owned())
                                }
                                CommandSpec::WritesFile { json, .. } => {
                                    std::fs::read_to_string(fill(json))
                                        .map_err(|e| format!("{json}: {e}"))
                                }
                            };
                            text.and_then(|t| parse_json(&t))
                        }
                    };
                    // What the command wrote was read: a failure to remove it loses nothing.
                    let _ = std::fs::remove_dir_all(&scratch);
                    eprintln!("claims: {name} ({:.1} s)", started.elapsed().as_secs_f64());
                    results.lock().unwrap().insert((*name).clone(), parsed);
                }
            });
        }
    });
    results.into_inner().unwrap()
}

/// JSON, or a stream of JSON values as an array.
fn parse_json(text: &str) -> Result<Value, String> {
    let values: Result<Vec<Value>, _> = serde_json::Deserializer::from_str(text)
        .into_iter::<Value>()
        .collect();
    match values {
        Ok(mut v) if v.len() == 1 => Ok(v.remove(0)),
        Ok(v) if !v.is_empty() => Ok(Value::Array(v)),
        Ok(_) => Err("printed nothing".into()),
        Err(e) => Err(format!("not JSON: {e}")),
    }
}

/// The number at `path` (`passes[3].mean_fn_n`, `[1].textbook.x`) in `v`.
fn at_path(v: &Value, path: &str) -> Result<f64, String> {
    let mut cur = v;
    let mut rest = path;
    while !rest.is_empty() {
        rest = rest.trim_start_matches('.');
        if let Some(after) = rest.strip_prefix('[') {
            let (index, tail) = after.split_once(']').ok_or("an unclosed [")?;
            let i: usize = index.parse().map_err(|_| format!("index `{index}`"))?;
            cur = cur.get(i).ok_or_else(|| format!("no [{i}] at `{path}`"))?;
            rest = tail;
        } else {
            let end = rest.find(['.', '[']).unwrap_or(rest.len());
            let key = &rest[..end];
            cur = cur
                .get(key)
                .ok_or_else(|| format!("no `{key}` at `{path}`"))?;
            rest = &rest[end..];
        }
    }
    match cur {
        Value::Number(n) => n
            .as_f64()
            .ok_or_else(|| format!("`{path}` is not a number")),
        Value::Bool(b) => Ok(f64::from(u8::from(*b))),
        other => Err(format!("`{path}` is {other}, not a number")),
    }
}

/// An expression over command outputs: numbers, `name:path` references, + − * / ^
/// (or **), parentheses and exp, ln, log10, abs, sqrt, min, max.
struct Expr<'a> {
    s: &'a [u8],
    i: usize,
    outputs: &'a BTreeMap<String, Result<Value, String>>,
}

impl Expr<'_> {
    fn eval(text: &str, outputs: &BTreeMap<String, Result<Value, String>>) -> Result<f64, String> {
        let mut e = Expr {
            s: text.as_bytes(),
            i: 0,
            outputs,
        };
        let v = e.sum()?;
        e.space();
        if e.i < e.s.len() {
            return Err(format!("`{text}`: unexpected `{}`", &text[e.i..]));
        }
        Ok(v)
    }

    fn space(&mut self) {
        while self.i < self.s.len() && self.s[self.i].is_ascii_whitespace() {
            self.i += 1;
        }
    }

    fn eat(&mut self, token: &str) -> bool {
        self.space();
        if self.s[self.i..].starts_with(token.as_bytes()) {
            self.i += token.len();
            true
        } else {
            false
        }
    }

    fn sum(&mut self) -> Result<f64, String> {
        let mut v = self.product()?;
        loop {
            if self.eat("+") {
                v += self.product()?;
            } else if self.eat("-") {
                v -= self.product()?;
            } else {
                return Ok(v);
            }
        }
    }

    fn product(&mut self) -> Result<f64, String> {
        let mut v = self.power()?;
        loop {
            // `**` is a power, which `power` has taken; a lone `*` is a product.
            if self.eat("*") {
                v *= self.power()?;
            } else if self.eat("/") {
                v /= self.power()?;
            } else {
                return Ok(v);
            }
        }
    }

    /// A power, right-associative: `2 ** 3 ** 2` is 2⁹.
    fn power(&mut self) -> Result<f64, String> {
        let base = self.unary()?;
        if self.eat("^") || self.eat("**") {
            return Ok(base.powf(self.power()?));
        }
        Ok(base)
    }

    fn unary(&mut self) -> Result<f64, String> {
        if self.eat("-") {
            return Ok(-self.unary()?);
        }
        self.atom()
    }

    fn atom(&mut self) -> Result<f64, String> {
        self.space();
        if self.eat("(") {
            let v = self.sum()?;
            return if self.eat(")") {
                Ok(v)
            } else {
                Err("a missing )".into())
            };
        }
        let start = self.i;
        let word_char = |c: u8| c.is_ascii_alphanumeric() || b"_.[]:".contains(&c);
        while self.i < self.s.len() && word_char(self.s[self.i]) {
            // An exponent's sign belongs to the number.
            if matches!(self.s[self.i], b'e' | b'E')
                && self.i > start
                && self.s[start].is_ascii_digit()
                && matches!(self.s.get(self.i + 1), Some(b'-' | b'+'))
            {
                self.i += 2;
                continue;
            }
            self.i += 1;
        }
        let word = std::str::from_utf8(&self.s[start..self.i]).map_err(|e| e.to_string())?;
        if word.is_empty() {
            return Err("a missing operand".into());
        }
        if let Ok(v) = word.parse::<f64>() {
            return Ok(v);
        }
        if let Some((name, path)) = word.split_once(':') {
            let out = self
                .outputs
                .get(name)
                .ok_or_else(|| format!("no command `{name}`"))?
                .as_ref()
                .map_err(|e| format!("`{name}` failed: {e}"))?;
            return at_path(out, path).map_err(|e| format!("{name}: {e}"));
        }
        if !self.eat("(") {
            return Err(format!("unknown `{word}`"));
        }
        let mut args = vec![self.sum()?];
        while self.eat(",") {
            args.push(self.sum()?);
        }
        if !self.eat(")") {
            return Err("a missing ) after the arguments".into());
        }
        let one = |f: fn(f64) -> f64| match args.as_slice() {
            [x] => Ok(f(*x)),
            _ => Err(format!("{word} takes one argument")),
        };
        match word {
            "exp" => one(f64::exp),
            "ln" => one(f64::ln),
            "log10" => one(f64::log10),
            "abs" => one(f64::abs),
            "sqrt" => one(f64::sqrt),
            "min" => Ok(args.iter().copied().fold(f64::INFINITY, f64::min)),
            "max" => Ok(args.iter().copied().fold(f64::NEG_INFINITY, f64::max)),
            _ => Err(format!("unknown function `{word}`")),
        }
    }
}

// ---------------------------------------------------------------------------------
// Inputs and limits

/// The factors and units a scene key's value is published in, from its name.
fn unit_forms(key: &str) -> Vec<(f64, &'static str)> {
    let ends = |s: &str| key.ends_with(s);
    if ends("_hz") {
        vec![(1.0, "Hz"), (1e-3, "kHz")]
    } else if ends("_um") {
        vec![(1.0, "µm"), (1.0, "um"), (1e3, "nm"), (1e-3, "mm")]
    } else if ends("_mm") {
        vec![(1.0, "mm"), (1e3, "µm"), (1e3, "um")]
    } else if ends("_m_per_s") {
        vec![(1.0, "m/s")]
    } else if ends("_m_per_min") {
        vec![(1.0, "m/min")]
    } else if ends("_ns_per_m") {
        vec![(1.0, "N·s/m"), (1.0, "N s/m")]
    } else if ends("_n_per_mm2") {
        vec![(1.0, "N/mm²")]
    } else if ends("_mm3_per_n_m") {
        vec![(1.0, "mm³/(N·m)")]
    } else if ends("_kg_m2") {
        vec![(1.0, "kg·m²")]
    } else if ends("_n_per_m") {
        vec![(1.0, "N/m")]
    } else if ends("_kg") {
        vec![(1.0, "kg")]
    } else if ends("_s") {
        vec![(1.0, "s"), (1e3, "ms")]
    } else if ends("_n") {
        vec![(1.0, "N")]
    } else if ends("_m") {
        vec![(1e3, "mm")]
    } else {
        Vec::new()
    }
}

/// Every (value, unit) the scenes set: each numeric key of each scene, in the units
/// its name allows.
fn inputs(scenes: &[PathBuf]) -> Vec<(f64, &'static str)> {
    fn walk(v: &Value, key: &str, out: &mut Vec<(f64, &'static str)>) {
        match v {
            Value::Object(map) => map.iter().for_each(|(k, v)| walk(v, k, out)),
            Value::Array(items) => items.iter().for_each(|v| walk(v, key, out)),
            Value::Number(n) => {
                if let Some(x) = n.as_f64() {
                    out.extend(unit_forms(key).into_iter().map(|(f, u)| (x * f, u)));
                }
            }
            _ => {}
        }
    }
    let mut out = Vec::new();
    for path in scenes {
        let scene = vibrogrind::scene::Scene::load(path)
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        walk(&serde_json::to_value(&scene).unwrap(), "", &mut out);
    }
    for l in vibrogrind::scene::limits::LIMITS {
        for v in [l.lo, l.hi] {
            out.extend(unit_forms(l.key).into_iter().map(|(f, u)| (v * f, u)));
        }
    }
    out
}

fn same_unit(a: &str, b: &str) -> bool {
    a == b || (a == "um" && b == "µm") || (a == "µm" && b == "um")
}

// ---------------------------------------------------------------------------------
// The check

/// The files the registry scans, each with its prose.
fn scanned(reg: &Registry) -> Vec<(String, Prose)> {
    let root = common::root();
    let mut files = Vec::new();
    for f in &reg.files {
        match f.split_once("/*") {
            Some((dir, ext)) => {
                let mut names: Vec<String> = std::fs::read_dir(root.join(dir))
                    .unwrap()
                    .filter_map(|e| e.ok()?.file_name().into_string().ok())
                    .filter(|n| n.ends_with(ext.trim_start_matches('.')) && !n.starts_with('.'))
                    .map(|n| format!("{dir}/{n}"))
                    .collect();
                names.sort();
                files.extend(names);
            }
            None => files.push(f.clone()),
        }
    }
    files.retain(|f| !reg.generated.contains(f) && !reg.history.contains(f));
    files
        .into_iter()
        .map(|f| {
            let prose = Prose::of(&root.join(&f));
            (f, prose)
        })
        .collect()
}

/// Where a quote stands in a file's prose (every occurrence), with its figures'
/// ranges there.
fn locate(prose: &Prose, quote: &str) -> Vec<Vec<std::ops::Range<usize>>> {
    // The prose is whitespace-collapsed, so the quote is too before its braces go.
    let collapsed = quote.split_whitespace().collect::<Vec<_>>().join(" ");
    let (text, figures) = unbrace(&collapsed);
    prose
        .text
        .match_indices(&text)
        .map(|(at, _)| figures.iter().map(|r| at + r.start..at + r.end).collect())
        .collect()
}

#[test]
fn every_published_figure_is_generated_registered_an_input_or_fixed() {
    let reg = registry();
    let files = scanned(&reg);
    let prose_of = |f: &str| files.iter().find(|(n, _)| n == f).map(|(_, p)| p);
    let outputs = run_commands(&reg.commands);
    let mut problems = Vec::new();
    for (name, out) in &outputs {
        if let Err(e) = out {
            problems.push(format!(
                "command `{name}` ({}): {e}",
                reg.commands[name].args()
            ));
        }
    }
    // Ranges of each file's prose that the registry accounts for.
    let mut covered: BTreeMap<String, Vec<std::ops::Range<usize>>> = BTreeMap::new();
    let mut registered = 0;
    for c in &reg.claim {
        let Some(prose) = prose_of(&c.file) else {
            problems.push(format!(
                "{}: not a scanned file (claim «{}»)",
                c.file, c.quote
            ));
            continue;
        };
        let places = locate(prose, &c.quote);
        let (plain, braced) = unbrace(&c.quote);
        if places.is_empty() {
            problems.push(format!(
                "{}: the quote «{}» is not in the file",
                c.file, plain
            ));
            continue;
        }
        if braced.len() != c.values.len() {
            problems.push(format!(
                "{}: «{}» has {} figures and {} values",
                c.file,
                c.quote,
                braced.len(),
                c.values.len()
            ));
            continue;
        }
        for (figure, expr) in braced.iter().map(|r| &plain[r.clone()]).zip(&c.values) {
            registered += 1;
            let value = match Expr::eval(expr, &outputs) {
                Ok(v) => v,
                Err(e) => {
                    problems.push(format!("{}: «{plain}»: {e}", c.file));
                    continue;
                }
            };
            let bounds = c
                .tolerance
                .as_ref()
                .and_then(toml::Value::as_array)
                .map(|b| {
                    b.iter()
                        .filter_map(|x| x.as_float().or_else(|| x.as_integer().map(|i| i as f64)))
                        .collect::<Vec<_>>()
                });
            let holds = if let Some(b) = bounds {
                // A figure in words ("ten passes") or a bound: the value lies in [lo, hi].
                b.len() == 2 && b[0] <= value && value <= b[1]
            } else {
                let Some(shown) = number(figure) else {
                    problems.push(format!(
                        "{}: «{figure}» in «{plain}» is not a number",
                        c.file
                    ));
                    continue;
                };
                match &c.tolerance {
                    Some(toml::Value::String(s)) if s == "bench" => {
                        value.abs() <= 2.0 * shown.abs() && shown.abs() <= 2.0 * value.abs()
                    }
                    Some(toml::Value::Float(t)) => (shown - value).abs() <= *t,
                    Some(toml::Value::Integer(t)) => (shown - value).abs() <= *t as f64,
                    _ => (shown - value).abs() <= rounding(figure) * (1.0 + 1e-9),
                }
            };
            if !holds {
                problems.push(format!(
                    "{}:{}: «{plain}» says {figure}, the command gives {value} ({expr})",
                    c.file,
                    prose.line(places[0][0].start)
                ));
            }
        }
        covered
            .entry(c.file.clone())
            .or_default()
            .extend(places.into_iter().flatten());
    }
    // The generated report: each verdict's figures and reasons in docs/reproduction.md
    // are what `reproduce` gives now.
    if let Some(Ok(now)) = outputs.get("reproduce") {
        let md = std::fs::read_to_string(common::root().join("docs/reproduction.md")).unwrap();
        for c in now["claims"].as_array().into_iter().flatten() {
            for key in ["model", "reason"] {
                let text = c[key].as_str().unwrap_or_default();
                if text.is_empty() || !md.contains(text) {
                    problems.push(format!(
                        "docs/reproduction.md: the {key} of «{}» is not what `reproduce` gives now («{text}»): run scripts/reproduce-docs.sh",
                        c["claim"].as_str().unwrap_or_default()
                    ));
                }
            }
        }
    } else {
        problems.push(
            "the registry runs no `reproduce`, so docs/reproduction.md goes unchecked".into(),
        );
    }
    let mut fixed = 0;
    for f in &reg.fixed {
        let Some(prose) = prose_of(&f.file) else {
            problems.push(format!(
                "{}: not a scanned file (fixed «{}»)",
                f.file, f.quote
            ));
            continue;
        };
        let places = locate(prose, &f.quote);
        if places.is_empty() || f.why.trim().is_empty() {
            problems.push(format!(
                "{}: the fixed quote «{}» is not in the file, or gives no reason",
                f.file,
                unbrace(&f.quote).0
            ));
        }
        fixed += places.first().map_or(0, Vec::len);
        covered
            .entry(f.file.clone())
            .or_default()
            .extend(places.into_iter().flatten());
    }
    // The scan: every figure with a unit must be accounted for.
    let root = common::root();
    let mut scenes: Vec<PathBuf> = std::fs::read_dir(root.join("scenes"))
        .unwrap()
        .filter_map(|e| Some(e.ok()?.path()))
        .filter(|p| {
            p.extension().is_some_and(|e| e == "toml")
                && !p.file_name().unwrap().to_string_lossy().starts_with('.')
        })
        .collect();
    scenes.extend(reg.input_scenes.iter().map(|s| root.join(s)));
    let inputs = inputs(&scenes);
    let mut scanned_figures = 0;
    for (file, prose) in &files {
        let spans = covered.get(file).map_or(&[][..], Vec::as_slice);
        for f in figures(&prose.text) {
            if !prose.scanned[f.at.start] {
                continue;
            }
            scanned_figures += 1;
            let overlaps = spans
                .iter()
                .any(|r| r.start < f.at.end && f.at.start < r.end);
            // An input as printed: within half a unit of the figure's last digit
            // (143.3 Hz for 143.333… Hz).
            let half = rounding(&prose.text[f.at.clone()]) * (1.0 + 1e-9);
            let is_input = inputs
                .iter()
                .any(|(v, u)| same_unit(u, &f.unit) && (v - f.value).abs() <= half);
            if !(overlaps || is_input) {
                // Five words before and three after, the figure braced: a quote to
                // register or fix it by.
                let before: Vec<&str> = prose.text[..f.at.start].rsplitn(6, ' ').collect();
                let before = before[..before.len().min(5)]
                    .iter()
                    .rev()
                    .copied()
                    .collect::<Vec<_>>()
                    .join(" ");
                let after: Vec<&str> = prose.text[f.at.end..].splitn(5, ' ').take(4).collect();
                problems.push(format!(
                    "{file}:{}: {} {} is not registered, an input or fixed: «{before}{{{}}}{}»",
                    prose.line(f.at.start),
                    &prose.text[f.at.clone()],
                    f.unit,
                    &prose.text[f.at.clone()],
                    after.join(" ")
                ));
            }
        }
    }
    eprintln!(
        "claims: {registered} figures registered, {fixed} fixed; {scanned_figures} figures with units scanned in {} files",
        files.len()
    );
    assert!(
        problems.is_empty(),
        "{} problems:\n{}",
        problems.len(),
        problems.join("\n")
    );
}

/// The check's parts can fail: a figure changed by hand, a quote gone, a figure with a
/// unit nobody accounts for, and each kind of number the docs print.
#[test]
fn each_part_of_the_check_catches_what_breaks_it() {
    assert_eq!(rounding("170.2"), 0.05);
    assert!((rounding("2.0e-3") - 5e-5).abs() < 1e-18);
    assert_eq!(rounding("13"), 0.5);
    assert_eq!(number("−7e-5"), Some(-7e-5));
    assert_eq!(number("41 269"), Some(41269.0));
    assert_eq!(number("+2.0e-3"), Some(2e-3));
    let (text, figures) = unbrace("peaks at {170.2} Hz ({{x}})");
    assert_eq!(text, "peaks at 170.2 Hz ({x})");
    assert_eq!(&text[figures[0].clone()], "170.2");
    let found: Vec<(f64, String)> =
        figures_of("rings at 286.0 Hz, ×1.44 per pass, β = 0.9996; 5 µm; Fig. 7; 2 cores; −7e-5 s");
    assert_eq!(
        found,
        vec![
            (286.0, "Hz".to_string()),
            (1.44, "×".into()),
            (0.9996, "β".into()),
            (5.0, "µm".into()),
            (-7e-5, "s".into())
        ]
    );
    let outputs = BTreeMap::from([(
        "a".to_string(),
        Ok(serde_json::json!({"passes": [{"g": 1.1}, {"g": 1.2}], "x": 2.0})),
    )]);
    let v = Expr::eval(
        "(a:passes[1].g - 1) * 100 + max(1, a:x) ** 2 - exp(0)",
        &outputs,
    )
    .unwrap();
    assert!((v - (20.0 + 4.0 - 1.0)).abs() < 1e-12, "{v}");
    assert!(Expr::eval("a:passes[5].g", &outputs).is_err());
    assert!((Expr::eval("1e-3*2", &outputs).unwrap() - 2e-3).abs() < 1e-18);
    assert_eq!(Expr::eval("2 ** 3 ** 2", &outputs), Ok(512.0));
    assert_eq!(Expr::eval("2 * 3 ^ 2", &outputs), Ok(18.0));
    // Markdown's code and links are not prose; a scene's comments and captions are.
    let md = markdown_prose("a `140 Hz` b [c](d 5 Hz) e\n```\n9 µm\n```\nf\n");
    let kept: String = "a `140 Hz` b [c](d 5 Hz) e\n```\n9 µm\n```\nf\n"
        .char_indices()
        .filter(|(i, _)| md[*i])
        .map(|(_, c)| c)
        .collect();
    assert!(
        !kept.contains("140") && !kept.contains("5 Hz") && !kept.contains("9 µm"),
        "{kept}"
    );
    let toml = "x = 5.0 # 5 Hz\ntext = \"3 µm\"\n";
    let t = toml_prose(toml);
    let kept: String = toml
        .char_indices()
        .filter(|(i, _)| t[*i])
        .map(|(_, c)| c)
        .collect();
    assert_eq!(kept, "# 5 Hz\n3 µm");
}

fn figures_of(text: &str) -> Vec<(f64, String)> {
    figures(text)
        .into_iter()
        .map(|f| (f.value, f.unit))
        .collect()
}
