#!/usr/bin/env bash
# Records the shipped scenes headless and takes screenshots of the real Rerun viewer
# (the pinned 0.36.3) under Xvfb, into screenshots/ (honours CARGO_TARGET_DIR). Needs root for apt-get the first
# time. The viewer exits with status 102 after a screenshot ("Failed to take store
# hub"), so success is judged by the PNG.
set -euo pipefail
cd "$(dirname "$0")/.."

if [ ! -x .venv/bin/rerun ]; then
  python3 -m venv .venv
  .venv/bin/pip install --quiet rerun-sdk==0.36.3
fi
if ! command -v xvfb-run >/dev/null || ! command -v xdotool >/dev/null; then
  apt-get update -qq
  apt-get install -y -qq xvfb mesa-vulkan-drivers libvulkan1 libgl1-mesa-dri libegl1 xauth xdotool
fi
cargo build --release
bin=$(realpath "${CARGO_TARGET_DIR:-target}/release/vibrogrind")

# A viewer already running on port 9876 would take the file and exit at once.
if (exec 3<>/dev/tcp/127.0.0.1/9876) 2>/dev/null; then
  echo "a Rerun viewer is running on port 9876: close it first" >&2
  exit 1
fi

shoot() { # shoot RECORDING PNG
  rm -f "$2"
  # The pointer goes to the empty middle of the top bar (twice, as the window may map
  # late), so that no hover tooltip covers a view. RUST_LOG=error keeps the viewer's log notices (Docker,
  # software rasterizer, the gRPC port) from being shown as toasts over the views.
  RUST_LOG=error RERUN_ANALYTICS=off timeout 90 xvfb-run -a -s "-screen 0 1920x1200x24" sh -c \
    ".venv/bin/rerun --screenshot-to '$2' --window-size 1600x900 '$1' & sleep 1.5; xdotool mousemove 700 12; sleep 2; xdotool mousemove 700 12; wait" \
    >/dev/null 2>&1 || true
  if [ ! -s "$2" ]; then
    echo "no screenshot from $1" >&2
    exit 1
  fi
  echo "wrote $2"
}

for scene in paper-compare paper-conventional paper-vibratory lesson-switch-on-vibration what-if-reciprocating; do
  "$bin" run "scenes/$scene.toml" --headless
  shoot "recordings/$scene-latest.rrd" "screenshots/$scene.png"
done

# The flagship run's contact close-up and ground surface (the same run, opened on
# those tabs).
"$bin" run scenes/paper-compare.toml --save recordings/contact-closeup.rrd --view contact
shoot recordings/contact-closeup.rrd screenshots/contact-closeup.png
"$bin" run scenes/paper-compare.toml --save recordings/surface-relief.rrd --view surface
shoot recordings/surface-relief.rrd screenshots/surface-relief.png
"$bin" run scenes/paper-compare.toml --save recordings/one-grit.rrd --view grit
shoot recordings/one-grit.rrd screenshots/one-grit.png

# One grit's chip at low work speed, where the work runs backwards at the end.
"$bin" run scenes/lesson-grain-path.toml --save recordings/lesson-grain-path.rrd --view grit
shoot recordings/lesson-grain-path.rrd screenshots/lesson-grain-path.png

# What a run rings at: the low-damping what-if for 2 s, opened on its spectra.
printf 'extends = "../scenes/what-if-low-bearing-damping.toml"\nt_end_s = 2.0\n' \
  > recordings/spectrum.toml
"$bin" run recordings/spectrum.toml --save recordings/spectrum.rrd --view spectrum
shoot recordings/spectrum.rrd screenshots/spectrum.png

# The stability chart: the gain per pass over work speed × exciter amplitude.
"$bin" stability scenes/paper-vibratory.toml \
  --chart work_speed_m_per_min=1:19:19 --chart exciter_amplitude_um=0:30:16 \
  --out recordings/stability >/dev/null
shoot recordings/stability/stability.rrd screenshots/stability-chart.png

# Stability lobes: the boundary (gain 1) over table feed × depth of cut, on the
# machine with four times the bearing damping, where it runs through the chart.
"$bin" stability scenes/what-if-damped-bearings.toml \
  --chart work_speed_m_per_min=1:30:117 --chart depth_um=0.25:20:80 \
  --out recordings/stability-lobes >/dev/null
shoot recordings/stability-lobes/stability.rrd screenshots/stability-lobes.png
