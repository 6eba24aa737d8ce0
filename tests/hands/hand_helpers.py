"""Helpers of the hand tests: Newton models from USD / URDF and body positions at joint configurations."""

import pathlib

import numpy as np

REPO = pathlib.Path(__file__).resolve().parents[2]
SHARED_HANDS = REPO.parent / "shared" / "assets" / "hands"
HANDS = ("leap", "allegro", "shadow", "xhand")


def tail(label: str) -> str:
    """Last path element of a Newton label (``/leap/joints/if_mcp`` -> ``if_mcp``)."""
    return label.rsplit("/", 1)[-1]


def finalize(builder):
    return builder.finalize(device="cpu")


def body_poses(model, dof_values: dict[str, float]) -> dict[str, np.ndarray]:
    """World poses [7] (p, q xyzw) of every body by name after FK at joint values given per joint name."""
    import newton

    q = model.joint_q.numpy().copy()
    names = [tail(n) for n in model.joint_label]
    starts = model.joint_q_start.numpy()
    for j, n in enumerate(names):
        if n in dof_values:
            q[starts[j]] = dof_values[n]
    state = model.state()
    state.joint_q.assign(q)
    newton.eval_fk(model, state.joint_q, state.joint_qd, state)
    bq = state.body_q.numpy()
    return {tail(n): bq[i].astype(np.float64) for i, n in enumerate(model.body_label)}


def point_in_body(pose: np.ndarray, offset) -> np.ndarray:
    """World position [3] of ``offset`` [3] given in the body frame of ``pose`` [7]."""
    from scipy.spatial.transform import Rotation

    return pose[:3] + Rotation.from_quat(pose[3:]).apply(np.asarray(offset, dtype=np.float64))


def dof_names(model) -> list[str]:
    """Names of the joints that own DOFs, in DOF order."""
    qd = model.joint_qd_start.numpy()
    return [tail(model.joint_label[j]) for j in range(model.joint_count) if qd[j + 1] > qd[j]]
