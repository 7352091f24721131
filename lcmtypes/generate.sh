#!/bin/sh
# Regenerates the Python message classes in pa10drake/lcmtypes/ from the
# .lcm files beside this script (or into the directory given as $1).
# lcm-gen comes from the `lcm` package: $LCM_GEN, else lcm-gen on PATH,
# else the one in the repository's .venv.
set -eu
here=$(cd "$(dirname "$0")" && pwd)
root=$(dirname "$here")
out=${1:-$root/pa10drake/lcmtypes}
lcm_gen=${LCM_GEN:-$(command -v lcm-gen || echo "$root/.venv/bin/lcm-gen")}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$lcm_gen" --python --python-no-init --ppath "$tmp" "$here"/*.lcm
# The .lcm package is pa10; the modules live flat in pa10drake/lcmtypes,
# whose hand-written __init__.py exports them.
mkdir -p "$out"
cp "$tmp"/pa10/*.py "$out"/
