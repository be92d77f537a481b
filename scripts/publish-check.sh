#!/usr/bin/env bash
# The published lesson page in a real browser: records the six lessons, publishes
# them (`vibrogrind publish`), serves the folder with `python3 -m http.server` as any
# static host would, opens the index in headless Chromium (Debian's, driven by
# Playwright), follows one lesson's link into the viewer and checks that the machine
# renders and that the console shows no error of ours. Saves screenshots/published.png
# (the index beside the lesson open in the viewer) and prints the folder's size.
# Installs chromium (apt) and playwright + pillow (into .venv) where missing.
# Usage: scripts/publish-check.sh   (honours CARGO_TARGET_DIR)
set -euo pipefail
cd "$(dirname "$0")/.."

. scripts/browser.sh
browser_setup

work=$(mktemp -d)
trap 'kill "$server" 2>/dev/null || true; rm -rf "$work"' EXIT
lessons=()
for scene in scenes/lesson-*.toml; do
  name=$(basename "$scene" .toml)
  "$bin" run "$scene" --save "$work/$name.rrd" >/dev/null
  lessons+=("$work/$name.rrd")
done
"$bin" publish "${lessons[@]}" --out "$work/site"
echo "publish-check: the folder holds $(du -sh --apparent-size "$work/site" | cut -f1)B"

port=$(free_ports 1 19600)
python3 -m http.server "$port" --bind 127.0.0.1 -d "$work/site" >"$work/http.log" 2>&1 &
server=$!
for _ in $(seq 1 50); do
  python3 -c "import urllib.request; urllib.request.urlopen('http://127.0.0.1:$port/')" 2>/dev/null && break
  sleep 0.1
done
mkdir -p screenshots
.venv/bin/python scripts/publish_check.py "http://127.0.0.1:$port/" "${#lessons[@]}" screenshots/published.png
if grep -q '" 404 ' "$work/http.log"; then
  grep '" 404 ' "$work/http.log"
  echo "publish-check: the page asked for files the folder does not have"
  exit 1
fi
echo "publish-check: passed; screenshots/published.png"
