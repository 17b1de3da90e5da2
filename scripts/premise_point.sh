#!/usr/bin/env bash
# One point of the premise curve: the official gap labels of a Diffuser bundle's plans and its
# Diffuser / RGG / RGG+ scores on the held-out seeds 100-114, under results/locomotion/premise/.
#
#   scripts/premise_point.sh ENV BUNDLE POINT [STAGE ...]
#     ENV     the dataset, e.g. hopper-medium (data/ENV.npz)
#     BUNDLE  the Diffuser bundle (its value function beside it as BUNDLE-value)
#     POINT   the folder name, its training steps (39k, 78k, ...)
#     STAGE   labels | diffuser | gap | rgg | rgg+ (default: all, in that order)
#
# gap: labels GAP_PLANS (default 1500) plans and trains BUNDLE-gap on them (GAP_STEPS, default
# 10000); without it rgg / rgg+ use whatever BUNDLE-gap exists (the shipped one for a shipped
# model). Every stage skips what it finished before (label chunks resume; results are kept).
set -euo pipefail
cd "$(dirname "$0")/.."
env=$1 bundle=$2 point=$3; shift 3
stages=${*:-labels diffuser gap rgg rgg+}
rgg=.venv/bin/rgg
dir=results/locomotion/premise/$env/$point
data=data/$env.npz
mkdir -p "$dir"
for stage in $stages; do
  case $stage in
    labels)
      "$rgg" label --bundle "$bundle" --data "$data" --plans 500 --chunk-size 100 --batch-size 50 \
        --out "$dir/labels" --threads 1 --no-progress ;;
    gap)
      [ -d "$bundle-gap" ] && [ -f "$dir/gap-training.json" ] && continue
      case "$(realpath -m "$bundle")" in "$(realpath -m rgg_ros/models)"/*)
        echo "the gap stage writes $bundle-gap: run it on a copy of a shipped bundle, not on rgg_ros/models" >&2
        exit 2 ;;
      esac
      "$rgg" label --bundle "$bundle" --data "$data" --plans "${GAP_PLANS:-1500}" --chunk-size 100 --batch-size 50 \
        --seed 1 --out "runs/premise/$env-$point/gap-labels" --threads 1 --no-progress
      "$rgg" train gap-predictor --bundle "$bundle" --labels "runs/premise/$env-$point/gap-labels" \
        --steps "${GAP_STEPS:-10000}" --run-dir "runs/premise/$env-$point/gap" --bundle-out "$bundle-gap" \
        --threads 1 --no-progress
      cp "runs/premise/$env-$point/gap-labels/labels.json" "$dir/gap-labels.json"
      .venv/bin/python -c "import json,sys; c=json.load(open('$bundle-gap/config.json')); \
json.dump({'metrics': c.get('metrics'), 'training': {k: v for k, v in c.get('training', {}).items() \
if k != 'loss_curve'}}, open('$dir/gap-training.json', 'w'), indent=2)" ;;
    diffuser|rgg|rgg+)
      [ -f "$dir/$stage.json" ] && continue
      "$rgg" eval --env "$env" --bundle "$bundle" --planner "$stage" --episodes 15 --seed 100 \
        --out "$dir/$stage.json" --threads 1 --no-progress ;;
    *) echo "unknown stage $stage" >&2; exit 2 ;;
  esac
done
