"""Compare the built-in hands with the vendors' URDFs (kinematic agreement of the fingertip pad points).

    python -m dexmani_warp.hands.vendor [--assets ../shared/assets/hands] [--configs 20]

For each hand, both URDFs are posed at the same random joint configurations (uniform in the built-in limits);
the pad points (fingertip body + `HandMeta.pad_offsets`) are compared in the built-in root-link frame.
The vendor files are not part of the project; they live in ``<repo>/../shared/assets/hands``.
"""

from __future__ import annotations

import argparse
import os
import sys
from dataclasses import dataclass

import numpy as np

from dexmani_warp.cli import run_main

from .loader import REPO_ROOT
from .registry import BUILTIN
from .spec import FINGER_SLOTS
from .urdf_model import read_urdf

VENDOR_DIR = os.path.join(os.path.dirname(REPO_ROOT), "shared", "assets", "hands")


@dataclass(frozen=True)
class VendorMap:
    """Vendor file (relative to the vendor folder) and built-in -> vendor link and joint names."""

    urdf: str
    links: dict[str, str]
    joints: dict[str, str]


def _leap() -> VendorMap:
    links, joints = {"palm": "palm_lower"}, {}
    for f, suf, b in (("if", "", 0), ("mf", "_2", 4), ("rf", "_3", 8)):
        links.update(
            {
                f"{f}_bs": f"mcp_joint{suf}",
                f"{f}_px": f"pip{suf}",
                f"{f}_md": f"dip{suf}",
                f"{f}_ds": f"fingertip{suf}",
            }
        )
        joints.update(
            {f"{f}_mcp": str(b + 1), f"{f}_rot": str(b), f"{f}_pip": str(b + 2), f"{f}_dip": str(b + 3)}
        )
    links.update(
        {"th_mp": "thumb_temp_base", "th_bs": "thumb_pip", "th_px": "thumb_dip", "th_ds": "thumb_fingertip"}
    )
    joints.update({"th_cmc": "12", "th_axl": "13", "th_mcp": "14", "th_ipl": "15"})
    return VendorMap("leap_hand/leap_hand_right.urdf", links, joints)


def _allegro() -> VendorMap:
    links, joints = {"palm": "base_link"}, {}
    for f, b in (("ff", 0), ("mf", 4), ("rf", 8), ("th", 12)):
        for k, part in enumerate(("base", "proximal", "medial", "distal")):
            links[f"{f}_{part}"] = f"link_{b + k}.0"
            joints[f"{f}j{k}"] = f"joint_{b + k}.0"
        links[f"{f}_tip"] = f"link_{b + 3}.0_tip"
    return VendorMap("allegro_hand/allegro_hand_right.urdf", links, joints)


def _shadow() -> VendorMap:
    links = {n: n for n in ("forearm", "wrist", "palm", "lfmetacarpal")}
    joints = {"WRJ2": "WRJ2", "WRJ1": "WRJ1", "LFJ5": "LFJ5"}
    for f in ("ff", "mf", "rf", "lf"):
        for k, part in zip((4, 3, 2, 1), ("knuckle", "proximal", "middle", "distal")):
            links[f + part] = f + part
            joints[f"{f.upper()}J{k}"] = f"{f.upper()}J{k}"
    for k, part in zip((5, 4, 3, 2, 1), ("base", "proximal", "hub", "middle", "distal")):
        links["th" + part] = "th" + part
        joints[f"THJ{k}"] = f"THJ{k}"
    return VendorMap("shadow_hand/shadow_hand_right.urdf", links, joints)


def _xhand() -> VendorMap:
    p = "right_hand_"
    links = {
        "palm": p + "link",
        "thumb_bend_link": p + "thumb_bend_link",
        "thumb_link1": p + "thumb_rota_link1",
        "thumb_link2": p + "thumb_rota_link2",
        "index_bend_link": p + "index_bend_link",
        "index_link1": p + "index_rota_link1",
        "index_link2": p + "index_rota_link2",
    }
    joints = {
        "thumb_bend_joint": p + "thumb_bend_joint",
        "thumb_joint1": p + "thumb_rota_joint1",
        "thumb_joint2": p + "thumb_rota_joint2",
        "index_bend_joint": p + "index_bend_joint",
        "index_joint1": p + "index_joint1",
        "index_joint2": p + "index_joint2",
    }
    for f in ("mid", "ring", "pinky"):
        for k in (1, 2):
            links[f"{f}_link{k}"] = f"{p}{f}_link{k}"
            joints[f"{f}_joint{k}"] = f"{p}{f}_joint{k}"
    return VendorMap("xhand/xhand_right.urdf", links, joints)


VENDOR: dict[str, VendorMap] = {
    "leap": _leap(),
    "allegro": _allegro(),
    "shadow": _shadow(),
    "xhand": _xhand(),
}


def compare(name: str, vendor_dir: str = VENDOR_DIR, configs: int = 20, seed: int = 0) -> np.ndarray:
    """Pad-point distances [configs, 5] m between the built-in and the vendor hand (NaN = empty slot)."""
    meta, vm = BUILTIN[name], VENDOR[name]
    ours, theirs = read_urdf(meta.urdf_path), read_urdf(os.path.join(vendor_dir, vm.urdf))
    moving = [j for j in ours.joints if j.type != "fixed"]
    missing = sorted(set(j.name for j in moving) - set(vm.joints))
    if missing:
        raise ValueError(f"{name}: joints {missing} have no vendor counterpart")
    rng = np.random.default_rng(seed)
    lo, hi = np.array([j.lower for j in moving]), np.array([j.upper for j in moving])
    root_v = vm.links[ours.root]
    out = np.full((configs, 5), np.nan)
    for c in range(configs):
        q = rng.uniform(lo, hi)
        P_o = ours.link_poses({j.name: v for j, v in zip(moving, q)})
        P_v = theirs.link_poses({vm.joints[j.name]: v for j, v in zip(moving, q)})
        T_v = np.linalg.inv(P_v[root_v])
        for s, slot in enumerate(FINGER_SLOTS):
            if slot not in meta.fingertips:
                continue
            body = meta.fingertips[slot]
            off = np.append(meta.pad_offsets.get(slot, (0.0, 0.0, 0.0)), 1.0)
            p_o = (np.linalg.inv(P_o[ours.root]) @ P_o[body] @ off)[:3]
            p_v = (T_v @ P_v[vm.links[body]] @ off)[:3]
            out[c, s] = np.linalg.norm(p_o - p_v)
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m dexmani_warp.hands.vendor", description=__doc__.split("\n")[0]
    )
    p.add_argument("--assets", default=VENDOR_DIR, help="folder of the vendor hand URDFs")
    p.add_argument("--configs", type=int, default=20, help="random joint configurations per hand")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    if not os.path.isdir(args.assets):
        raise SystemExit(f"--assets: {args.assets} is not a folder")
    print(f"pad-point distance built-in vs vendor URDF, {args.configs} random configurations, mm")
    print(f"{'hand':8s} {'max':>8s} {'mean':>8s}   per slot max (thumb index middle ring little)")
    for name in VENDOR:
        d = compare(name, args.assets, args.configs, args.seed) * 1e3
        slots = " ".join("   -  " if np.isnan(col).all() else f"{np.nanmax(col):6.4f}" for col in d.T)
        print(f"{name:8s} {np.nanmax(d):8.4f} {np.nanmean(d):8.4f}  {slots}")
    return 0


if __name__ == "__main__":
    sys.exit(run_main(main))
