#!/usr/bin/env bash
# Regenerates docs/reproduction.md and its figures and data in docs/reproduction/
# from the shipped scenes (the full `vibrogrind reproduce`, about 20 s here).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo run --release --quiet -- reproduce --out docs/reproduction
sed -e 's#](\([A-Za-z0-9_-]*\.svg\))#](reproduction/\1)#g' \
    -e 's#`reproduce.rrd`#`reproduction/reproduce.rrd`#' \
    docs/reproduction/report.md > docs/reproduction.md
rm docs/reproduction/report.md
echo "wrote docs/reproduction.md"
