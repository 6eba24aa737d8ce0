#!/usr/bin/env bash
# GPU session D, in three device calls on one warm machine (each call <= 10 min; logs stay in runs/gpu_d there):
#   OUT=$OUT bash scripts/gpu/session_d.sh bench     guidance + vision + iteration bench, step profile (+ kernel
#                                                    trace) of LEAP + cap at 8192 with the defaults and with the
#                                                    old settings, LEAP + cap throughput, dt check at scale; then
#                                                    starts PPO and DexMani detached (setsid), same env-step budget
#   OUT=$OUT bash scripts/gpu/session_d.sh wait      follows the two trainings for up to WAIT_S seconds
#   OUT=$OUT bash scripts/gpu/session_d.sh collect   waits for them to end, then the throughput grid (every hand on
#                                                    cap, every task on LEAP, N = 1024/4096/8192), tars
# Benchmarks run alone on the GPU; only the two trainings share it (with each other).
# Ran on an NVIDIA H200 on 2026-12-13 (docs/results/h200_2026-12-13_d): the bench phase ran the profile, the
# buffer comparison and the guidance part of bench/guidance.py, then hit its time guard (the first profile spent
# ~4 min compiling kernels on the fresh machine). Since then the bench phase runs the guidance/vision/iteration
# bench first, then profiles the new defaults and the old settings (contact_gap=0.01 iterations=20).
set -uo pipefail
OUT=${OUT:-runs/gpu}; LOG=runs/gpu_d; mkdir -p "$OUT" "$LOG"
export PYTHONUNBUFFERED=1
ITERS=${ITERS:-40}; BENCH_S=${BENCH_S:-500}; WAIT_S=${WAIT_S:-560}

source "$(dirname "$0")/common.sh"  # left, quiet, progress, pack_curves

trainings() {  # detached from the device call (setsid): outlives it while the machine stays warm
  for m in ppo dexmani; do
    python train/run.py --task cap --hand leap --method $m --iterations "$ITERS" --max-minutes 14 --eval-envs 256 \
      --save-every 10 --eval-policy both --out runs/cap_leap_$m > "$LOG/train_$m.log" 2>&1 &
  done
  wait
  echo done > "$LOG/trainings.done"
}

pack() {
  pack_curves
  tar -czf "$OUT/logs.tgz" --exclude='trace_*' "$LOG"
  [ -f "$LOG/trace_cap_leap_8192.json" ] && gzip -c "$LOG/trace_cap_leap_8192.json" > "$OUT/trace_cap_leap_8192.json.gz"
}

case "${1:-bench}" in
bench)
  nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee "$LOG/gpu.txt"
  timeout "$(left)" python bench/guidance.py --envs 8192 --vision-envs 8192 --steps 10 --compile-encoder \
    --iterations 2 --iter-envs 8192 --encode-every 4 2>&1 | tee "$LOG/bench_guidance.txt" | quiet
  pack
  [ "$(left)" -gt 60 ] && timeout "$(left)" python bench/sim_profile.py --steps 10 \
    --trace "$LOG/trace_cap_leap_8192.json" 2>&1 | tee "$LOG/sim_profile.txt" | grep -v "^Module" | head -30
  pack
  [ "$(left)" -gt 60 ] && timeout "$(left)" python bench/sim_profile.py --steps 10 \
    --sim contact_gap=0.01 iterations=20 2>&1 | tee "$LOG/sim_profile_old_settings.txt" | grep -v "^Module"
  [ "$(left)" -gt 45 ] && timeout "$(left)" python bench/sim_throughput.py --hands leap --tasks --sizes 8192 \
    --steps 20 --out "$LOG/sim_variants.json" 2>&1 | tee -a "$LOG/sim_variants.txt" | grep "^|\|^device"
  [ "$(left)" -gt 90 ] && timeout "$(left)" python bench/dt_accuracy.py --num-envs 256 --steps 100 \
    --dts 120 240 480 --ref 960 --variants contact_gap=0.01,iterations=20 2>&1 | tee "$LOG/dt_accuracy.txt" \
    | grep -v "^Module"
  setsid nohup bash "$0" _trainings > "$LOG/trainings.log" 2>&1 < /dev/null &
  sleep 5; progress; pack
  ;;
_trainings) trainings ;;
wait)
  while [ ! -f "$LOG/trainings.done" ] && [ "$SECONDS" -lt $((WAIT_S - 60)) ]; do sleep 50; progress; done
  tail -n 30 "$LOG/train_dexmani.log" | tr '\r' '\n' | tail -n 12
  pack
  ;;
collect)
  while [ ! -f "$LOG/trainings.done" ] && [ "$SECONDS" -lt $((WAIT_S - 20)) ]; do sleep 10; done
  progress; pack
  for m in ppo dexmani; do cat "runs/cap_leap_$m/eval.json" 2>/dev/null; echo; done
  BENCH_S=$((WAIT_S - 20))
  [ "$(left)" -gt 60 ] && timeout "$(left)" python bench/sim_throughput.py --sizes 8192 4096 1024 --steps 20 \
    --out "$LOG/sim.json" 2>&1 | tee "$LOG/sim_grid.txt" | grep "^|\|^device"
  pack
  ;;
*) echo "usage: session_d.sh {bench|wait|collect}"; exit 2 ;;
esac
