//! The sound of a run (issue "Teach it", §3): `summary --audio` writes a valid 16-bit
//! mono WAV as long as the simulated time, and what it rings at in the late passes of
//! the low-damping what-if is the chatter the run's own spectrum finds there.
// Tests may unwrap: a failure is the test failing.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::process::Command;

use rustfft::FftPlanner;
use rustfft::num_complex::Complex;
use vibrogrind::sim;

/// The frequency of the largest line above 5 Hz of `x` at `rate_hz` (Hann window,
/// zero padding to 16 times the length; the bin's centre).
fn peak_hz(x: &[f64], rate_hz: f64) -> f64 {
    let n = x.len();
    let padded = (16 * n).next_power_of_two();
    let mean = x.iter().sum::<f64>() / n as f64;
    let mut buffer: Vec<Complex<f64>> = x
        .iter()
        .enumerate()
        .map(|(i, v)| {
            let w = 0.5 - 0.5 * (std::f64::consts::TAU * i as f64 / (n - 1) as f64).cos();
            Complex::new((v - mean) * w, 0.0)
        })
        .chain(std::iter::repeat(Complex::new(0.0, 0.0)))
        .take(padded)
        .collect();
    FftPlanner::new()
        .plan_fft_forward(padded)
        .process(&mut buffer);
    let bin = rate_hz / padded as f64;
    let (k, _) = buffer[..padded / 2]
        .iter()
        .enumerate()
        .filter(|(k, _)| *k as f64 * bin > 5.0)
        .max_by(|a, b| a.1.norm().total_cmp(&b.1.norm()))
        .unwrap();
    k as f64 * bin
}

#[test]
fn the_sound_of_chatter_rings_at_the_runs_dominant_frequency() {
    let dir = std::env::temp_dir().join("vibrogrind-tests");
    std::fs::create_dir_all(&dir).unwrap();
    let scene_file = dir.join("audio-what-if.toml");
    std::fs::write(
        &scene_file,
        format!(
            "extends = \"{}\"\nt_end_s = 0.9\nmode = \"conventional\"\ncompare = false\n",
            common::root()
                .join("scenes/what-if-low-bearing-damping.toml")
                .display()
        ),
    )
    .unwrap();
    let wav = dir.join("what-if.wav");
    let _ = std::fs::remove_file(&wav);
    let out = Command::new(env!("CARGO_BIN_EXE_vibrogrind"))
        .args(["summary", "--json", "--audio"])
        .arg(&wav)
        .arg(&scene_file)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("sound of the conventional run saved to"),
        "{err}"
    );
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();

    let mut reader = hound::WavReader::open(&wav).unwrap();
    let spec = reader.spec();
    assert_eq!(spec.channels, 1);
    assert_eq!(spec.bits_per_sample, 16);
    assert_eq!(spec.sample_format, hound::SampleFormat::Int);
    let rate_hz = f64::from(spec.sample_rate);
    let samples: Vec<f64> = reader
        .samples::<i16>()
        .map(|s| f64::from(s.unwrap()) / f64::from(i16::MAX))
        .collect();
    // As long as the run: the first sample at t = 0, the last within one sample of the end.
    let scene = sim::load(&scene_file).unwrap();
    let duration_s = (samples.len() - 1) as f64 / rate_hz;
    assert!(
        (duration_s - scene.t_end_s).abs() <= 1.0 / rate_hz,
        "{duration_s} s against {} s",
        scene.t_end_s
    );
    // Not silence, and within full scale.
    let loud = samples.iter().fold(0.0f64, |m, s| m.max(s.abs()));
    assert!(loud > 0.5 && loud <= 1.0, "peak {loud}");

    // The late passes, where the chatter has grown: the sound's line is the run's.
    let passes = summary["passes"].as_array().unwrap();
    let mut checked = 0;
    for p in passes.iter().filter(|p| p["pass"].as_u64().unwrap() >= 4) {
        let (start, end) = (p["start_s"].as_f64().unwrap(), p["end_s"].as_f64().unwrap());
        let (a, b) = ((start * rate_hz).ceil() as usize, (end * rate_hz) as usize);
        if b > samples.len() || b - a < 1000 {
            continue;
        }
        let heard = peak_hz(&samples[a..b], rate_hz);
        let dominant = p["dominant_frequency_hz"].as_f64().unwrap();
        assert!(dominant > 280.0, "pass {}: {dominant} Hz", p["pass"]);
        // Half the spacing of the wheel roots a pass can resolve, 1/(2·τ_p).
        let tolerance = 0.5 / (end - start);
        assert!(
            (heard - dominant).abs() <= tolerance,
            "pass {}: heard {heard} Hz, the run's z_rel {dominant} Hz",
            p["pass"]
        );
        // The strongest line `--audio` reports for the pass is the one in the file.
        let reported = summary["audio"][0]["passes"]
            .as_array()
            .unwrap()
            .iter()
            .find(|a| a["pass"] == p["pass"])
            .map(|a| a["lines"][0]["frequency_hz"].as_f64().unwrap())
            .unwrap();
        assert!(
            (reported - heard).abs() <= tolerance,
            "pass {}: reported {reported} Hz, the file's peak {heard} Hz",
            p["pass"]
        );
        checked += 1;
    }
    assert!(checked >= 2, "{checked} late passes checked");
}

#[test]
fn a_compare_run_asks_which_run_to_hear() {
    let out = Command::new(env!("CARGO_BIN_EXE_vibrogrind"))
        .args(["summary", "--audio", "x.wav"])
        .arg(common::root().join("scenes/paper-compare.toml"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(err.contains("choose the run with --mode"), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
}
