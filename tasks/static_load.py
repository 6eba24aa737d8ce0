"""Static-load check of the fingertip normal force that feeds the 0.01 N tactile threshold.

A box of known mass rests on one fingertip pad (hand palm up, default pose, same solver settings and sensor
path as the task environments). The box hangs on a vertical prismatic joint, so it cannot tip over and
the joint carries no vertical load: at rest the pad must carry exactly m·g. ``python -m
dexmani_warp.tasks.static_load --hand leap`` prints measured vs expected force per load.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass

import newton
import numpy as np
import warp as wp

from dexmani_warp.cli import SIM_PATHS, add_device, add_env_overrides, sim_fields

from .base import make_solver
from .cfg import SimCfg, sim_cfg_from_strings
from .scene import apply_hand_collider_options
from .sensing import FingertipForces

GRAVITY = 9.81


@dataclass
class LoadResult:
    hand: str
    slot: int
    mass: float  # kg
    expected: float  # m·g [N]
    measured: float  # mean summed normal force over the last 0.1 s [N]
    spread: float  # std over that window [N]

    @property
    def rel_error(self) -> float:
        return abs(self.measured - self.expected) / self.expected


def fingertip_static_load(
    hand: str = "leap",
    slot: int = 1,
    mass: float = 0.02,
    *,
    sim: SimCfg | None = None,
    settle: float = 0.6,
    armature: float | None = None,
    device: str = "cpu",
) -> LoadResult:
    """Rest ``mass`` kg on finger ``slot``'s pad and measure the sensed normal force (see module doc);
    ``armature`` [kg m²] replaces the hand metadata's on every hand joint (a probe of joint stability)."""
    from dexmani_warp.hands import add_hand, load_hand

    sim = sim or SimCfg()
    spec = load_hand(hand)
    if not spec.active_slots[slot]:
        raise ValueError(f"slot {slot}: hand {hand!r} has no finger there")
    b = newton.ModelBuilder()
    newton.solvers.SolverMuJoCo.register_custom_attributes(b)
    b.default_shape_cfg.gap = sim.contact_gap
    b.default_shape_cfg.mu = sim.friction
    r2w = wp.transform(wp.vec3(*spec.root_to_wrist[:3]), wp.quat(*spec.root_to_wrist[3:]))
    wrist = wp.transform(wp.vec3(0.0, 0.0, 0.3), wp.quat_identity())  # palm up: wrist +z = world +z
    first_hand_shape = b.shape_count
    inst = add_hand(b, spec, xform=wp.transform_multiply(wrist, wp.transform_inverse(r2w)))
    hand_shapes = range(first_hand_shape, b.shape_count)
    if armature is not None:
        for k in range(spec.num_dofs):
            b.joint_armature[inst.dof_offset + k] = armature
    apply_hand_collider_options(b, hand_shapes, sim)  # the hand's colliders as the task envs build them
    m0 = b.finalize(device="cpu")
    s0 = m0.state()
    newton.eval_fk(m0, m0.joint_q, m0.joint_qd, s0)
    tip = s0.body_q.numpy()[inst.fingertip_body[slot]]
    pad = np.array(
        wp.transform_point(
            wp.transform(wp.vec3(*tip[:3]), wp.quat(*tip[3:])),
            wp.vec3(*(spec.fingertip_offsets[slot] or (0.0, 0.0, 0.0))),
        )
    )
    # start the box (half height 4 mm) 11 mm above the pad point and let it settle
    half = (0.008, 0.008, 0.004)
    start = wp.vec3(float(pad[0]), float(pad[1]), float(pad[2]) + 0.015)
    i_box = mass * (half[0] ** 2 + half[2] ** 2) / 3.0
    body = b.add_link(
        xform=wp.transform(start, wp.quat_identity()),
        mass=mass,
        label="load",
        inertia=wp.mat33(i_box, 0.0, 0.0, 0.0, i_box, 0.0, 0.0, 0.0, i_box),
        lock_inertia=True,
    )
    cfg = newton.ModelBuilder.ShapeConfig(density=0.0, gap=sim.contact_gap, mu=sim.friction)
    b.add_shape_box(body, hx=half[0], hy=half[1], hz=half[2], cfg=cfg)
    j = b.add_joint_prismatic(
        -1,
        body,
        parent_xform=wp.transform(start, wp.quat_identity()),
        axis=(0.0, 0.0, 1.0),
        limit_lower=-0.2,
        limit_upper=0.2,
        label="load_slider",
    )
    b.add_articulation([j], label="load")
    model = b.finalize(device=device)
    solver = make_solver(model, sim)
    st0, st1, ctrl = model.state(), model.state(), model.control()
    newton.eval_fk(model, model.joint_q, model.joint_qd, st0)
    pipe = newton.CollisionPipeline(model, soft_contact_max=0)
    contacts = pipe.contacts()
    tactile = [[list(inst.tactile_body[s]) for s in range(5)]]
    forces = FingertipForces(model, solver, contacts, tactile, np.array([body]))
    steps = int(round(settle / sim.dt))
    window = max(1, int(round(0.1 / sim.dt)))
    trace = []
    for k in range(steps):
        pipe.collide(st0, contacts)
        st0.clear_forces()
        solver.step(st0, st1, ctrl, contacts, sim.dt, observables=forces.observables)
        st0, st1 = st1, st0
        if k >= steps - window:
            forces.update_sensor(st0)
            trace.append(float(forces.refresh()[0, slot]))
    return LoadResult(hand, slot, mass, mass * GRAVITY, float(np.mean(trace)), float(np.std(trace)))


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--hand", default="leap")
    p.add_argument("--slot", type=int, default=1, help="finger slot (0 thumb .. 4 little)")
    p.add_argument("--masses", type=float, nargs="+", default=[0.001, 0.005, 0.02, 0.1], help="kg")
    p.add_argument(
        "--dt", type=float, default=None, help="physics step [s] (default: --env sim.dt, else SimCfg's)"
    )
    p.add_argument("--settle", type=float, default=0.6, help="seconds simulated (mean over the last 0.1)")
    add_env_overrides(p, SIM_PATHS, "sim.iterations=10")
    p.add_argument(
        "--armature", type=float, default=None, help="kg m² on every hand joint (default: metadata)"
    )
    add_device(p, "cpu")
    a = p.parse_args(argv)
    a.sim = sim_fields(a.env)
    wp.config.quiet = True
    dt = [f"dt={a.dt!r}"] if a.dt is not None else []  # --dt, when given, over --env sim.dt
    sim = sim_cfg_from_strings([*a.sim, *dt])
    print(
        f"hand={a.hand} slot={a.slot} dt={sim.dt:.6f} settle={a.settle:g} s sim={a.sim} "
        f"armature={a.armature} device={a.device}"
    )
    print("mass [kg]  expected m·g [N]  measured [N]  std [N]  rel. error")
    for m in a.masses:
        r = fingertip_static_load(
            a.hand, a.slot, m, sim=sim, settle=a.settle, armature=a.armature, device=a.device
        )
        print(f"{m:9.4f}  {r.expected:16.4f}  {r.measured:12.4f}  {r.spread:7.4f}  {r.rel_error:10.3%}")


if __name__ == "__main__":
    import sys

    from dexmani_warp.cli import run_main

    sys.exit(run_main(main))
