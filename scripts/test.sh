#!/usr/bin/env bash
# Run every hrc test: set up (scripts/setup.sh), then pytest over the package unit tests
# (src/*/test) and the cross-package integration tests (test/). Extra arguments go to pytest,
# e.g. scripts/test.sh -k belief -x. Exits non-zero on any failure.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
case "${1:-}" in -h|--help) sed -n '2,4p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;; esac

t0=$(date +%s)
"$ROOT/scripts/setup.sh"
t_setup=$(( $(date +%s) - t0 ))

set +u
# shellcheck disable=SC1091
source "$ROOT/install/setup.bash"
set -u
# Isolation: tests choose their own ROS_DOMAIN_ID per graph; discovery stays on this host.
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export HRC_CACHE_DIR="${HRC_CACHE_DIR:-$ROOT/.cache/hrc}"
export PYTHONDONTWRITEBYTECODE=1
PY="${HRC_VENV:-$ROOT/.venv}/bin/python"

echo "[test] running pytest (setup took ${t_setup} s)"
status=0
"$PY" -m pytest -q --durations=10 "$@" || status=$?
echo "[test] finished in $(( $(date +%s) - t0 )) s with status $status"
exit "$status"
