#!/usr/bin/env bash
# The project's main command (README): a simulated HIL session with the embedded defaults.
#   bash scripts/hil_session.sh [args passed to hil_session ...]
# Runs scripts/setup.sh, sources ros2_ws/install/setup.bash, then the installed hil_session executable
# (ros2_ws/install/hexaglide_hil/lib/hexaglide_hil/hil_session). Until the HIL bring-up module exists it falls back
# to the kinematics demo (python -m hexaglide_kinematics.demo).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"

bash "$ROOT/scripts/setup.sh"
# shellcheck source=scripts/env.sh
source "$ROOT/scripts/env.sh"
# Keep DDS on this machine unless the user says otherwise.
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"

has_module() { "$HEXAGLIDE_PY" -c "import importlib.util, sys; sys.exit(0 if importlib.util.find_spec('$1') else 1)" 2>/dev/null; }

EXE="$ROOT/ros2_ws/install/hexaglide_hil/lib/hexaglide_hil/hil_session"
if [[ -x "$EXE" ]] && has_module hexaglide_hil.bringup.hil_session; then
    echo "[hil_session] running $EXE $*"
    exec "$EXE" "$@"
elif has_module hexaglide_kinematics.demo; then
    echo "[hil_session] hexaglide_hil.bringup.hil_session not available yet: running the kinematics demo (python -m hexaglide_kinematics.demo $*)"
    exec "$HEXAGLIDE_PY" -m hexaglide_kinematics.demo "$@"
else
    echo "[hil_session] ERROR: neither hexaglide_hil.bringup.hil_session (hil_session) nor hexaglide_kinematics.demo is installed" >&2
    exit 1
fi
