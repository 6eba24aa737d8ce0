"""RGB rendering of a recording: a Warp ray caster over the hand as capsules plus the object's primitives.

Why not Newton's SensorCamera: it renders a finalized Newton model, so each recording would need a model whose
bodies are re-posed every frame; here every (frame, pixel) is one independent thread with analytic ray
intersections (capsule, elliptic cylinder, convex prism, ellipsoid), which batches all frames of a recording
in one launch and runs on the Warp CPU device too. Lambert shading, fixed light, grey table background.
"""

from __future__ import annotations

import numpy as np
import warp as wp
from scipy.spatial.transform import Rotation

from dexmani_warp.interop import init_warp

from .kinematics import HandModel, hand_capsules, to_wrist
from .shapes import ObjectSpec

MAX_PLANES = 64
# primitive kinds in the kernel
_CYL, _PRISM, _ELL, _CAPS = 0, 1, 2, 3


@wp.func
def _ray_capsule(ro: wp.vec3, rd: wp.vec3, pa: wp.vec3, pb: wp.vec3, r: float) -> float:
    ba = pb - pa
    oa = ro - pa
    baba = wp.dot(ba, ba)
    bard = wp.dot(ba, rd)
    baoa = wp.dot(ba, oa)
    rdoa = wp.dot(rd, oa)
    oaoa = wp.dot(oa, oa)
    a = baba - bard * bard
    b = baba * rdoa - baoa * bard
    c = baba * oaoa - baoa * baoa - r * r * baba
    h = b * b - a * c
    t = wp.float32(-1.0)
    if h >= 0.0 and a > 1e-12:
        t = (-b - wp.sqrt(h)) / a
        y = baoa + t * bard
        if y <= 0.0 or y >= baba:
            oc = oa
            if y >= baba:
                oc = ro - pb
            b2 = wp.dot(rd, oc)
            c2 = wp.dot(oc, oc) - r * r
            h2 = b2 * b2 - c2
            t = wp.float32(-1.0)
            if h2 > 0.0:
                t = -b2 - wp.sqrt(h2)
    return t


@wp.func
def _capsule_normal(p: wp.vec3, pa: wp.vec3, pb: wp.vec3) -> wp.vec3:
    ba = pb - pa
    s = wp.clamp(wp.dot(p - pa, ba) / wp.dot(ba, ba), 0.0, 1.0)
    return wp.normalize(p - (pa + s * ba))


