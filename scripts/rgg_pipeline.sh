#!/usr/bin/env bash
# Gap predictor for a Diffuser bundle, end to end: label plans, train G, write <bundle>-gap.
# usage: scripts/rgg_pipeline.sh BUNDLE_DIR PLANS GAP_STEPS   (resumable: rerun the same line)
set -eu
cd "$(dirname "$0")/.."
B=$1; PLANS=$2; STEPS=$3
NAME=$(basename "$B")
R=".venv/bin/rgg"
$R label --bundle "$B" --plans "$PLANS" --out "runs/labels/$NAME" --no-progress
$R train gap-predictor --bundle "$B" --labels "runs/labels/$NAME" --steps "$STEPS" --threads 1 \
  --run-dir "runs/$NAME-gap" --bundle-out "${B%/}-gap" --resume --no-progress
