#!/usr/bin/env bash
# GPU session, part B: the baseline priors (concurrently, short budget) and the evaluation of the DexMani prior.
set -uo pipefail
OUT=${OUT:-runs/gpu}; mkdir -p "$OUT/res"
export PYTHONUNBUFFERED=1
for v in vt vtm vta vta-e; do
  python train/pretrain.py --variant $v --data data/human --out runs/prior/$v --max-minutes ${BASE_MIN:-2.5} \
    --install-default --no-progress > "$OUT/res/pretrain_$v.log" 2>&1 &
done
python train/evaluate_prior.py runs/prior/dexmani --data data/human --out "$OUT/res/eval_dexmani" 2>&1 | tail -12
wait
for v in vt vtm vta vta-e; do tail -4 "$OUT/res/pretrain_$v.log"; cp dexmani_warp/prior/pretrained/$v.pt "$OUT/" 2>/dev/null; done
python train/evaluate_prior.py runs/prior/vta-e --data data/human --out "$OUT/res/eval_vta-e" 2>&1 | tail -6
tar -czf "$OUT/res_b.tgz" -C "$OUT" res