@wp.kernel
def render_kernel(
    cam_pos: wp.vec3,
    cam_rot: wp.mat33,  # columns: camera x (right), y (down), z (forward) in world
    focal: float,
    caps: wp.array3d(dtype=wp.vec3),  # [F, C, 2]
    caps_r: wp.array(dtype=float),  # [C]
    prim_kind: wp.array(dtype=int),  # [P]
    prim_frame: wp.array(dtype=int),  # [P] 0 = rotating object frame, 1 = static frame
    prim_par: wp.array2d(dtype=float),  # [P, 8]
    prim_col: wp.array(dtype=wp.vec3),  # [P]
    planes: wp.array2d(dtype=wp.vec3),  # [P, MAX_PLANES] (nx, ny, d)
    n_planes: wp.array(dtype=int),  # [P]
    frames: wp.array2d(dtype=wp.transform),  # [F, 2] object / static frame in world
    out: wp.array4d(dtype=wp.uint8),  # [F, S, S, 3]
):
    f, i, j = wp.tid()
    S = out.shape[1]
    u = (float(j) + 0.5 - 0.5 * float(S)) / focal
    v = (float(i) + 0.5 - 0.5 * float(S)) / focal
    rd = wp.normalize(cam_rot * wp.vec3(u, v, 1.0))
    ro = cam_pos
    best = wp.float32(1e9)
    nrm = wp.vec3(0.0, 0.0, 1.0)
    col = wp.vec3(0.0, 0.0, 0.0)
    for ci in range(caps.shape[1]):
        pa = caps[f, ci, 0]
        pb = caps[f, ci, 1]
        t = _ray_capsule(ro, rd, pa, pb, caps_r[ci])
        if t > 0.0 and t < best:
            best = t
            nrm = _capsule_normal(ro + t * rd, pa, pb)
            col = wp.vec3(0.86, 0.67, 0.55)  # skin
    for k in range(prim_kind.shape[0]):
        X = frames[f, prim_frame[k]]
        lo = wp.transform_point(wp.transform_inverse(X), ro)
        ld = wp.transform_vector(wp.transform_inverse(X), rd)
        kind = prim_kind[k]
        t = wp.float32(-1.0)
        ln = wp.vec3(0.0, 0.0, 1.0)
        if kind == 3:
            pa = wp.vec3(prim_par[k, 0], prim_par[k, 1], prim_par[k, 2])
            pb = wp.vec3(prim_par[k, 3], prim_par[k, 4], prim_par[k, 5])
            t = _ray_capsule(lo, ld, pa, pb, prim_par[k, 6])
            if t > 0.0:
                ln = _capsule_normal(lo + t * ld, pa, pb)
        elif kind == 2:  # ellipsoid (a, b, c, zc)
            sc = wp.vec3(prim_par[k, 0], prim_par[k, 1], prim_par[k, 2])
            o2 = wp.cw_div(lo - wp.vec3(0.0, 0.0, prim_par[k, 3]), sc)
            d2 = wp.cw_div(ld, sc)
            a = wp.dot(d2, d2)
            b = wp.dot(o2, d2)
            c = wp.dot(o2, o2) - 1.0
            h = b * b - a * c
            if h > 0.0:
                t = (-b - wp.sqrt(h)) / a
                q = o2 + t * d2
                ln = wp.normalize(wp.cw_div(q, sc))
        else:  # extrusion of an ellipse (kind 0: a, b) or a convex polygon (kind 1) between z0 and z1
            z0 = prim_par[k, 2]
            z1 = prim_par[k, 3]
            tn = wp.float32(-1e9)
            tf = wp.float32(1e9)
            nn = wp.vec3(0.0, 0.0, 1.0)
            ok = True
            if wp.abs(ld[2]) > 1e-9:
                ta = (z0 - lo[2]) / ld[2]
                tb = (z1 - lo[2]) / ld[2]
                if ta > tb:
                    tmp = ta
                    ta = tb
                    tb = tmp
                if ta > tn:
                    tn = ta
                    nn = wp.vec3(0.0, 0.0, -wp.sign(ld[2]))
                tf = wp.min(tf, tb)
            elif lo[2] < z0 or lo[2] > z1:
                ok = False
            if kind == 0:
                ea = prim_par[k, 0]
                eb = prim_par[k, 1]
                ox = lo[0] / ea
                oy = lo[1] / eb
                dx = ld[0] / ea
                dy = ld[1] / eb
                a = dx * dx + dy * dy
                b = ox * dx + oy * dy
                c = ox * ox + oy * oy - 1.0
                h = b * b - a * c
                if h <= 0.0 or a < 1e-12:
                    ok = False
                else:
                    ta = (-b - wp.sqrt(h)) / a
                    tb = (-b + wp.sqrt(h)) / a
                    if ta > tn:
                        tn = ta
                        px = lo[0] + ta * ld[0]
                        py = lo[1] + ta * ld[1]
                        nn = wp.normalize(wp.vec3(px / (ea * ea), py / (eb * eb), 0.0))
                    tf = wp.min(tf, tb)
            else:
                for mi in range(n_planes[k]):
                    pl = planes[k, mi]
                    den = pl[0] * ld[0] + pl[1] * ld[1]
                    dist = pl[2] - (pl[0] * lo[0] + pl[1] * lo[1])
                    if wp.abs(den) < 1e-12:
                        if dist < 0.0:
                            ok = False
                    else:
                        tp = dist / den
                        if den < 0.0:
                            if tp > tn:
                                tn = tp
                                nn = wp.vec3(pl[0], pl[1], 0.0)
                        else:
                            tf = wp.min(tf, tp)
            if ok and tn <= tf and tn > 0.0:
                t = tn
                ln = nn
        if t > 0.0 and t < best:
            best = t
            nrm = wp.transform_vector(X, ln)
            col = prim_col[k]
    light = wp.normalize(wp.vec3(0.3, -0.4, 1.0))
    rgb = wp.vec3(0.0, 0.0, 0.0)
    if best < 1e8:
        if wp.dot(nrm, rd) > 0.0:
            nrm = -nrm
        shade = 0.35 + 0.65 * wp.max(wp.dot(nrm, light), 0.0)
        rgb = col * shade
    else:
        g = 0.45 + 0.25 * (float(i) / float(S))
        rgb = wp.vec3(g, g, g * 1.05)
    for ch in range(3):
        out[f, i, j, ch] = wp.uint8(wp.clamp(rgb[ch] * 255.0, 0.0, 255.0))


