#!/usr/bin/env bash
# Reference checks of the `lut` CLI against OpenColorIO and colour-science.
#   tests/reference/run.sh [extra unittest args]
# LUT_BIN: the lut binary (default target/release/lut, relative to the repo root).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
"$here/setup.sh"
cd "$root"
bin="${LUT_BIN:-target/release/lut}"
case "$bin" in /*) ;; *) bin="$root/$bin" ;; esac
if [[ ! -x "$bin" ]]; then
    echo "run.sh: lut binary not found at $bin (build it: cargo build --release -p lut-tools)" >&2
    exit 1
fi
export LUT_BIN="$bin"
export PYTHONDONTWRITEBYTECODE=1
exec "$here/.venv/bin/python" -m unittest discover -s tests/reference -p 'test_*.py' -v "$@"
