#!/usr/bin/env bash
# Set up the hydraulic rig twin: a Python 3.12 venv with ROS 2 Jazzy (PyPI wheels), the
# project's packages, and the colcon workspace ros_ws/. Idempotent: a second run with
# nothing changed only checks and returns.
#
#   bringup_scripts/setup.sh            set up (or check) everything
#   bringup_scripts/setup.sh --force    reinstall even if nothing changed
#   PYTHON312=/path/to/python3.12 bringup_scripts/setup.sh   use that interpreter
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$root/.venv"
force=0
[ "${1:-}" = "--force" ] && force=1

find_python312() {
  local c
  for c in "${PYTHON312:-}" "$(command -v python3.12 2>/dev/null || true)" \
           /root/.pyenv/versions/3.12.*/bin/python3.12 "$HOME"/.pyenv/versions/3.12.*/bin/python3.12 \
           /usr/local/bin/python3.12 /usr/bin/python3.12; do
    [ -n "$c" ] && [ -x "$c" ] || continue
    if "$c" -c 'import sys, venv; sys.exit(sys.version_info[:2] != (3, 12))' 2>/dev/null; then
      echo "$c"; return 0
    fi
  done
  return 1
}

stamp_of() {
  cat "$root/bringup_scripts/requirements.txt" "$root/hydraulic_sim_pkg/setup.py" \
      "$root/hydraulic_msgs_py/setup.py" "$root/hydraulic_sim_pkg/package.xml" \
      "$root/hydraulic_msgs_py/package.xml" "$root/bringup_scripts/setup.sh" | sha256sum | cut -d' ' -f1
}

stamp="$(stamp_of)"
if [ $force = 0 ] && [ -f "$venv/.setup-stamp" ] && [ "$(cat "$venv/.setup-stamp")" = "$stamp" ] \
   && [ -x "$venv/bin/python" ] && [ -f "$root/ros_ws/install/setup.bash" ]; then
  echo "setup: up to date ($venv)"
  exit 0
fi

py="$(find_python312)" || {
  cat >&2 <<MSG
setup: no Python 3.12 found.
  The ROS 2 Jazzy wheels (ros-jazzy-rclpy, ros-jazzy-common-interfaces) load only on CPython 3.12.
  Install one (for example 'pyenv install 3.12' or your distribution's python3.12 with venv),
  or point to it:  PYTHON312=/path/to/python3.12 bringup_scripts/setup.sh
MSG
  exit 3
}
echo "setup: using $py ($("$py" --version))"

if [ ! -x "$venv/bin/python" ] || ! "$venv/bin/python" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 12))'; then
  rm -rf "$venv"
  "$py" -m venv "$venv"
fi
pip=("$venv/bin/python" -m pip --disable-pip-version-check -q)
echo "setup: installing requirements (about a minute the first time) ..."
"${pip[@]}" install --upgrade pip 2>&1 | grep -v "is ignored: it is neither" || true
"${pip[@]}" install -r "$root/bringup_scripts/requirements.txt" 2>&1 | grep -v "is ignored: it is neither" || true
"$venv/bin/python" -c 'import rclpy, sensor_msgs.msg, rosbags, numpy, scipy, yaml' \
  || { echo "setup: the installed packages do not import; see the pip output above" >&2; exit 4; }

echo "setup: installing the project's packages (editable) ..."
"${pip[@]}" install --no-build-isolation --config-settings editable_mode=compat \
  -e "$root/hydraulic_msgs_py" -e "$root/hydraulic_sim_pkg" 2>&1 \
  | grep -v "is ignored: it is neither" || true

echo "setup: building the colcon workspace ros_ws/ ..."
(
  cd "$root/ros_ws"
  export PATH="$venv/bin:$PATH"
  rm -rf build install log
  colcon build --symlink-install --event-handlers console_direct- >"$root/ros_ws/colcon-build.log" 2>&1 \
    || { echo "setup: colcon build failed; see ros_ws/colcon-build.log" >&2; tail -20 "$root/ros_ws/colcon-build.log" >&2; exit 5; }
)
# the graph nodes' block stepper (sim.node_loop), compiled once into numba's disk cache:
# cold, every node started by hand compiles it at once (a minute each; session 15)
echo "setup: compiling the graph nodes' block stepper (numba, about a minute, cached) ..."
secs=$("$venv/bin/python" -c 'from hydraulic_sim_pkg.sim.node_loop import warm; print(f"{warm():.0f}")') \
  && echo "setup: block stepper ready (${secs} s)" \
  || echo "setup: warning: the block stepper did not compile here; each node compiles it at its first start" >&2
echo "$stamp" >"$venv/.setup-stamp"

cat <<MSG
setup: done.
  Next:
    bringup_scripts/demo.sh          # the main job: simulate, compare, diagnose, report
    bringup_scripts/test.sh          # the test suite
  To use the ROS 2 side in a shell:
    source .venv/bin/activate && source ros_ws/install/setup.bash
MSG
