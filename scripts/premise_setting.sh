#!/usr/bin/env bash
# One planner setting at one point of the premise curve:
#
#   scripts/premise_setting.sh tune|report|more ENV BUNDLE POINT LABEL PLANNER [rgg eval flags ...]
#     tune    seeds 0-14 (choosing settings): results/locomotion/premise/ENV/POINT/tune/LABEL.json
#     report  seeds 100-114 (held out, never used to choose): .../POINT/LABEL.json
#     more    seeds 115-144, 30 more held-out episodes: .../POINT/more/LABEL.json (pool with report's
#             by `scripts/paired_diff.py POINT/diffuser.json,POINT/more/diffuser.json ...`)
#
# e.g. scripts/premise_setting.sh tune hopper-medium B 156k rgg-beta0.1 rgg --beta 0.1
# A result that exists is kept (delete it to run again).
set -euo pipefail
cd "$(dirname "$0")/.."
mode=$1 env=$2 bundle=$3 point=$4 label=$5 planner=$6; shift 6
dir=results/locomotion/premise/$env/$point
case $mode in
  tune) seed=0 episodes=15 out=$dir/tune/$label.json ;;
  report) seed=100 episodes=15 out=$dir/$label.json ;;
  more) seed=115 episodes=30 out=$dir/more/$label.json ;;
  *) echo "mode must be tune, report or more, got $mode" >&2; exit 2 ;;
esac
mkdir -p "$(dirname "$out")"
[ -f "$out" ] && { echo "$out exists: kept"; exit 0; }
.venv/bin/rgg eval --env "$env" --bundle "$bundle" --planner "$planner" --episodes "$episodes" --seed "$seed" \
  --out "$out" --threads 1 --no-progress "$@"
