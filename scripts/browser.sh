# Sourced by the browser checks (web-check.sh, publish-check.sh, class-check.sh):
# Debian's Chromium and Playwright's Python package, and the release binary.
#   browser_setup [MODULE=SPEC...]  installs chromium (apt), playwright and pillow
#                                   (and each SPEC, imported as MODULE) into .venv where
#                                   missing, builds the release binary, sets $bin to it
#   free_ports N FIRST              the first port P from FIRST with P … P+N-1 free on
#                                   loopback, in steps of N

browser_setup() {
  if [ ! -x /usr/bin/chromium ]; then
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null
  fi
  [ -x .venv/bin/python ] || python3 -m venv .venv
  local modules="playwright, PIL" specs=(playwright pillow)
  for pair in "$@"; do
    modules="$modules, ${pair%%=*}"
    specs+=("${pair#*=}")
  done
  .venv/bin/python -c "import $modules" 2>/dev/null ||
    .venv/bin/pip install --quiet "${specs[@]}"
  cargo build --release --quiet
  bin=$(realpath "${CARGO_TARGET_DIR:-target}/release/vibrogrind")
}

free_ports() {
  python3 - "$1" "$2" <<'PY'
import socket
import sys

n, first = int(sys.argv[1]), int(sys.argv[2])
for p in range(first, first + 900, n):
    try:
        for q in range(p, p + n):
            s = socket.socket()
            s.bind(("127.0.0.1", q))
            s.close()
        print(p)
        break
    except OSError:
        pass
PY
}
