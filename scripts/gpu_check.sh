#!/usr/bin/env bash
# Train and plan on --device auto (a GPU where torch sees one), in a few minutes; what it prints
# goes to results/gpu-check/<device>.txt. Usage: [GPU_CHECK_STEPS=N] scripts/gpu_check.sh [device] (default
# auto; N training steps, default 2000).
set -euo pipefail
cd "$(dirname "$0")/.."
device=${1:-auto}
rgg=${RGG:-.venv/bin/rgg}
[ -x "$rgg" ] || rgg=rgg
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
name=$(.venv/bin/python -c "from rgg_ros.device import resolve_device; import torch; d = resolve_device('$device'); \
print(torch.cuda.get_device_name(d).replace(' ', '-') if d.type == 'cuda' else d.type)" 2>/dev/null || echo "$device")
mkdir -p results/gpu-check
out=results/gpu-check/$name.txt
{
  echo "# scripts/gpu_check.sh $device on $(hostname), $(date -u +%Y-%m-%dT%H:%MZ)"
  .venv/bin/python -c "import torch; print('torch', torch.__version__, 'cuda', torch.cuda.is_available())"
  set -x
  "$rgg" data maze2d-umaze --steps 100000 --seed 0 --out "$work/data" --no-progress
  "$rgg" train diffuser --env maze2d-umaze --data "$work/data/maze2d-umaze.npz" --steps "${GPU_CHECK_STEPS:-2000}" \
      --run-dir "$work/run" --device "$device" --no-progress
  "$rgg" train export --run-dir "$work/run" --out "$work/bundle"
  "$rgg" bench plan --env maze2d-umaze --bundle "$work/bundle" --repeats 5 --no-paper --device "$device"
  "$rgg" eval --env maze2d-umaze --bundle "$work/bundle" --planner diffuser --episodes 8 --seed 100 \
      --out "$work/eval.json" --device "$device" --no-progress
  "$rgg" eval --env maze2d-umaze --planner rgg --episodes 8 --seed 100 \
      --out "$work/eval-rgg.json" --device "$device" --no-progress
} 2>&1 | tee "$out"
echo "written: $out"
