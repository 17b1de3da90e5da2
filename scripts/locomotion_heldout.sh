#!/usr/bin/env bash
# The nine-dataset table on the held-out episode seeds 100-114 (15 episodes), each method at its
# default configuration with the shipped bundles: results/locomotion/<env>-<method>-seeds100-114.json,
# read by `python scripts/locomotion_table.py --seed 100`.
# usage: scripts/locomotion_heldout.sh [ENV ...]      env: METHODS ("diffuser rgg rgg+")
# A result that exists is kept (delete it to run again), so the same line resumes a queue. The
# dynamics check is scaled on the dataset, so a missing data/<env>.npz is made first (`rgg data`,
# about 5 min per 1M rows; walker2d-medium-replay needs the SAC replay buffer, docs/locomotion.md).
set -eu
cd "$(dirname "$0")/.."
R=".venv/bin/rgg"
METHODS=${METHODS:-"diffuser rgg rgg+"}
envs=("$@")
[ ${#envs[@]} -gt 0 ] || envs=(hopper-medium hopper-medium-replay hopper-medium-expert walker2d-medium
  walker2d-medium-replay walker2d-medium-expert halfcheetah-medium halfcheetah-medium-replay
  halfcheetah-medium-expert)
for env in "${envs[@]}"; do
  [ -f "data/$env.npz" ] || $R data "$env" --out data --no-progress
  for m in $METHODS; do
  out="results/locomotion/$env-$m-seeds100-114.json"
  [ -f "$out" ] && { echo "$out exists: kept"; continue; }
  OMP_NUM_THREADS=1 $R eval --env "$env" --bundle "rgg_ros/models/$env" --planner "$m" --episodes 15 \
    --seed 100 --threads 1 --no-progress --out "$out"
done; done
