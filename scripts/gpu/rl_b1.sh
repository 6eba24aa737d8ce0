#!/usr/bin/env bash
# GPU session, part B1: kernel GPU tests + benchmark, then PPO and DexMani on LEAP + Unscrew Cap (same machine,
# run side by side; curves are per env-step), and the baseline priors on a regenerated human dataset.
set -uo pipefail
OUT=${OUT:-runs/gpu}; mkdir -p "$OUT/res"
export PYTHONUNBUFFERED=1
RL_MIN=${RL_MIN:-6}
nvidia-smi --query-gpu=name,memory.total --format=csv,noheader
python -m pytest -q tests/kernels/test_gpu.py --tb=short > "$OUT/res/gpu_tests.txt" 2>&1; tail -3 "$OUT/res/gpu_tests.txt"
python bench/manipulability.py 2>&1 | tee "$OUT/res/bench_manipulability.txt" | tail -8
( python -m dexmani_warp.human.synth --out data/human --workers 6 > "$OUT/res/synth.log" 2>&1
  for v in vt vtm vta vta-e; do
    python train/pretrain.py --variant $v --data data/human --out runs/prior/$v --max-minutes ${BASE_MIN:-2} \
      --install-default --no-progress > "$OUT/res/pretrain_$v.log" 2>&1 &
  done; wait ) &
PRI=$!
for m in ppo dexmani; do
  python train/run.py --task cap --hand leap --method $m --max-minutes $RL_MIN --eval-envs 256 \
    --out runs/cap_leap_$m > "$OUT/res/train_$m.log" 2>&1 &
done
wait
for m in ppo dexmani; do tail -12 "$OUT/res/train_$m.log"; cp runs/cap_leap_$m/curve.csv "$OUT/res/curve_$m.csv";
  cp runs/cap_leap_$m/eval.json "$OUT/res/eval_$m.json"; done
for v in vt vtm vta vta-e; do tail -2 "$OUT/res/pretrain_$v.log"; done
tar -czf "$OUT/priors.tgz" dexmani_warp/prior/pretrained
tar -czf "$OUT/res_b1.tgz" -C "$OUT" res
