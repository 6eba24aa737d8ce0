#!/usr/bin/env bash
# GPU session B (one short call): kernel GPU tests + benchmark; LEAP + cap simulation throughput; PPO and DexMani
# on LEAP + Unscrew Cap side by side (learning curves are per env-step); the baseline priors on a regenerated
# human dataset; the guidance cost benchmark.
set -uo pipefail
OUT=${OUT:-runs/gpu}; mkdir -p "$OUT/res"
export PYTHONUNBUFFERED=1
RL_MIN=${RL_MIN:-2.5}
nvidia-smi --query-gpu=name,memory.total --format=csv,noheader
# Compile the simulation kernels once (a fresh machine spends ~2 min here) before two trainings share the cache.
python -c "import torch; from dexmani_warp.tasks import make_env; e = make_env('cap', 'leap', 4, 'cuda'); \
[e.step(torch.zeros(4, e.num_actions, device='cuda')) for _ in range(3)]; print('sim kernels ready')" \
  > "$OUT/res/warmup.log" 2>&1 &
WARM=$!
python -m dexmani_warp.human.synth --out data/human --workers 8 > "$OUT/res/synth.log" 2>&1 &
SYN=$!
python -m pytest -q tests/kernels/test_gpu.py --tb=short > "$OUT/res/gpu_tests.txt" 2>&1; tail -2 "$OUT/res/gpu_tests.txt"
python bench/manipulability.py --iters 100 2>&1 | tee "$OUT/res/bench_manipulability.txt" | tail -7
wait $WARM; tail -1 "$OUT/res/warmup.log"
timeout 60 python bench/sim_throughput.py --hands leap --tasks cap --sizes 8192 --steps 30 --out "$OUT/res/sim.json" 2>&1 | tail -4
for m in ppo dexmani; do
  python train/run.py --task cap --hand leap --method $m --max-minutes $RL_MIN --no-eval \
    --out runs/cap_leap_$m > "$OUT/res/train_$m.log" 2>&1 &
done
wait $SYN
for v in vt vtm vta vta-e; do
  python train/pretrain.py --variant $v --data data/human --out runs/prior/$v --max-minutes ${BASE_MIN:-1.2} \
    --install-default --no-progress > "$OUT/res/pretrain_$v.log" 2>&1 &
done
wait
for m in ppo dexmani; do tail -4 "$OUT/res/train_$m.log"; cp runs/cap_leap_$m/curve.csv "$OUT/res/curve_$m.csv"; done
for v in vt vtm vta vta-e; do tail -1 "$OUT/res/pretrain_$v.log"; done
tar -czf "$OUT/priors.tgz" dexmani_warp/prior/pretrained
tar -czf "$OUT/res_b.tgz" -C "$OUT" res
timeout 70 python bench/guidance.py --envs 8192 --vision-envs 8192 --steps 5 --iterations 0 2>&1 \
  | tee "$OUT/res/bench_guidance.txt" | tail -20
tar -czf "$OUT/res_b.tgz" -C "$OUT" res
