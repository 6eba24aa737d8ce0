#!/usr/bin/env bash
# Kernel GPU tests + benchmark only (a short device call).
set -uo pipefail
OUT=${OUT:-runs/gpu}; mkdir -p "$OUT"
export PYTHONUNBUFFERED=1
nvidia-smi --query-gpu=name --format=csv,noheader
python bench/manipulability.py --iters 50 2>&1 | tee "$OUT/bench_manipulability.txt" | tail -7
python -m pytest -q tests/kernels/test_gpu.py --tb=short > "$OUT/gpu_tests.txt" 2>&1; tail -25 "$OUT/gpu_tests.txt"
