#!/usr/bin/env bash
# The installed product, from outside the checkout: build the wheel, install it (not editable) into
# a fresh venv, and from an empty temporary folder
#   1. simulate a packaged scenario (by name),
#   2. replay it with the embedded default config,
#   3. replay it with a user config that sets only can.channel: byte-identical estimates,
#   4. run the service for a few seconds (virtual bus), and watch for a few seconds,
#   5. the demo, short (DEMO=0 skips it),
#   6. config check on the user file.
# Environment: PYTHON (default python3), KEEP=1 keeps the temporary folder.
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
export PIP_DISABLE_PIP_VERSION_CHECK=1
PYTHON=${PYTHON:-python3}
start=$(date +%s)
tmp=$(mktemp -d /tmp/adhesion-wheel.XXXXXX)
[ "${KEEP:-0}" = 1 ] || trap 'rm -rf "$tmp"' EXIT
# (pip's "WARNING: Location ... is ignored" lines are this machine's index settings, filtered out)
step() { echo "wheel-check: $* ($(( $(date +%s) - start )) s)"; }

step "building the wheel"
"$PYTHON" -m pip wheel -q --no-deps "$repo" -w "$tmp/dist" 2> >(grep -v "^WARNING: Location" >&2)
wheel=$(ls "$tmp"/dist/adhesion_edge-*.whl)
n_data=$("$PYTHON" -m zipfile -l "$wheel" | grep -c "edge/_data/")
step "$(basename "$wheel"): $n_data embedded data files"
[ "$n_data" -gt 100 ]

step "installing it into a fresh venv"
"$PYTHON" -m venv "$tmp/venv"
"$tmp/venv/bin/pip" install -q "$wheel" 2> >(grep -v "^WARNING: Location" >&2)
ae="$tmp/venv/bin/adhesion-edge"

mkdir "$tmp/work" && cd "$tmp/work"
# the installed package, not the checkout, is what runs
"$tmp/venv/bin/python" - "$repo" <<'PY'
import sys, edge, edge.paths as p
assert not edge.__file__.startswith(sys.argv[1]), edge.__file__
assert p.DEFAULT_CONFIG.is_file() and "site-packages" in str(p.DEFAULT_CONFIG), p.DEFAULT_CONFIG
print("wheel-check: edge from", edge.__file__)
PY

# the compiled kernels were built into the wheel and are the ones that run (ADHESION_EDGE_KERNELS=compiled
# in CI makes every stage refuse to fall back)
version=$("$ae" --version)
step "$version"
case "$version" in *"(compiled kernels: loaded)") ;; *) echo "wheel-check: the compiled kernels do not run"; exit 1 ;; esac
# (grep without -q: it reads the whole listing, so the writer never meets a closed pipe)
"$PYTHON" -m zipfile -l "$wheel" | grep "edge/kernels/_compiled" >/dev/null

step "simulate (packaged scenario irregular-dry, 8 s)"
"$ae" --log-level WARNING simulate --scenario irregular-dry --set duration=8 --out run.log --truth truth.csv
step "replay with the embedded default"
"$ae" --log-level WARNING replay run.log --out default.csv
printf 'can:\n  channel: can0\n' > user.yaml
step "replay with a user config that sets only can.channel"
"$ae" --log-level WARNING replay run.log --config user.yaml --out user.csv
[ "$(wc -l < default.csv)" -gt 100 ]
cmp default.csv user.csv
step "estimates byte-identical: $(( $(wc -l < default.csv) - 1 )) rows, sha256 $(sha256sum < default.csv | cut -c1-16)"
"$ae" config check user.yaml

port=$("$tmp/venv/bin/python" -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
step "run (virtual bus, Zenoh on tcp/127.0.0.1:$port, 3 s)"
"$ae" --log-level WARNING run --allow-virtual --duration 3 --store run.sqlite --zenoh "listen/endpoints=[\"tcp/127.0.0.1:$port\"]"
step "watch (3 s; the vehicle has gone)"
"$ae" --log-level WARNING watch --duration 3 --refresh 0 --db watch.sqlite --connect "tcp/127.0.0.1:$port" >/dev/null
if [ "${DEMO:-1}" = 1 ]; then
  step "demo (20 s scenario at 10x)"
  "$ae" --log-level WARNING demo --duration 20 --speedup 10 --out demo-out > demo.txt
  tail -3 demo.txt
fi
step "passed"
