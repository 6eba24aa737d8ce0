"""Torch API over ``kernels/candidate_kinematics.py``: fingertip positions and Jacobians at candidate q.

The finger chains (root body -> fingertip body) are read once from the Newton model's joint tree
(``joint_parent/child``, ``joint_X_p/X_c``, ``joint_axis``, ``joint_type``, ``joint_qd_start``); afterwards a
call is a single kernel launch on the tensors' device, with outputs in preallocated buffers (CUDA-graph safe).

    kin = CandidateKinematics.from_spec(env.model, env.hand)
    p, J = kin(q_cand)     # q_cand [B,K,D] rad -> p [B,K,5,3] m, J [B,K,5,3,D] m/rad, both wrist frame
"""

from __future__ import annotations

from collections.abc import Sequence

import newton
import numpy as np
import torch
import warp as wp

from dexmani_warp.interop import check_shape, init_warp, warp_stream
from dexmani_warp.kernels import candidate_kinematics as ck

NUM_SLOTS = 5
_SUPPORTED = {int(newton.JointType.REVOLUTE), int(newton.JointType.PRISMATIC), int(newton.JointType.FIXED)}
assert int(newton.JointType.REVOLUTE) == ck.JOINT_REVOLUTE and int(newton.JointType.FIXED) == ck.JOINT_FIXED
assert int(newton.JointType.PRISMATIC) == ck.JOINT_PRISMATIC


def _find(labels: list[str], worlds, name: str, world: int, what: str) -> int:
    """Index of the entry labelled ``name`` (or ``.../name``) in ``world``, else in the global world -1."""
    return int(_find_all(labels, worlds, name, [world], what)[0])


def _find_all(labels: list[str], worlds, name: str, world_ids, what: str) -> np.ndarray:
    """``_find`` for many worlds at once [len(world_ids)]: one pass over the labels (not one per world)."""
    match = np.array([i for i, lab in enumerate(labels) if lab == name or lab.endswith("/" + name)], np.int64)
    w_of = np.asarray(worlds)[match] if len(match) else np.zeros(0, np.int64)
    out = []
    for world in world_ids:
        hit = -1
        for w in (int(world), -1):
            hits = match[w_of == w]
            if len(hits) == 1:
                hit = int(hits[0])
                break
        if hit < 0:
            raise ValueError(
                f"{what} {name!r}: found {len(match)} with that label, none unique in world {world} or -1"
            )
        out.append(hit)
    return np.array(out, np.int64)


def _find_body(model, name: str, world: int) -> int:
    return _find(model.body_label, model.body_world.numpy(), name, world, "body")


def find_body_per_world(model, name: str) -> np.ndarray:
    """Body index labelled ``name`` in each world [world_count] (one pass over the labels)."""
    worlds = range(int(model.world_count))
    return _find_all(model.body_label, model.body_world.numpy(), name, worlds, "body")


