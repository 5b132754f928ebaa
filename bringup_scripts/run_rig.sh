#!/usr/bin/env bash
# Start the rig's ROS 2 node graph (a process per node or per group of hose-coupled components,
# --layout); Ctrl-C or SIGTERM stops it
# cleanly (no orphan processes, the bag closed and readable).
#   bringup_scripts/run_rig.sh CONFIG [--record BAG] [--realtime] [--duration S] [--monitor]
#                              [--namespace NS] [--absent sensor] [--set KEY=VALUE] ...
#   bringup_scripts/run_rig.sh --help
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/bringup_scripts/setup.sh" >&2
# shellcheck disable=SC1091
source "$root/bringup_scripts/env.sh"
exec python -m hydraulic_sim_pkg.nodes.launcher "$@"
