#!/usr/bin/env bash
# A class run from the browser, in a real browser: starts `vibrogrind class` on a
# short vibratory scene, opens the teacher's page (its URL with the token) in headless
# Chromium (Debian's, driven by Playwright), presses Start, moves the frequency slider
# to 200 Hz, and checks that a students' page (no token) watches only: its controls
# are disabled and a control request from it gets HTTP 403. After the run, the
# recorded controls must hold exactly the teacher's change, at the time the page
# said. Saves screenshots/class.png (the control page beside the viewer).
# Installs chromium (apt) and playwright + pillow (into .venv) where missing.
# Usage: scripts/class-check.sh   (honours CARGO_TARGET_DIR)
set -euo pipefail
cd "$(dirname "$0")/.."

. scripts/browser.sh
browser_setup

work=$(mktemp -d)
trap 'kill -INT "$pid" 2>/dev/null || true; rm -rf "$work"' EXIT
cat >"$work/short.toml" <<TOML
extends = "$PWD/scenes/paper-vibratory.toml"
t_end_s = 1.5
TOML
port=$(free_ports 3 19190)
(cd "$work" && exec "$bin" class short.toml --port "$port" --speed 0.05 \
  --record-controls "$work/controls.toml" </dev/null 2>"$work/log") &
pid=$!
teacher=""
for _ in $(seq 1 300); do
  teacher=$(grep -o 'http://127.0.0.1:[0-9]*/?token=[0-9a-f]*' "$work/log" | head -1 || true)
  [ -n "$teacher" ] && break
  kill -0 "$pid" 2>/dev/null || break
  sleep 0.2
done
[ -n "$teacher" ] || { cat "$work/log"; echo "class-check: no teacher URL printed"; exit 1; }
student=${teacher%%\?*}
echo "class-check: teacher $teacher, students $student"
mkdir -p screenshots
.venv/bin/python scripts/class_check.py "$teacher" "$student" screenshots/class.png | tee "$work/page"
# The run is over (the script waited for it): end the class, then check its record.
kill -INT "$pid"
wait "$pid" || true
cat "$work/log"
changed=$(grep -o 'changed at t = [0-9.]*' "$work/page" | grep -o '[0-9.]*$')
python3 - "$work/controls.toml" "$changed" <<'PY'
import sys
import tomllib

with open(sys.argv[1], "rb") as f:
    events = tomllib.load(f).get("events", [])
changed = float(sys.argv[2])
print(f"class-check: recorded {events}")
assert len(events) == 1, f"the run took {len(events)} changes, not the teacher's one"
e = events[0]
assert e.get("exciter_frequency_hz") == 200.0, e
# Applied at the next step after the page's request, which the page timed.
assert changed - 1e-3 <= e["t_s"] <= changed + 0.05, (e["t_s"], changed)
print(f"class-check: 200 Hz from t = {e['t_s']} s (the page asked at {changed} s)")
PY
grep -q "vibration frequency 200 Hz at t = " "$work/log" ||
  { echo "class-check: the terminal did not say the change"; exit 1; }
echo "class-check: passed; screenshots/class.png"
