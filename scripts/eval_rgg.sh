#!/usr/bin/env bash
# The method comparison: Diffuser / RGG / RGG+ / DG on the same episode seeds, single task and
# Multi2D; every result JSON carries both the paper-protocol and the strict-walls score.
# usage: scripts/eval_rgg.sh BUNDLE NAME [METHODS]     env: EPISODES (200), SEED (3000), ALPHA, LAMBDA, TASKS
set -eu
cd "$(dirname "$0")/.."
B=$1; NAME=$2; METHODS=${3:-"diffuser rgg rgg+"}
EPISODES=${EPISODES:-200}; SEED=${SEED:-3000}; ALPHA=${ALPHA:-2.0}; LAMBDA=${LAMBDA:-3.0}
ENV=$(python3 -c "import json,sys; print(json.load(open('$B/config.json'))['model']['env'])")
R=".venv/bin/rgg"
mkdir -p results/rgg
for task in ${TASKS:-single multi2d}; do
  flag=""; [ "$task" = multi2d ] && flag="--multi-task"
  for m in $METHODS; do
    lam=""; [ "$m" = "rgg+" ] && lam="--lambda $LAMBDA"
    $R eval --env "$ENV" $flag --planner "$m" --bundle "$B" --sampler ddim --n-steps 8 --alpha "$ALPHA" $lam \
      --episodes "$EPISODES" --seed "$SEED" --no-progress --out "results/rgg/$NAME-$task-$m.json"
  done
done