def _primitives(spec: ObjectSpec):
    kinds, frames, pars, cols, planes, nplanes = [], [], [], [], [], []
    for frame, parts in ((0, spec.parts), (1, spec.static)):
        for part in parts:
            par, pl, npl = np.zeros(8), np.zeros((MAX_PLANES, 3)), 0
            if part[0] == "extrude":
                sh = part[1]
                par[2:4] = part[2], part[3]
                if sh[0] in ("circle", "ellipse"):
                    kind = _CYL
                    par[0], par[1] = (sh[1], sh[1]) if sh[0] == "circle" else (sh[1], sh[2])
                else:
                    kind = _PRISM
                    v = np.asarray(sh[1], np.float64)
                    e = np.roll(v, -1, 0) - v
                    n = np.stack([e[:, 1], -e[:, 0]], 1) / np.linalg.norm(e, axis=1, keepdims=True)
                    if len(v) > MAX_PLANES:
                        raise ValueError(f"object {spec.name}: polygon with {len(v)} > {MAX_PLANES} sides")
                    npl = len(v)
                    pl[:npl, :2], pl[:npl, 2] = n, np.sum(n * v, 1)
            elif part[0] == "ellipsoid":
                kind = _ELL
                par[:3], par[3] = part[1], part[2]
            elif part[0] == "capsule":
                kind = _CAPS
                par[:3], par[3:6], par[6] = part[1], part[2], part[3]
            else:
                raise ValueError(f"object {spec.name}: unknown part {part[0]!r}")
            kinds.append(kind)
            frames.append(frame)
            pars.append(par)
            cols.append(np.asarray(spec.color) * (0.8 if frame else 1.0))
            planes.append(pl)
            nplanes.append(npl)
    return kinds, frames, np.array(pars), np.array(cols), np.array(planes), nplanes


def camera_pose(wrist_pose0: np.ndarray, view: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Fixed world camera for a recording, placed from the first wrist pose: (position [3], R [3,3] columns
    right/down/forward). view 0 = side view of the palm and object, 1 = view from below the object."""
    p = wrist_pose0[:3]
    R = Rotation.from_quat(wrist_pose0[3:]).as_matrix()
    target = p + R @ np.array([0.07, 0.0, 0.05])
    eye_local = np.array([0.06, -0.21, 0.1]) if view == 0 else np.array([0.16, 0.02, 0.24])
    eye = p + R @ eye_local
    fwd = (target - eye) / np.linalg.norm(target - eye)
    up = -R[:, 2] if view == 0 else R[:, 0]
    right = np.cross(fwd, up)
    right /= np.linalg.norm(right)
    down = np.cross(fwd, right)
    return eye, np.stack([right, down, fwd], 1)


def render_recording(
    keypoints: np.ndarray,
    model: HandModel | None,
    spec: ObjectSpec,
    object_pose: np.ndarray,
    wrist_pose: np.ndarray,
    image_size: int = 64,
    *,
    cameras: int = 1,
    fov_deg: float = 50.0,
    device: str = "cpu",
) -> dict[str, np.ndarray]:
    """Render world keypoints [T,21,3] m + object poses [T,7] -> {"cam0": [T,S,S,3] uint8, ...}.

    ``model`` gives the capsule radii (None: estimated from the keypoints' hand breadth).
    """
    init_warp()
    kp = np.asarray(keypoints, np.float64)
    T = kp.shape[0]
    if model is None:
        kw = to_wrist(kp[:1])[0]
        model = HandModel.from_size(0.19, float(np.clip(np.linalg.norm(kw[5] - kw[17]) / 0.305, 0.06, 0.11)))
    seg, rad, _ = hand_capsules(kp, model.radii, model.palm_radius)
    kinds, frames, pars, cols, planes, nplanes = _primitives(spec)
    Rw = Rotation.from_quat(wrist_pose[:, 3:])
    R_obj = Rotation.from_quat(object_pose[:, 3:])
    theta = np.unwrap((Rw.inv() * R_obj).as_rotvec()[:, 2])
    R_static = R_obj * Rotation.from_euler("z", -theta[:, None])
    xf = np.zeros((T, 2, 7), np.float32)
    xf[:, :, :3] = object_pose[:, None, :3]
    xf[:, 0, 3:], xf[:, 1, 3:] = R_obj.as_quat(), R_static.as_quat()
    S = int(image_size)
    focal = 0.5 * S / np.tan(np.radians(fov_deg) / 2)
    arr = dict(
        caps=wp.array(seg.astype(np.float32), dtype=wp.vec3, device=device),
        caps_r=wp.array(rad.astype(np.float32), dtype=float, device=device),
        prim_kind=wp.array(np.array(kinds, np.int32), dtype=int, device=device),
        prim_frame=wp.array(np.array(frames, np.int32), dtype=int, device=device),
        prim_par=wp.array(pars.astype(np.float32), dtype=float, device=device),
        prim_col=wp.array(cols.astype(np.float32), dtype=wp.vec3, device=device),
        planes=wp.array(planes.astype(np.float32), dtype=wp.vec3, device=device),
        n_planes=wp.array(np.array(nplanes, np.int32), dtype=int, device=device),
        frames=wp.array(xf, dtype=wp.transform, device=device),
    )
    out = {}
    for view in range(cameras):
        eye, Rc = camera_pose(np.asarray(wrist_pose[0], np.float64), view)
        img = wp.zeros((T, S, S, 3), dtype=wp.uint8, device=device)
        wp.launch(
            render_kernel,
            dim=(T, S, S),
            inputs=[wp.vec3(*eye), wp.mat33(*Rc.astype(np.float32).ravel()), float(focal), *arr.values()],
            outputs=[img],
            device=device,
        )
        out[f"cam{view}"] = img.numpy()
    return out
