#!/usr/bin/env bash
# The declared lower bounds, tested: a fresh venv on the lowest supported Python (requires-python)
# with every dependency pinned to its lowest declared version (`==` of each `>=` in pyproject.toml),
# then a fast subset of the tests that touches each dependency (python-can, cantools, numpy, scipy,
# PyYAML, eclipse-zenoh, matplotlib, tqdm), and the compiled kernels against that numpy's reference.
# Usage: .ci/lowest-versions.sh [pytest args...]
# Environment: PYTHON (default: python3.10 when present, else python3), VENV (default: a temp dir,
# removed at the end), KEEP_VENV=1 keeps it.
set -euo pipefail
cd "$(dirname "$0")/.."
export PIP_DISABLE_PIP_VERSION_CHECK=1
start=$(date +%s)

# the first interpreter that runs: python3.10 (also a pyenv install of it), else python3
pick() { for c in "$@"; do "$c" -c 'import sys' >/dev/null 2>&1 && { echo "$c"; return; }; done; }
# shellcheck disable=SC2046
PYTHON=${PYTHON:-$(pick python3.10 $(ls -d "$HOME"/.pyenv/versions/3.10*/bin/python3.10 2>/dev/null) python3)}
VENV=${VENV:-$(mktemp -d /tmp/adhesion-lowest.XXXXXX)}
[ "${KEEP_VENV:-0}" = 1 ] || trap 'rm -rf "$VENV"' EXIT

# `name>=X,<Y` -> `name==X` for the runtime and the dev dependencies
pins=$("$PYTHON" - <<'PY'
import re
text = open("pyproject.toml", encoding="utf-8").read()
deps = []
for block in re.findall(r'^(?:dependencies|dev)\s*=\s*\[(.*?)\]', text, flags=re.S | re.M):
    deps += re.findall(r'"([^"]+)"', block)
pins = []
for d in deps:
    m = re.match(r"^\s*([A-Za-z0-9_.\-\[\]]+)\s*(.*)$", d)
    name, spec = m.group(1), m.group(2)
    low = re.search(r">=\s*([0-9][^,;\s]*)", spec)
    pins.append(f"{name}=={low.group(1)}" if low else name)
print(" ".join(pins))
PY
)
echo "lowest-versions: $("$PYTHON" --version) in $VENV"
echo "lowest-versions: pins: $pins"
"$PYTHON" -m venv "$VENV"
# shellcheck disable=SC2086
"$VENV/bin/pip" install -q $pins
"$VENV/bin/pip" install -q --no-deps -e .
"$VENV/bin/pip" list 2>/dev/null | grep -iE '^(python-can|cantools|numpy|scipy|pyyaml|eclipse-zenoh|matplotlib|tqdm|pyserial|pytest) ' || true

# one or two modules per dependency; each finishes in seconds. One pytest per folder: the test
# modules import their folder's conftest by name, which only works one folder at a time.
groups=(
  "tests/test_config.py tests/test_cli.py tests/test_integrity.py tests/test_recorder.py"
  "tests/pipeline/test_pipeline_formats.py tests/pipeline/test_pipeline_bus.py tests/pipeline/test_pipeline_bosch.py"
  "tests/estimator/test_model_kalman.py"
  "tests/sim/test_frames.py tests/sim/test_gnss.py"
  "tests/wayside/test_wayside_zenoh.py"
  "tests/verify/test_verify_report.py"
  "tests/kernels"
)
# left out: a test that sends SIGTERM after a fixed sleep and fails on a loaded machine whatever the
# versions (-15 == 130); nothing in it depends on a dependency's version
skip=(--deselect tests/pipeline/test_pipeline_bus.py::test_replay_command_stops_cleanly_on_sigterm)
failed=0
for g in "${groups[@]}"; do
  # shellcheck disable=SC2086
  "$VENV/bin/python" -m pytest -q -m "not vcan" -p no:cacheprovider "${skip[@]}" $g "$@" || failed=$((failed + 1))
done
if [ "$failed" -gt 0 ]; then
  echo "lowest-versions: FAILED ($failed of ${#groups[@]} test groups) in $(( $(date +%s) - start )) s"
  exit 1
fi
echo "lowest-versions: passed in $(( $(date +%s) - start )) s"
