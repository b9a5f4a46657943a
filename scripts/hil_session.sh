#!/usr/bin/env bash
# The project's main command (README): a simulated HIL session with the embedded defaults.
#   bash scripts/hil_session.sh [args passed to hil_session ...]
# Runs scripts/setup.sh, sources ros2_ws/install/setup.bash, then the installed hil_session executable
# (ros2_ws/install/hexaglide_hil/lib/hexaglide_hil/hil_session).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"

bash "$ROOT/scripts/setup.sh"
# shellcheck source=scripts/env.sh
source "$ROOT/scripts/env.sh"
# Keep DDS on this machine unless the user says otherwise.
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"

EXE="$ROOT/ros2_ws/install/hexaglide_hil/lib/hexaglide_hil/hil_session"
if [[ ! -x "$EXE" ]]; then
    echo "[hil_session] ERROR: $EXE is not installed (scripts/setup.sh builds it; see its output above)" >&2
    exit 1
fi
echo "[hil_session] running $EXE $*"
exec "$EXE" "$@"
