#!/usr/bin/env bash
# The Diffuser table: every shipped Diffuser bundle, single task and Multi2D, full (DDPM) and fast
# (DDIM, 8 steps) samplers, plus the expert's own plan under the same protocol; 200 episodes each.
set -eu
cd "$(dirname "$0")/.."
R=".venv/bin/rgg"
EPISODES=${EPISODES:-200}
for env in ${ENVS:-maze2d-umaze maze2d-medium maze2d-large}; do
  [ -f "rgg_ros/models/$env/config.json" ] || { echo "skip $env: no shipped bundle"; continue; }
  for task in single multi2d; do
    flag=""; [ "$task" = multi2d ] && flag="--multi-task"
    $R eval --env "$env" $flag --planner diffuser --episodes "$EPISODES" --seed 1000 --no-progress \
      --out "results/diffuser/$env-$task-ddpm.json"
    $R eval --env "$env" $flag --planner diffuser --sampler ddim --n-steps 8 --episodes "$EPISODES" --seed 1000 \
      --no-progress --out "results/diffuser/$env-$task-ddim8.json"
    $R eval --env "$env" $flag --planner expert --episodes "$EPISODES" --seed 1000 --no-progress \
      --out "results/diffuser/$env-$task-expert.json"
  done
done
