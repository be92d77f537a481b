#!/usr/bin/env bash
# The web viewer in a real browser: starts `vibrogrind run --web` on a free port with
# a short compare scene, opens the page in headless Chromium (Debian's, driven by
# Playwright's Python package), waits until the viewer shows the recording, saves
# screenshots/web-viewer.png and checks that the page shows the two machines and
# their plots (their colours), not the welcome screen. Before the browser opens, a
# stranger logs a recording of their own into the stream with the Rerun Python SDK
# (`rr.connect_grpc`): the stream is read-only, so the browser still shows the run.
# Installs chromium (apt), and playwright, pillow and rerun-sdk (into .venv) where missing.
# Usage: scripts/web-check.sh   (honours CARGO_TARGET_DIR)
set -euo pipefail
cd "$(dirname "$0")/.."

. scripts/browser.sh
browser_setup rerun=rerun-sdk==0.36.3

work=$(mktemp -d)
trap 'kill -INT "$pid" 2>/dev/null || true; rm -rf "$work"' EXIT
cat >"$work/short.toml" <<EOF
extends = "$PWD/scenes/paper-compare.toml"
t_end_s = 0.3
EOF
port=$(free_ports 2 19090)
(cd "$work" && exec "$bin" run short.toml --web --port "$port" --speed max --no-controls \
  </dev/null 2>"$work/log") &
pid=$!
url=""
for _ in $(seq 1 300); do
  url=$(grep -o 'http://127.0.0.1:[0-9]*/?url=[^ ]*' "$work/log" | head -1 || true)
  [ -n "$url" ] && grep -q "still serving" "$work/log" && break
  kill -0 "$pid" 2>/dev/null || break
  sleep 0.2
done
[ -n "$url" ] || { cat "$work/log"; echo "web-check: no URL printed"; exit 1; }
stream="rerun+http://127.0.0.1:$((port + 1))/proxy"
echo "web-check: a stranger logs into $stream"
RUST_LOG=error .venv/bin/python - "$stream" >"$work/intruder" 2>&1 <<'PY' || true
import sys
import time

import rerun as rr

rr.init("intruder", recording_id="intruder")
rr.connect_grpc(sys.argv[1])
for i in range(20):
    rr.log(f"intruder/{i}", rr.TextDocument("not the lesson"))
time.sleep(1)
rr.disconnect()
PY
grep -q "read-only" "$work/intruder" ||
  { cat "$work/intruder"; echo "web-check: the stream did not refuse the stranger's recording"; exit 1; }
echo "web-check: refused ($(grep -o 'this vibrogrind stream is read-only[^(]*' "$work/intruder" | head -1))"
echo "web-check: opening $url"
mkdir -p screenshots
.venv/bin/python scripts/web_check.py "$url" screenshots/web-viewer.png
kill -INT "$pid"
wait "$pid"
echo "web-check: passed; screenshots/web-viewer.png"
