#!/usr/bin/env bash
# GPU session, part A: kernel tests + benchmarks, the default synthetic human dataset, the default prior.
set -uo pipefail
OUT=${OUT:-runs/gpu}; mkdir -p "$OUT/res"
export PYTHONUNBUFFERED=1
nvidia-smi --query-gpu=name,memory.total --format=csv,noheader
# 1. Dataset (CPU workers) while the GPU runs the kernel tests and benchmark.
python -m dexmani_warp.human.synth --out /tmp/warm --recordings 1 --frames-min 60 --frames-max 60 >/dev/null 2>&1
( time python -m dexmani_warp.human.synth --out data/human --workers 14 ) > "$OUT/res/synth.log" 2>&1 &
SYN=$!
python -m pytest -q tests/kernels/test_gpu.py 2>&1 | tail -3
python bench/manipulability.py 2>&1 | tee "$OUT/res/bench_manipulability.txt"
python bench/prior.py --json 2>&1 | tee "$OUT/res/bench_prior_default.txt"
python bench/prior.py --preset paper --envs 2048 --json 2>&1 | tee "$OUT/res/bench_prior_paper.txt"
wait $SYN; tail -3 "$OUT/res/synth.log"
python -m dexmani_warp.human.validate data/human --json "$OUT/res/validation.json" 2>&1 | tail -2
python -m dexmani_warp.human.dataset data/human --batch 1024 --device cuda 2>&1 | tail -3
# 2. The DexMani prior (default preset), stopped cleanly at the budget; resumable with --resume.
python train/pretrain.py --variant dexmani --data data/human --out runs/prior/dexmani --max-minutes ${PRIOR_MIN:-4.5} \
  --install-default --no-progress 2>&1 | tail -15
cp dexmani_warp/prior/pretrained/dexmani.pt "$OUT/" 2>/dev/null
cp runs/prior/dexmani/metrics.json "$OUT/res/metrics_dexmani.json" 2>/dev/null
tar -czf "$OUT/res_a.tgz" -C "$OUT" res
