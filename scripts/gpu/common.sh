# Helpers shared by the session scripts (sourced; they read LOG and OUT from the caller).
# progress: last curve row of the two LEAP + cap trainings; pack_curves: copy their curves and evals into $LOG.

progress() { for m in ppo dexmani; do echo "$m: $(tail -n 1 runs/cap_leap_$m/curve.csv 2>/dev/null)"; done; }

pack_curves() {
  for m in ppo dexmani; do
    for f in curve.csv eval.json; do cp "runs/cap_leap_$m/$f" "$LOG/${f%.*}_$m.${f##*.}" 2>/dev/null; done
  done
}
