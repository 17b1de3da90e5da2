#!/usr/bin/env bash
# One locomotion dataset end to end on a CPU budget: the dataset, Diffuser, its value function J,
# RGG's labels and gap predictor, then Diffuser / RGG / RGG+ evaluated on seeds 0-14.
# usage: scripts/locomotion_pipeline.sh ENV STAGE...   stages: data diffuser value gap eval
#   e.g. scripts/locomotion_pipeline.sh walker2d-medium-replay data diffuser value gap eval
# env: DIFFUSER_MIN (35) value STEPS_VALUE (15000), PLANS (10000), GAP_STEPS (20000), METHODS
# Every stage resumes or skips what is done: rerun the same line after an interruption.
set -eu
cd "$(dirname "$0")/.."
ENV=$1; shift
R=".venv/bin/rgg"
B="runs/bundles/$ENV"                     # the bundles; copy them to rgg_ros/models/ to ship them
DIFFUSER_MIN=${DIFFUSER_MIN:-35}; STEPS_VALUE=${STEPS_VALUE:-15000}
PLANS=${PLANS:-10000}; GAP_STEPS=${GAP_STEPS:-20000}; METHODS=${METHODS:-"diffuser rgg rgg+"}
mkdir -p runs/bundles "results/locomotion"
for stage in "$@"; do
  case $stage in
    data) [ -f "data/$ENV.npz" ] || $R data "$ENV" --out data --no-progress ;;
    diffuser)
      resume=""; [ -f "runs/$ENV/checkpoint.safetensors" ] && resume="--resume"
      $R train diffuser --env "$ENV" --dim 16 --steps 200000 --threads 1 --run-dir "runs/$ENV" \
        --checkpoint-every 1000 --time-budget-min "$DIFFUSER_MIN" $resume --no-progress
      $R train export --run-dir "runs/$ENV" --out "$B" ;;
    value)
      resume=""; [ -f "runs/$ENV-value/checkpoint.safetensors" ] && resume="--resume"
      $R train value --bundle "$B" --steps "$STEPS_VALUE" --threads 1 --checkpoint-every 1000 \
        --run-dir "runs/$ENV-value" $resume --no-progress ;;
    gap) scripts/rgg_pipeline.sh "$B" "$PLANS" "$GAP_STEPS" ;;
    eval)
      for m in $METHODS; do
        $R eval --env "$ENV" --bundle "$B" --planner "$m" --no-progress --out "results/locomotion/$ENV-$m.json"
      done ;;
    *) echo "unknown stage $stage (data diffuser value gap eval)" >&2; exit 2 ;;
  esac
done
