#!/usr/bin/env bash
# The main job, on the shipped example: simulate the seed 000 reference rig as the thesis
# modelled it and with the telescopic coupling it left out, compare them, and write plots
# and a summary under out/demo/. Then the same model as the ROS 2 node graph: run it on the
# example's config, record it, and compare the bag with the shipped HYDAC file
# (hydrig compare --model BAG), beside the re-simulated model, in one report
# (out/demo/recorded/report.html). Sets everything up on first use.
#   bringup_scripts/demo.sh [OUT_DIR]          HYDRIG_DEMO_GRAPH=0 leaves the graph step out
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/bringup_scripts/setup.sh"
# shellcheck disable=SC1091
source "$root/bringup_scripts/env.sh"
out="${1:-$root/out/demo}"
mkdir -p "$out"
cd "$root"
if python -c "import hydraulic_sim_pkg.analysis.cli" 2>/dev/null && \
   [ -f "$root/bags/thesis_hidden_coupling.csv" ]; then
  python -m hydraulic_sim_pkg.analysis.demo --out "$out"
  [ "${HYDRIG_DEMO_GRAPH:-1}" = 0 ] && exit 0
  cfg=hydraulic_sim_pkg/config/thesis_rig.yaml
  example=(--measured bags/thesis_hidden_coupling.csv --map bags/thesis_hidden_coupling_map.yaml)
  echo
  echo "5. the same model as the ROS 2 node graph (one process per component), recorded"
  rm -rf "$out/graph_run" "$out/recorded"
  python -m hydraulic_sim_pkg.nodes.launcher "$cfg" --record "$out/graph_run" \
    --log-dir "$out/graph_logs" 2>"$out/graph_logs.txt" || {
      echo "   the graph failed; its logs: $out/graph_logs" >&2; tail -n 5 "$out/graph_logs.txt" >&2
      exit 1; }
  echo "   bag: $out/graph_run"
  echo "6. the recorded run against the shipped HYDAC file (and the re-simulated model beside it)"
  hydrig compare --model "$out/graph_run" "${example[@]}" --config "$cfg" \
    --out "$out/recorded" | sed 's/^/   /'
  hydrig report "$out/recorded" | sed 's/^/   /'
  exit 0
fi
cfg=hydraulic_sim_pkg/config/thesis_rig.yaml
echo "demo: the thesis' model of the rig (no telescopic coupling)"
hydrig simulate "$cfg" --plot "$out/thesis_model.png" --json >"$out/thesis_model.json"
echo "demo: the same rig with the telescopic coupling switched on"
hydrig simulate "$cfg" --set telescopic_coupling.enabled=true --duration 16 \
  --plot "$out/with_coupling.png" --json >"$out/with_coupling.json"
python - "$out" <<'PY'
import json, sys
out = sys.argv[1]
a = json.load(open(f"{out}/thesis_model.json"))
b = json.load(open(f"{out}/with_coupling.json"))
print(f"{'':28s}{'thesis model':>14s}{'with coupling':>15s}{'measured':>10s}")
print(f"{'extension time [s]':28s}{a['extension_time_s']:14.2f}{b['extension_time_s']:15.2f}{13.0:10.1f}")
pa, pb = a["chamber_pressure_bar"], b["chamber_pressure_bar"]
print(f"{'port A max while moving [bar]':28s}{a['sensor_bar']['max']:14.1f}{b['sensor_bar']['max']:15.1f}")
print(f"plots: {out}/thesis_model.png, {out}/with_coupling.png")
PY
