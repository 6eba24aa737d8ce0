#!/usr/bin/env bash
# GPU session B (one ~9-minute call): kernel GPU tests + benchmark; PPO and DexMani on LEAP + Unscrew Cap side by
# side (learning curves are per env-step); the baseline priors on a regenerated human dataset; then, alone on the
# GPU, LEAP + cap simulation throughput and the guidance / iteration-time benchmark.
set -uo pipefail
OUT=${OUT:-runs/gpu}; mkdir -p "$OUT/res"
export PYTHONUNBUFFERED=1
RL_MIN=${RL_MIN:-5}
nvidia-smi --query-gpu=name,memory.total --format=csv,noheader
python -m pytest -q tests/kernels/test_gpu.py --tb=short > "$OUT/res/gpu_tests.txt" 2>&1; tail -2 "$OUT/res/gpu_tests.txt"
python bench/manipulability.py --iters 100 2>&1 | tee "$OUT/res/bench_manipulability.txt" | tail -7
( python -m dexmani_warp.human.synth --out data/human --workers 6 > "$OUT/res/synth.log" 2>&1
  for v in vt vtm vta vta-e; do
    python train/pretrain.py --variant $v --data data/human --out runs/prior/$v --max-minutes ${BASE_MIN:-1.5} \
      --install-default --no-progress > "$OUT/res/pretrain_$v.log" 2>&1 &
  done; wait ) &
python train/run.py --task cap --hand leap --method ppo --max-minutes $RL_MIN --eval-envs 128 \
  --out runs/cap_leap_ppo > "$OUT/res/train_ppo.log" 2>&1 &
python train/run.py --task cap --hand leap --method dexmani --max-minutes $RL_MIN --no-eval \
  --out runs/cap_leap_dexmani > "$OUT/res/train_dexmani.log" 2>&1 &
wait
for m in ppo dexmani; do tail -6 "$OUT/res/train_$m.log"; cp runs/cap_leap_$m/curve.csv "$OUT/res/curve_$m.csv";
  cp runs/cap_leap_$m/eval.json "$OUT/res/eval_$m.json" 2>/dev/null; done
for v in vt vtm vta vta-e; do tail -2 "$OUT/res/pretrain_$v.log"; done
tar -czf "$OUT/priors.tgz" dexmani_warp/prior/pretrained
timeout 75 python bench/sim_throughput.py --hands leap --tasks cap --sizes 8192 --steps 30 --out "$OUT/res/sim.json" 2>&1 | tail -4
timeout 90 python bench/guidance.py --envs 8192 --vision-envs 8192 --steps 5 --iterations 2 --iter-envs 8192 2>&1 \
  | tee "$OUT/res/bench_guidance.txt" | tail -22
tar -czf "$OUT/res_b.tgz" -C "$OUT" res
