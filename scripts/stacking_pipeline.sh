#!/usr/bin/env bash
# Block stacking end to end on a CPU budget: scripted demonstrations, Diffuser, RGG's labels and
# gap predictor, then Diffuser / RGG / RGG+ evaluated (100 episodes, seeds 0-99).
# usage: scripts/stacking_pipeline.sh STAGE...   stages: data diffuser gap eval
# env: DEMOS (2000), DIFFUSER_MIN (40), PLANS (10000), GAP_STEPS (20000), METHODS, ENVS,
#      SEED (0: episodes SEED..SEED+99; SEED=1000 is the held-out set, written to <env>-<m>-seed1000.json)
# Every stage resumes or skips what is done: rerun the same line after an interruption.
set -eu
cd "$(dirname "$0")/.."
R=".venv/bin/rgg"
ENV=kuka-stacking
B=${B:-"runs/bundles/$ENV"}                # the bundles; copy them to rgg_ros/models/ to ship them
DEMOS=${DEMOS:-2000}; DIFFUSER_MIN=${DIFFUSER_MIN:-40}
PLANS=${PLANS:-10000}; GAP_STEPS=${GAP_STEPS:-20000}; METHODS=${METHODS:-"diffuser rgg rgg+"}
ENVS=${ENVS:-"kuka-stacking kuka-stacking-conditional"}
SEED=${SEED:-0}; suffix=""; [ "$SEED" = 0 ] || suffix="-seed$SEED"
mkdir -p runs/bundles results/stacking
for stage in "$@"; do
  case $stage in
    data) $R data kuka-stacking --demos "$DEMOS" --out data --no-progress ;;
    diffuser)
      resume=""; [ -f "runs/$ENV/checkpoint.safetensors" ] && resume="--resume"
      $R train diffuser --env "$ENV" --steps 200000 --threads 1 --run-dir "runs/$ENV" \
        --checkpoint-every 1000 --time-budget-min "$DIFFUSER_MIN" $resume --no-progress
      $R train export --run-dir "runs/$ENV" --out "$B" ;;
    gap) scripts/rgg_pipeline.sh "$B" "$PLANS" "$GAP_STEPS" ;;
    eval)
      for env in $ENVS; do for m in $METHODS; do
        out="results/stacking/$env-$m$suffix.json"
        [ -f "$out" ] && { echo "$out exists: kept"; continue; }
        $R eval --env "$env" --bundle "$B" --planner "$m" --seed "$SEED" --episodes 100 --threads 1 \
          --no-progress --out "$out"
      done; done ;;
    *) echo "unknown stage $stage (data diffuser gap eval)" >&2; exit 2 ;;
  esac
done
