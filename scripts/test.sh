#!/usr/bin/env bash
# The project's test command (README, .ci/run): setup (venv + colcon build), then pytest over pytest.ini testpaths.
#   bash scripts/test.sh                 # all tests
#   bash scripts/test.sh -k ik_node -x   # extra arguments go to pytest (both phases)
#   bash scripts/test.sh tests/test_x.py # a path: just that selection, serially
# Exits non-zero on any failure; "no tests collected" (pytest exit 5) is a failure too.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"

bash "$ROOT/scripts/setup.sh"
# shellcheck source=scripts/env.sh
source "$ROOT/scripts/env.sh"

# Two phases: the library tests (src/*/test: in-process, no wall-clock asserts, ROS domains reserved per test) on
# two xdist workers, then the multi-process tests (tests/: ROS processes, CAN, namespaces) one at a time - they
# measure nothing, but a second CPU-bound worker beside them would make their sessions miss SYNCs. Arguments that
# name a test path run that selection in one serial pytest instead.
phase() {  # phase NAME ARGS...: runs pytest, keeps its exit code in PHASE_RC
    local name=$1; shift
    echo "[test] $name: $HEXAGLIDE_PY -m pytest -ra --durations=15 $*"
    set +e
    "$HEXAGLIDE_PY" -m pytest -ra --durations=15 "$@"
    PHASE_RC=$?
    set -e
}
explicit=0
for a in "$@"; do
    [[ $a != -* && -e ${a%%::*} ]] && explicit=1
done
t0=$SECONDS
if [[ $explicit -eq 1 ]]; then
    phase "selection" "$@"
    rc=$PHASE_RC
else
    phase "library tests" -n 2 src/hexaglide_kinematics/test src/hexaglide_drivers/test src/hexaglide_hil/test "$@"
    rc_lib=$PHASE_RC
    phase "multi-process tests" tests "$@"
    rc_mp=$PHASE_RC
    if [[ $rc_lib -eq 5 && $rc_mp -eq 5 ]]; then rc=5
    elif [[ $rc_lib -ne 0 && $rc_lib -ne 5 ]]; then rc=$rc_lib
    elif [[ $rc_mp -ne 0 && $rc_mp -ne 5 ]]; then rc=$rc_mp
    else rc=0
    fi
fi
echo "[test] the suite took $((SECONDS - t0)) s (target: under 600 s on a quiet machine)"
if [[ $rc -eq 5 ]]; then
    echo "[test] FAILED: pytest collected no tests (exit 5)" >&2
elif [[ $rc -ne 0 ]]; then
    echo "[test] FAILED: pytest exit code $rc" >&2
else
    echo "[test] all tests passed"
fi
exit $rc
