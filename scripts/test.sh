#!/usr/bin/env bash
# The project's test command (README, .ci/run): setup (venv + colcon build), then pytest over pytest.ini testpaths.
#   bash scripts/test.sh                 # all tests
#   bash scripts/test.sh -k ik_node -x   # extra arguments go to pytest
# Exits non-zero on any failure; "no tests collected" (pytest exit 5) is a failure too.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"

bash "$ROOT/scripts/setup.sh"
# shellcheck source=scripts/env.sh
source "$ROOT/scripts/env.sh"

echo "[test] $HEXAGLIDE_PY -m pytest -ra --durations=15 $*"
set +e
t0=$SECONDS
"$HEXAGLIDE_PY" -m pytest -ra --durations=15 "$@"
rc=$?
set -e
echo "[test] the suite took $((SECONDS - t0)) s (target: under 600 s on a quiet machine)"
if [[ $rc -eq 5 ]]; then
    echo "[test] FAILED: pytest collected no tests (exit 5)" >&2
elif [[ $rc -ne 0 ]]; then
    echo "[test] FAILED: pytest exit code $rc" >&2
else
    echo "[test] all tests passed"
fi
exit $rc
