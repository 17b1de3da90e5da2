#!/usr/bin/env bash
# One planner setting at one point of the premise curve, 15 episodes:
#
#   scripts/premise_setting.sh tune|report ENV BUNDLE POINT LABEL PLANNER [rgg eval flags ...]
#     tune    seeds 0-14 (choosing settings): results/locomotion/premise/ENV/POINT/tune/LABEL.json
#     report  seeds 100-114 (held out, never used to choose): .../POINT/LABEL.json
#
# e.g. scripts/premise_setting.sh tune hopper-medium B 156k rgg-beta0.1 rgg --beta 0.1
# A result that exists is kept (delete it to run again).
set -euo pipefail
cd "$(dirname "$0")/.."
mode=$1 env=$2 bundle=$3 point=$4 label=$5 planner=$6; shift 6
dir=results/locomotion/premise/$env/$point
case $mode in
  tune) seed=0 out=$dir/tune/$label.json ;;
  report) seed=100 out=$dir/$label.json ;;
  *) echo "mode must be tune or report, got $mode" >&2; exit 2 ;;
esac
mkdir -p "$(dirname "$out")"
[ -f "$out" ] && { echo "$out exists: kept"; exit 0; }
.venv/bin/rgg eval --env "$env" --bundle "$bundle" --planner "$planner" --episodes 15 --seed "$seed" \
  --out "$out" --threads 1 --no-progress "$@"
