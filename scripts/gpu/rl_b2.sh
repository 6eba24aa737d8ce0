#!/usr/bin/env bash
# GPU session, part B2: simulation throughput, guidance cost, PPO vs DexMani iteration time (each alone on the GPU).
set -uo pipefail
OUT=${OUT:-runs/gpu}; mkdir -p "$OUT/res"
export PYTHONUNBUFFERED=1
python bench/sim_throughput.py --hands leap --tasks cap --sizes 1024 4096 8192 --steps 40 --out "$OUT/res/sim.json" 2>&1 | tail -6
python bench/sim_throughput.py --hands allegro shadow xhand --tasks rotate faucet --sizes 8192 --steps 30 \
  --out "$OUT/res/sim.json" 2>&1 | tail -8
python bench/guidance.py --envs 8192 --vision-envs 8192 --steps 10 --iterations 3 --iter-envs 8192 2>&1 \
  | tee "$OUT/res/bench_guidance.txt" | tail -25
tar -czf "$OUT/res_b2.tgz" -C "$OUT" res