class CandidateKinematics:
    """Fingertip FK + position Jacobians of one hand for ``[B, K, D]`` joint configurations.

    Args:
        model: finalized ``newton.Model`` holding the hand (only its world-independent joint data is used).
        root_body: body index of the hand's root link (chains start below it).
        fingertip_bodies: 5 body indices (thumb..little), -1 for an empty slot.
        fingertip_offsets: ``[5,3]`` fingertip point in each fingertip body frame, m (None = body origin).
        dof_start: global index of the hand's first DOF; it owns ``[dof_start, dof_start + num_dofs)``.
        num_dofs: D.
        root_to_wrist: wrist-frame pose in the root-link frame ``(px,py,pz,qx,qy,qz,qw)``; None = identity.
    """

    def __init__(
        self,
        model,
        *,
        root_body: int,
        fingertip_bodies: Sequence[int],
        fingertip_offsets=None,
        dof_start: int,
        num_dofs: int,
        root_to_wrist: Sequence[float] | None = None,
    ):
        init_warp()
        if len(fingertip_bodies) != NUM_SLOTS:
            raise ValueError(
                f"fingertip_bodies: expected 5 entries (thumb..little), got {len(fingertip_bodies)}"
            )
        self.num_dofs = int(num_dofs)
        self.device = model.device
        parent, child = model.joint_parent.numpy(), model.joint_child.numpy()
        jtype, qd_start = model.joint_type.numpy(), model.joint_qd_start.numpy()
        X_p, X_c, axis = model.joint_X_p.numpy(), model.joint_X_c.numpy(), model.joint_axis.numpy()
        joint_of_child = {int(c): j for j, c in enumerate(child)}

        chains: list[list[int]] = []
        for s, tip in enumerate(fingertip_bodies):
            chain, body = [], int(tip)
            while tip >= 0 and body != root_body:
                if body not in joint_of_child or body < 0:
                    raise ValueError(f"fingertip_bodies[{s}]={tip}: body is not below root_body={root_body}")
                j = joint_of_child[body]
                if int(jtype[j]) not in _SUPPORTED:
                    raise ValueError(
                        f"joint {model.joint_label[j]!r}: type {int(jtype[j])} unsupported "
                        "(revolute, prismatic, fixed only)"
                    )
                chain.append(j)
                body = int(parent[j])
            chains.append(chain[::-1])
        L = max(1, max(len(c) for c in chains))

        c_len = np.zeros(NUM_SLOTS, np.int32)
        c_type = np.full((NUM_SLOTS, L), ck.JOINT_FIXED, np.int32)
        c_dof = np.full((NUM_SLOTS, L), -1, np.int32)
        c_Xp = np.tile(np.array([0, 0, 0, 0, 0, 0, 1], np.float32), (NUM_SLOTS, L, 1))
        c_Xc, c_axis = c_Xp.copy(), np.zeros((NUM_SLOTS, L, 3), np.float32)
        for s, chain in enumerate(chains):
            c_len[s] = len(chain)
            for i, j in enumerate(chain):
                c_type[s, i], c_Xp[s, i], c_Xc[s, i] = jtype[j], X_p[j], X_c[j]
                if int(jtype[j]) != ck.JOINT_FIXED:
                    dof = int(qd_start[j]) - dof_start
                    if not 0 <= dof < self.num_dofs:
                        raise ValueError(
                            f"joint {model.joint_label[j]!r}: DOF {qd_start[j]} outside the hand's "
                            f"[{dof_start}, {dof_start + self.num_dofs})"
                        )
                    c_dof[s, i], c_axis[s, i] = dof, axis[qd_start[j]]
        self.chain_joints = chains  # global joint indices per slot, root -> tip
        self.active_slots = torch.tensor(c_len > 0)

        off = np.zeros((NUM_SLOTS, 3), np.float32)
        if fingertip_offsets is not None:
            for s, o in enumerate(fingertip_offsets):
                if o is not None:
                    off[s] = np.asarray(o, np.float32)
        r2w = np.array([0, 0, 0, 0, 0, 0, 1] if root_to_wrist is None else root_to_wrist, np.float32)
        if r2w.shape != (7,):
            raise ValueError(f"root_to_wrist: expected 7 numbers (px,py,pz,qx,qy,qz,qw), got {r2w.shape}")
        self.X_wrist_root = wp.transform_inverse(
            wp.transform(wp.vec3(*r2w[:3]), wp.normalize(wp.quat(*r2w[3:])))
        )

        dev = self.device
        self._len = wp.array(c_len, dtype=int, device=dev)
        self._type = wp.array(c_type, dtype=int, device=dev)
        self._dof = wp.array(c_dof, dtype=int, device=dev)
        self._Xp = wp.array(c_Xp, dtype=wp.transform, device=dev)
        self._Xc = wp.array(c_Xc, dtype=wp.transform, device=dev)
        self._axis = wp.array(c_axis, dtype=wp.vec3, device=dev)
        self._off = wp.array(off, dtype=wp.vec3, device=dev)
        self._buf: dict[tuple, tuple[torch.Tensor, torch.Tensor]] = {}

    @classmethod
    def from_spec(cls, model, spec, world: int = 0) -> CandidateKinematics:
        """Build from a ``HandSpec`` (names looked up in ``model`` for ``world``)."""
        root = _find_body(model, spec.root_body, world)
        tips = [-1 if n is None else _find_body(model, n, world) for n in spec.fingertip_bodies]
        j0 = _find(model.joint_label, model.joint_world.numpy(), spec.joint_names[0], world, "joint")
        dof_start = int(model.joint_qd_start.numpy()[j0])
        return cls(
            model,
            root_body=root,
            fingertip_bodies=tips,
            fingertip_offsets=spec.fingertip_offsets,
            dof_start=dof_start,
            num_dofs=spec.num_dofs,
            root_to_wrist=spec.root_to_wrist,
        )

    @classmethod
    def from_instance(cls, model, inst) -> CandidateKinematics:
        """Build from the ``HandInstance`` that ``dexmani_warp.hands.add_hand`` returned (builder indices)."""
        s = inst.spec
        return cls(model, root_body=inst.root_body, fingertip_bodies=list(inst.fingertip_body),
                   fingertip_offsets=s.fingertip_offsets, dof_start=inst.dof_offset, num_dofs=s.num_dofs,
                   root_to_wrist=s.root_to_wrist)  # fmt: skip

    def __call__(self, q: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``q [B,K,D]`` (or ``[B,D]``, treated as K=1) -> ``(p [B,K,5,3], J [B,K,5,3,D])`` wrist frame.

        Outputs live in buffers reused across calls of the same shape: clone them to keep a copy.
        """
        squeeze = q.dim() == 2
        q = q.unsqueeze(1) if squeeze else q
        check_shape(q, "q", [None, None, self.num_dofs])
        q = q.to(torch.float32).contiguous()
        if str(wp.device_from_torch(q.device)) != str(wp.get_device(self.device)):
            raise ValueError(f"q: is on {q.device} but the Newton model is on {self.device}")
        B, K, D = q.shape
        key = (B, K, q.device)
        if key not in self._buf:
            self._buf[key] = (
                torch.empty(B, K, NUM_SLOTS, 3, device=q.device),
                torch.empty(B, K, NUM_SLOTS, 3, D, device=q.device),
            )
        p, J = self._buf[key]
        stream = warp_stream(q.device)  # one shared wrapper per torch stream (None on CPU)
        wp.launch(
            ck.candidate_fingertip_kinematics,
            dim=(B, K, NUM_SLOTS),
            inputs=[
                wp.from_torch(q),
                self._len,
                self._type,
                self._dof,
                self._Xp,
                self._Xc,
                self._axis,
                self._off,
                self.X_wrist_root,
            ],
            outputs=[wp.from_torch(p), wp.from_torch(J.view(B, K, 3 * NUM_SLOTS, D))],
            device=str(wp.device_from_torch(q.device)),
            stream=stream,
        )
        return (p[:, 0], J[:, 0]) if squeeze else (p, J)
