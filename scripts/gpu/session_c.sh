#!/usr/bin/env bash
# GPU session C, in three device calls on one warm machine (each call <= 10 min; logs stay in runs/gpu_c there):
#   OUT=$OUT bash scripts/gpu/session_c.sh bench     GPU tests, kernel, guidance, step-profile and sim benchmarks
#                                                    (alone on the GPU), then starts the trainings detached (setsid)
#   OUT=$OUT bash scripts/gpu/session_c.sh wait      follows the trainings (PPO and DexMani on LEAP + cap side by
#                                                    side, the four baseline priors) for up to WAIT_S seconds
#   OUT=$OUT bash scripts/gpu/session_c.sh collect   waits for them to end, the remaining throughput grid, the dt
#                                                    check at scale, tars
# Ran on an NVIDIA H100 80GB on 2026-12-13 (docs/results/h100_2026-12-13). Lessons kept in this version: each
# call re-sends the working tree and deletes untracked files the tree lacks (so priors are packed from
# runs/prior/<v>/frozen.pt, not from the package folder); no sleep may run past WAIT_S; the first kernel compile
# of the GPU tests takes ~3 min on a fresh machine.
set -uo pipefail
OUT=${OUT:-runs/gpu}; LOG=runs/gpu_c; mkdir -p "$OUT" "$LOG"
export PYTHONUNBUFFERED=1
RL_MIN=${RL_MIN:-10}; PRIOR_MIN=${PRIOR_MIN:-3}; BENCH_S=${BENCH_S:-540}; WAIT_S=${WAIT_S:-560}

left() { echo $((BENCH_S - SECONDS)); }

trainings() {  # runs detached from the device call (setsid), so it outlives it while the machine stays warm
  for m in ppo dexmani; do
    python train/run.py --task cap --hand leap --method $m --max-minutes "$RL_MIN" --eval-envs 256 --save-every 10 --eval-policy both \
      --out runs/cap_leap_$m > "$LOG/train_$m.log" 2>&1 &
  done
  while pgrep -f "dexmani_warp.human.synth" > /dev/null; do sleep 2; done
  for v in vt vtm vta vta-e; do
    python train/pretrain.py --variant $v --data data/human --out runs/prior/$v --max-minutes "$PRIOR_MIN" \
      --install-default --no-progress > "$LOG/pretrain_$v.log" 2>&1 &
  done
  wait
  echo done > "$LOG/trainings.done"
}

progress() {
  for m in ppo dexmani; do echo "$m: $(tail -n 1 runs/cap_leap_$m/curve.csv 2>/dev/null)"; done
  for v in vt vtm vta vta-e; do echo "$v: $(tr '\r' '\n' < "$LOG/pretrain_$v.log" 2>/dev/null | tail -n 1)"; done
}

pack() {
  for m in ppo dexmani; do
    for f in curve.csv eval.json; do cp "runs/cap_leap_$m/$f" "$LOG/${f%.*}_$m.${f##*.}" 2>/dev/null; done
  done
  for v in vt vtm vta vta-e; do cp "runs/prior/$v/metrics.json" "$LOG/metrics_$v.json" 2>/dev/null; done
  tar -czf "$OUT/logs.tgz" "$LOG"
  tar -czf "$OUT/priors.tgz" runs/prior/*/frozen.pt 2>/dev/null
}

case "${1:-bench}" in
bench)
  nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee "$LOG/gpu.txt"
  python -m dexmani_warp.human.synth --out data/human --workers 8 > "$LOG/synth.log" 2>&1 &
  python -m pytest -q -p no:cacheprovider --tb=short tests/kernels/test_gpu.py tests/tasks/test_tasks_gpu.py \
    tests/rl/test_rl_gpu.py > "$LOG/gpu_tests.txt" 2>&1
  tail -25 "$LOG/gpu_tests.txt"
  python bench/manipulability.py --iters 50 2>&1 | tee "$LOG/bench_manipulability.txt" | grep -v "^Module"
  wait  # the human dataset (CPU) before the timed simulation benchmarks
  tail -2 "$LOG/synth.log"
  [ "$(left)" -gt 60 ] && timeout "$(left)" python bench/guidance.py --envs 8192 --vision-envs 8192 --steps 10 \
    --iterations 2 --iter-envs 8192 --encode-every 4 2>&1 | tee "$LOG/bench_guidance.txt" | grep -v "^Module" \
    | grep -v "^ \|^)\|Model:\|MLP\|Linear\|ELU"
  [ "$(left)" -gt 60 ] && timeout "$(left)" python bench/sim_profile.py --steps 10 2>&1 \
    | tee "$LOG/sim_profile.txt" | grep -v "^Module"
  [ "$(left)" -gt 60 ] && timeout "$(left)" python bench/sim_throughput.py --hands leap --tasks cap \
    --sizes 1024 4096 8192 --steps 20 --out "$LOG/sim.json" 2>&1 | tee "$LOG/sim_leap_cap.txt" | grep -v "^Module"
  setsid nohup bash "$0" _trainings > "$LOG/trainings.log" 2>&1 < /dev/null &
  sleep 5; progress; pack
  ;;
_trainings) trainings ;;
wait)
  while [ ! -f "$LOG/trainings.done" ] && [ "$SECONDS" -lt $((WAIT_S - 60)) ]; do sleep 60; progress; done
  pack
  ;;
collect)
  while [ ! -f "$LOG/trainings.done" ] && [ "$SECONDS" -lt $((WAIT_S - 20)) ]; do sleep 20; done
  progress; pack
  BENCH_S=$((WAIT_S - 30))
  [ "$(left)" -gt 90 ] && timeout "$(left)" python bench/sim_throughput.py --hands allegro shadow xhand \
    --tasks --sizes 8192 4096 1024 --steps 20 --out "$LOG/sim.json" 2>&1 | tee "$LOG/sim_hands.txt" | grep -v "^Module"
  [ "$(left)" -gt 90 ] && timeout "$(left)" python bench/sim_throughput.py --hands --tasks rotate faucet \
    --sizes 8192 4096 1024 --steps 20 --out "$LOG/sim.json" 2>&1 | tee "$LOG/sim_tasks.txt" | grep -v "^Module"
  [ "$(left)" -gt 90 ] && timeout "$(left)" python bench/dt_accuracy.py --num-envs 256 --steps 100 \
    --dts 120 240 480 --ref 960 2>&1 | tee "$LOG/dt_accuracy.txt" | grep -v "^Module"
  pack
  ;;
*) echo "usage: session_c.sh {bench|wait|collect}"; exit 2 ;;
esac
