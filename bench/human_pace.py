"""Pace of a human dataset: how often the contact set switches, and how many windows keep one contact set.

    python bench/human_pace.py data/human --json pace.json

For every recording (``*.h5`` under the folder) the contact states come from the same tactile rule as the
labels (``human.glove.fingertip_contacts``). Prints, over recordings, the contact-set switches per second
(a digit going off or on counts once) and the share of windows (t, t + delta) whose contact set never
changes (``--delta`` 4 frames, the pretraining's Δ): the windows the energy is trained on, since a robot
candidate action keeps the current contact set. Also splits the figures by turn sense (d = +z / -z).
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np


def pace(root: str, delta: int = 4) -> dict:
    from dexmani_warp.human.format import RecordingFile, list_recordings
    from dexmani_warp.human.glove import fingertip_contacts
    from dexmani_warp.human.synth import contact_switch_rate, fixed_contact_share

    rows = []
    for path in list_recordings(root):
        with RecordingFile(path) as rf:
            contact, _, _ = fingertip_contacts(rf.taxels[()])
            fps, axis, name = rf.fps, np.asarray(rf.axis, np.float64), rf.object_name
        T = contact.shape[0]
        switch = np.concatenate([[0], np.cumsum((contact[1:] != contact[:-1]).any(-1))])
        rows.append({"recording": os.path.basename(str(path)), "object": name, "frames": int(T),
                     "sense": float(np.sign(axis[2] or 1.0)),
                     "switches_per_s": contact_switch_rate(contact, fps),
                     "fixed_share": fixed_contact_share(contact, delta),
                     "fixed_windows": int((switch[delta:] == switch[:-delta]).sum()),
                     "windows": int(max(0, T - delta))})  # fmt: skip
    if not rows:
        raise SystemExit(f"{root}: no recordings (*.h5)")

    def summary(sel: list[dict]) -> dict:
        r = np.array([x["switches_per_s"] for x in sel])
        return {"recordings": len(sel), "frames": int(sum(x["frames"] for x in sel)),
                "switches_per_s": {"mean": float(r.mean()), "min": float(r.min()), "max": float(r.max())},
                "fixed_window_share": sum(x["fixed_windows"] for x in sel)
                / max(1, sum(x["windows"] for x in sel))}  # fmt: skip

    out = {"delta": delta, "all": summary(rows), "recordings": rows}
    for s, key in ((1.0, "+z"), (-1.0, "-z")):
        sel = [x for x in rows if x["sense"] == s]
        if sel:
            out[key] = summary(sel)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("root", help="folder of recordings (*.h5)")
    ap.add_argument("--delta", type=int, default=4, help="window length in frames (4)")
    ap.add_argument("--json", default=None, help="write the figures here")
    a = ap.parse_args(argv)
    if not os.path.isdir(a.root):
        raise SystemExit(f"{a.root}: no such folder")
    res = pace(a.root, a.delta)
    for key in ("all", "+z", "-z"):
        if key in res:
            s = res[key]
            sw = s["switches_per_s"]
            print(f"{key:4s} {s['recordings']:4d} recordings {s['frames']:7d} frames: contact-set switches "
                  f"{sw['mean']:.2f}/s ({sw['min']:.2f}-{sw['max']:.2f}), windows of {a.delta} frames with a "
                  f"fixed contact set {s['fixed_window_share']:.3f}")  # fmt: skip
    if a.json:
        from dexmani_warp.atomic import atomic_write_json

        atomic_write_json(a.json, res, indent=1)
    return 0


if __name__ == "__main__":
    from dexmani_warp.cli import run_main

    sys.exit(run_main(main))
