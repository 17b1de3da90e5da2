#!/usr/bin/env bash
# Background training chain for the shipped bundles (resumable: rerun the same script).
set -u
cd "$(dirname "$0")/.."
R=.venv/bin/rgg
$R train diffuser --env maze2d-umaze  --steps 10000 --checkpoint-every 500 --run-dir runs/maze2d-umaze  --bundle-out rgg_ros/models/maze2d-umaze  --threads 1 --resume --no-progress > runs/maze2d-umaze.log 2>&1
$R train diffuser --env maze2d-large  --steps 16000 --checkpoint-every 500 --run-dir runs/maze2d-large  --bundle-out rgg_ros/models/maze2d-large  --threads 1 --resume --no-progress > runs/maze2d-large.log 2>&1
$R train diffuser --env maze2d-medium --steps 7000 --checkpoint-every 500 --run-dir runs/maze2d-medium --bundle-out rgg_ros/models/maze2d-medium --threads 1 --resume --no-progress > runs/maze2d-medium.log 2>&1
echo done > runs/train_shipped_bundles.done
