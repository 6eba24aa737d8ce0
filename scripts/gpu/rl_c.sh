#!/usr/bin/env bash
# Short GPU call (what the remaining device time allowed): kernel GPU tests + benchmark, then LEAP + Unscrew Cap
# simulation throughput at 4096 and 8192 worlds, then the guidance cost at 8192 envs.
set -uo pipefail
OUT=${OUT:-runs/gpu}; mkdir -p "$OUT"
export PYTHONUNBUFFERED=1
nvidia-smi --query-gpu=name --format=csv,noheader
python -m pytest -q tests/kernels/test_gpu.py --tb=short > "$OUT/gpu_tests.txt" 2>&1; tail -1 "$OUT/gpu_tests.txt"
python bench/manipulability.py --iters 50 2>&1 | tee "$OUT/bench_manipulability.txt" | tail -6
timeout 120 python bench/sim_throughput.py --hands leap --tasks cap --sizes 8192 4096 --steps 20 \
  --out "$OUT/sim.json" 2>&1 | tee "$OUT/sim.txt" | tail -5
timeout 45 python bench/guidance.py --envs 8192 --vision-envs 0 --steps 5 --iterations 0 2>&1 \
  | tee "$OUT/bench_guidance.txt" | tail -12
