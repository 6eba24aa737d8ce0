"""Batched fingertip forward kinematics and position Jacobians for B envs x K candidate configurations.

One thread per (env, candidate, finger slot). Each thread walks that finger's joint chain (from the hand's
root body to the fingertip body, taken from the Newton model's joint tree) twice: pass 1 composes
``X = X * X_p * X_j(q) * inv(X_c)`` to get the fingertip point, pass 2 recomposes the chain and writes one
Jacobian column per chain DOF (revolute: ``w x (p - o)``, prismatic: ``axis``). No Python loop over
candidates or fingers; everything is one ``wp.launch``.

All outputs are in the *wrist frame* (``X_wrist_root`` maps hand-root-body coordinates to it).
"""

from __future__ import annotations

import warp as wp

# newton.JointType values (checked against newton at import time in dexmani_warp.rl.candidate_kinematics)
JOINT_PRISMATIC = wp.constant(0)
JOINT_REVOLUTE = wp.constant(1)
JOINT_FIXED = wp.constant(3)


@wp.func
def _joint_motion(jtype: int, axis: wp.vec3, q: float) -> wp.transform:
    """Transform across a joint for coordinate ``q`` (rad or m) about/along ``axis`` (joint frame)."""
    if jtype == JOINT_REVOLUTE:
        return wp.transform(wp.vec3(0.0), wp.quat_from_axis_angle(axis, q))
    if jtype == JOINT_PRISMATIC:
        return wp.transform(axis * q, wp.quat_identity())
    return wp.transform_identity()


@wp.kernel
def candidate_fingertip_kinematics(
    joint_q: wp.array3d[float],  # [B, K, D] rad (revolute) / m (prismatic), hand DOF order
    chain_len: wp.array[int],  # [5] joints in each finger chain (0 = empty slot)
    chain_type: wp.array2d[int],  # [5, L] newton JointType
    chain_dof: wp.array2d[int],  # [5, L] hand-local DOF index, -1 for fixed joints
    chain_X_p: wp.array2d[wp.transform],  # [5, L] joint frame in the parent body frame
    chain_X_c: wp.array2d[wp.transform],  # [5, L] joint frame in the child body frame
    chain_axis: wp.array2d[wp.vec3],  # [5, L] joint axis in the joint frame
    tip_offset: wp.array[wp.vec3],  # [5] fingertip point in the fingertip body frame, m
    X_wrist_root: wp.transform,  # hand root body frame -> wrist frame
    # outputs
    tip_pos: wp.array4d[float],  # [B, K, 5, 3] m, wrist frame
    tip_jac: wp.array4d[float],  # [B, K, 5*3, D] m/rad, wrist frame (row = 3*slot + xyz)
):
    b, k, s = wp.tid()
    num_dofs = tip_jac.shape[3]
    for d in range(num_dofs):
        for r in range(3):
            tip_jac[b, k, 3 * s + r, d] = 0.0
    n = chain_len[s]
    if n == 0:
        for r in range(3):
            tip_pos[b, k, s, r] = 0.0
        return

    # pass 1: fingertip point in the root-body frame
    X = wp.transform_identity()
    for i in range(n):
        dof = chain_dof[s, i]
        q = 0.0
        if dof >= 0:
            q = joint_q[b, k, dof]
        X_j = _joint_motion(chain_type[s, i], chain_axis[s, i], q)
        X = X * chain_X_p[s, i] * X_j * wp.transform_inverse(chain_X_c[s, i])
    p = wp.transform_point(X, tip_offset[s])

    # pass 2: one Jacobian column per chain DOF
    X = wp.transform_identity()
    for i in range(n):
        dof = chain_dof[s, i]
        jtype = chain_type[s, i]
        axis = chain_axis[s, i]
        X_anchor = X * chain_X_p[s, i]  # joint frame (parent side) in the root-body frame
        q = 0.0
        if dof >= 0:
            q = joint_q[b, k, dof]
            a_w = wp.transform_vector(X_anchor, axis)
            col = wp.vec3(0.0)
            if jtype == JOINT_REVOLUTE:
                col = wp.cross(a_w, p - wp.transform_get_translation(X_anchor))
            if jtype == JOINT_PRISMATIC:
                col = a_w
            col = wp.transform_vector(X_wrist_root, col)
            for r in range(3):
                tip_jac[b, k, 3 * s + r, dof] = col[r]
        X = X_anchor * _joint_motion(jtype, axis, q) * wp.transform_inverse(chain_X_c[s, i])

    p_w = wp.transform_point(X_wrist_root, p)
    for r in range(3):
        tip_pos[b, k, s, r] = p_w[r]
