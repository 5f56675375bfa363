#!/usr/bin/env bash
# Creates tests/reference/.venv with the pinned reference libraries (OpenColorIO, colour-science,
# colour-hdri, OpenEXR). Idempotent: the venv is rebuilt only when it is missing or when
# requirements.txt (or the python3 it was made with) changed; quiet on success.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
venv="$here/.venv"
req="$here/requirements.txt"
stamp="$venv/.requirements.sha256"
python="${PYTHON:-python3}"

want="$( (sha256sum "$req" | cut -d' ' -f1; "$python" -c 'import sys; print(sys.version)') | sha256sum | cut -d' ' -f1)"
if [[ -x "$venv/bin/python" && -f "$stamp" && "$(cat "$stamp")" == "$want" ]]; then
    exit 0
fi

log="$(mktemp)"
trap 'rm -f "$log"' EXIT
if ! {
    rm -rf "$venv" &&
    "$python" -m venv "$venv" &&
    "$venv/bin/python" -m pip install --quiet --disable-pip-version-check --no-input -r "$req"
} >"$log" 2>&1; then
    cat "$log" >&2
    echo "setup.sh: failed to build $venv" >&2
    rm -rf "$venv"
    exit 1
fi
echo "$want" >"$stamp"
