#!/usr/bin/env bash
# Regenerates docs/reproduction.md and its figures and data in docs/reproduction/,
# from the shipped scenes (the full `vibrogrind reproduce`, about 20 s here), and the
# work-precision diagrams in docs/work-precision/.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo run --release --quiet -- reproduce --out docs/reproduction
sed -e 's#](\([A-Za-z0-9_-]*\.svg\))#](reproduction/\1)#g' \
    -e 's#`reproduce.rrd`#`reproduction/reproduce.rrd`#' \
    docs/reproduction/report.md > docs/reproduction.md
rm docs/reproduction/report.md
echo "wrote docs/reproduction.md"
# The paper scenes' work-precision diagrams (docs/model.md §5), timed one run after
# the other: run it on an idle machine.
for scene in paper-conventional paper-vibratory; do
    cargo run --release --quiet -- bench "scenes/$scene.toml" --repeat 5 \
        --work-precision docs/work-precision > /dev/null
done
echo "wrote docs/work-precision/"
