"""Per-control-step sensing: fingertip positions and Jacobians in the wrist frame, fingertip normal forces.

Both are Warp launches on preallocated buffers (no host sync), so they can sit inside the captured graph;
torch sees the results zero-copy through ``wp.to_torch``.
"""

from __future__ import annotations

import newton
import numpy as np
import torch
import warp as wp
from newton.sensors import SensorContact


@wp.kernel
def fingertip_kernel(
    jac: wp.array3d[float],  # [n_art, max_links*6, max_dofs] rows (v_com, ω) per link, world frame
    body_q: wp.array[wp.transform],
    body_com: wp.array[wp.vec3],
    tip_body: wp.array2d[int],  # [N, 5], -1 = empty slot
    tip_link: wp.array2d[int],  # [N, 5] link index inside the hand articulation
    tip_offset: wp.array[wp.vec3],  # [5] fingertip point in the tip-body frame [m]
    hand_art: wp.array[int],  # [N]
    wrist: wp.array[wp.transform],  # [N] world pose of the wrist frame
    pos: wp.array3d[float],  # out [N, 5, 3] m, wrist frame
    out_jac: wp.array4d[float],  # out [N, 5, 3, D] m/rad, wrist frame
):
    e, s, k = wp.tid()
    b = tip_body[e, s]
    if b < 0:
        for i in range(3):
            out_jac[e, s, i, k] = 0.0
            if k == 0:
                pos[e, s, i] = 0.0
        return
    X = body_q[b]
    p = wp.transform_point(X, tip_offset[s])
    r = p - wp.transform_point(X, body_com[b])
    row = tip_link[e, s] * 6
    a = hand_art[e]
    jv = wp.vec3(jac[a, row + 0, k], jac[a, row + 1, k], jac[a, row + 2, k])
    jw = wp.vec3(jac[a, row + 3, k], jac[a, row + 4, k], jac[a, row + 5, k])
    qw = wp.quat_inverse(wp.transform_get_rotation(wrist[e]))
    jp = wp.quat_rotate(qw, jv + wp.cross(jw, r))
    for i in range(3):
        out_jac[e, s, i, k] = jp[i]
    if k == 0:
        pw = wp.transform_point(wp.transform_inverse(wrist[e]), p)
        for i in range(3):
            pos[e, s, i] = pw[i]


class FingertipKinematics:
    """Fingertip points ``pos [N,5,3]`` and point Jacobians ``jac [N,5,3,D]``, wrist frame (torch views)."""

    def __init__(self, model, tip_body, tip_offset, hand_art, wrist_pose, num_dofs: int):
        dev = model.device
        n = tip_body.shape[0]
        starts = model.articulation_start.numpy()
        child = model.joint_child.numpy()
        body_to_link = {}
        for a in np.unique(hand_art):
            for j in range(int(starts[a]), int(starts[a + 1])):
                body_to_link[int(child[j])] = j - int(starts[a])
        tip_link = np.array([[body_to_link.get(int(b), 0) for b in row] for row in tip_body], dtype=np.int32)
        mask = np.zeros(model.articulation_count, dtype=bool)
        mask[hand_art] = True
        self._model = model
        self._mask = wp.array(mask, dtype=bool, device=dev)
        self._jac = wp.zeros(
            (
                model.articulation_count,
                model.max_joints_per_articulation * 6,
                model.max_dofs_per_articulation,
            ),
            dtype=float,
            device=dev,
        )
        self._S = wp.zeros(model.joint_dof_count, dtype=wp.spatial_vector, device=dev)
        self._tip_body = wp.array(tip_body.astype(np.int32), dtype=int, device=dev)
        self._tip_link = wp.array(tip_link, dtype=int, device=dev)
        self._tip_offset = wp.array(tip_offset.astype(np.float32), dtype=wp.vec3, device=dev)
        self._hand_art = wp.array(hand_art.astype(np.int32), dtype=int, device=dev)
        self._wrist = wp.array(wrist_pose.astype(np.float32), dtype=wp.transform, device=dev)
        self._pos = wp.zeros((n, 5, 3), dtype=float, device=dev)
        self._out = wp.zeros((n, 5, 3, num_dofs), dtype=float, device=dev)
        self.pos = wp.to_torch(self._pos)
        self.jac = wp.to_torch(self._out)
        self._dim = (n, 5, num_dofs)

    def update(self, state) -> None:
        """Recompute from ``state.body_q`` / ``state.joint_q`` (graph-capturable)."""
        newton.eval_jacobian(self._model, state, self._jac, self._S, mask=self._mask)
        wp.launch(
            fingertip_kernel,
            dim=self._dim,
            inputs=[
                self._jac,
                state.body_q,
                self._model.body_com,
                self._tip_body,
                self._tip_link,
                self._tip_offset,
                self._hand_art,
                self._wrist,
            ],
            outputs=[self._pos, self._out],
            device=self._model.device,
        )


class FingertipForces:
    """Summed normal force [N,5] N between each finger's tactile bodies and the object (SensorContact)."""

    def __init__(self, model, solver, contacts, tactile_bodies: list[list[int]], object_body: np.ndarray):
        n = len(tactile_bodies)
        sensing, slot = [], []
        for e, slots in enumerate(tactile_bodies):
            for s, bodies in enumerate(slots):
                for b in bodies:
                    sensing.append(int(b))
                    slot.append(e * 5 + s)
        if not sensing:
            raise ValueError("hand has no tactile bodies (HandSpec.tactile_bodies is empty)")
        self.sensor = SensorContact(
            model,
            sensing_bodies=sensing,
            counterpart_bodies=[int(b) for b in object_body],
            request_contact_attributes=False,
        )
        order = {b: i for i, b in enumerate(self.sensor.sensing_indices)}
        rows = [order[b] for b in sensing]
        self.observables = solver.observables(kinds=self.sensor.solver_observable_kinds, contacts=contacts)
        self._contacts = contacts
        dev = wp.device_to_torch(model.device)
        self._rows = torch.tensor(rows, dtype=torch.long, device=dev)
        self._slot = torch.tensor(slot, dtype=torch.long, device=dev)
        self._F = wp.to_torch(self.sensor.force_matrix)
        self._Ff = wp.to_torch(self.sensor.force_matrix_friction)
        self.normal = torch.zeros(n, 5, device=dev)  # [N,5] N

    def update_sensor(self, state) -> None:
        """Accumulate the solver's contact forces into the sensor (graph-capturable)."""
        self.sensor.update(state, self._contacts, observables=self.observables)

    def refresh(self) -> torch.Tensor:
        """Per-slot normal force [N,5] N from the last sensor update (torch, no host sync)."""
        fn = (self._F - self._Ff).norm(dim=-1).sum(-1)[self._rows]
        self.normal.zero_().view(-1).index_add_(0, self._slot, fn)
        return self.normal
