"""Read a URDF into a small typed robot description (links, colliders, joints) for the USD writer.

Parsing is done by yourdfpy. The ``<capsule radius= height=>`` extension that Newton's and MuJoCo's URDF
importers accept (height = distance between the cap centres, axis +z) is not known to yourdfpy, so capsules
are swapped for cylinders before parsing and restored afterwards. Every error is a `ConversionError` that
names the file and the element.
"""

from __future__ import annotations

import io
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import numpy as np

JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed")


class ConversionError(ValueError):
    """A URDF that cannot be converted; the message names the file and the offending element."""


@dataclass(frozen=True)
class Collider:
    """One collision geometry in its link frame. ``kind`` in box/sphere/cylinder/capsule/mesh.

    ``size``: box full extents [3] m; sphere (r,); cylinder/capsule (r, length) along +z (capsule length
    between cap centres); mesh: the per-axis scale [3]. ``mesh_path`` is the resolved file for meshes.
    """

    kind: str
    origin: np.ndarray  # [4, 4] link frame <- geometry frame
    size: tuple[float, ...]
    mesh_path: str | None = None


@dataclass(frozen=True)
class Inertial:
    """Mass [kg], centre of mass [3] m and inertia tensor [3, 3] kg·m² about the COM in the link frame."""

    mass: float
    com: np.ndarray
    inertia: np.ndarray


@dataclass
class Link:
    name: str
    inertial: Inertial | None
    colliders: list[Collider] = field(default_factory=list)


@dataclass
class Joint:
    """A URDF joint; ``origin`` [4, 4] parent link <- joint frame, ``axis`` [3] unit in the joint frame."""

    name: str
    type: str
    parent: str
    child: str
    origin: np.ndarray
    axis: np.ndarray
    lower: float
    upper: float
    effort: float
    velocity: float
    mimic: tuple[str, float, float] | None = None  # (leader, multiplier, offset)


@dataclass
class Robot:
    name: str
    path: str
    links: dict[str, Link]
    joints: list[Joint]  # depth-first from the root, children in file order (Newton's URDF "dfs" order)
    root: str
    skipped: list[str] = field(default_factory=list)  # collision meshes dropped (missing files)

    def joint(self, name: str) -> Joint:
        for j in self.joints:
            if j.name == name:
                return j
        raise KeyError(name)

    def link_poses(self, q: dict[str, float] | None = None) -> dict[str, np.ndarray]:
        """World (= root-frame) poses [4, 4] of every link at joint positions ``q`` (default all zero)."""
        q = q or {}
        poses = {self.root: np.eye(4)}
        for j in self.joints:
            T = poses[j.parent] @ j.origin @ _joint_motion(j, q.get(j.name, 0.0))
            poses[j.child] = T
        return poses


def _joint_motion(j: Joint, q: float) -> np.ndarray:
    T = np.eye(4)
    if j.type in ("revolute", "continuous"):
        from scipy.spatial.transform import Rotation

        T[:3, :3] = Rotation.from_rotvec(j.axis * q).as_matrix()
    elif j.type == "prismatic":
        T[:3, 3] = j.axis * q
    return T


def resolve_mesh(filename: str, urdf_path: str, package_dirs: dict[str, str] | None = None) -> str:
    """Resolve a URDF mesh filename (``package://pkg/rel``, ``file://abs``, absolute or URDF-relative)."""
    base = os.path.dirname(os.path.abspath(urdf_path))
    if filename.startswith("file://"):
        return filename[len("file://") :]
    if filename.startswith("package://"):
        pkg, _, rel = filename[len("package://") :].partition("/")
        candidates = []
        if package_dirs and pkg in package_dirs:
            candidates.append(os.path.join(package_dirs[pkg], rel))
        d = base
        while True:  # a folder named like the package above the URDF, or the URDF folder itself
            if os.path.basename(d) == pkg:
                candidates.append(os.path.join(d, rel))
            candidates.append(os.path.join(d, pkg, rel))
            parent = os.path.dirname(d)
            if parent == d:
                break
            d = parent
        candidates.append(os.path.join(base, rel))
        for c in candidates:
            if os.path.isfile(c):
                return c
        return candidates[0]
    return filename if os.path.isabs(filename) else os.path.join(base, filename)


def _swap_capsules(root: ET.Element, path: str) -> set[tuple[str, int]]:
    """Replace ``<capsule>`` geometry by ``<cylinder>``; return the swapped (link, collision index) pairs."""
    swapped = set()
    for link in root.findall("link"):
        for kind in ("collision", "visual"):
            for i, c in enumerate(link.findall(kind)):
                geo = c.find("geometry")
                cap = geo.find("capsule") if geo is not None else None
                if cap is None:
                    continue
                if cap.get("radius") is None or cap.get("height") is None:
                    raise ConversionError(
                        f"{path}: link '{link.get('name')}' {kind} {i}: <capsule> needs radius and height"
                    )
                cap.tag, cap.attrib = "cylinder", {"radius": cap.get("radius"), "length": cap.get("height")}
                if kind == "collision":
                    swapped.add((link.get("name"), i))
    return swapped


def read_urdf(
    path: str, package_dirs: dict[str, str] | None = None, *, skip_missing_meshes: bool = False
) -> Robot:
    """Parse ``path`` into a `Robot` (joints in depth-first order); raise `ConversionError` on bad input.

    ``skip_missing_meshes`` drops collision meshes whose file is missing (listed in ``Robot.skipped``)
    instead of failing, as Newton's own URDF importer does.
    """
    import yourdfpy

    if not os.path.isfile(path):
        raise ConversionError(f"{path}: URDF file not found")
    try:
        tree = ET.parse(path)
    except ET.ParseError as e:
        raise ConversionError(f"{path}: malformed XML ({e})") from e
    xml_root = tree.getroot()
    if xml_root.tag != "robot":
        raise ConversionError(f"{path}: root element is <{xml_root.tag}>, expected <robot>")
    for j in xml_root.findall("joint"):
        if j.get("type") not in JOINT_TYPES:
            raise ConversionError(
                f"{path}: joint '{j.get('name')}' has type '{j.get('type')}', which the converter cannot "
                f"express as a UsdPhysics joint (supported: {', '.join(JOINT_TYPES)})"
            )
        for tag in ("parent", "child"):
            if j.find(tag) is None or not j.find(tag).get("link"):
                raise ConversionError(f"{path}: joint '{j.get('name')}' has no <{tag} link=...>")
    capsules = _swap_capsules(xml_root, path)
    buf = io.BytesIO()
    tree.write(buf)
    buf.seek(0)
    try:
        u = yourdfpy.URDF.load(
            buf, build_scene_graph=False, load_meshes=False, mesh_dir=os.path.dirname(os.path.abspath(path))
        )
    except Exception as e:  # yourdfpy raises plain ValueError/KeyError on bad structure
        raise ConversionError(f"{path}: invalid URDF ({type(e).__name__}: {e})") from e
    robot = u.robot

    links: dict[str, Link] = {}
    skipped: list[str] = []
    for link in robot.links:
        inertial = None
        if link.inertial is not None and link.inertial.mass is not None:
            T = link.inertial.origin if link.inertial.origin is not None else np.eye(4)
            R = T[:3, :3]
            inertia = link.inertial.inertia if link.inertial.inertia is not None else np.zeros((3, 3))
            inertial = Inertial(float(link.inertial.mass), T[:3, 3].copy(), R @ np.asarray(inertia) @ R.T)
        cols = []
        for i, c in enumerate(link.collisions):
            T = c.origin if c.origin is not None else np.eye(4)
            g = c.geometry
            if g.box is not None:
                cols.append(Collider("box", T, tuple(float(v) for v in g.box.size)))
            elif g.sphere is not None:
                cols.append(Collider("sphere", T, (float(g.sphere.radius),)))
            elif g.cylinder is not None:
                kind = "capsule" if (link.name, i) in capsules else "cylinder"
                cols.append(Collider(kind, T, (float(g.cylinder.radius), float(g.cylinder.length))))
            elif g.mesh is not None:
                mp = resolve_mesh(g.mesh.filename, path, package_dirs)
                if not os.path.isfile(mp) and skip_missing_meshes:
                    skipped.append(f"link '{link.name}' collision {i}: mesh '{g.mesh.filename}' not found")
                    continue
                if not os.path.isfile(mp):
                    raise ConversionError(
                        f"{path}: link '{link.name}' collision {i}: mesh '{g.mesh.filename}' not found "
                        f"(looked at {mp})"
                    )
                scale = g.mesh.scale if g.mesh.scale is not None else 1.0
                scale = tuple(float(s) for s in np.broadcast_to(np.asarray(scale, dtype=float), (3,)))
                cols.append(Collider("mesh", T, scale, mp))
        if link.name in links:
            raise ConversionError(f"{path}: link '{link.name}' is defined twice")
        links[link.name] = Link(link.name, inertial, cols)

    joints_in_file = []
    for j in robot.joints:
        for end in (j.parent, j.child):
            if end not in links:
                raise ConversionError(f"{path}: joint '{j.name}' refers to unknown link '{end}'")
        axis = np.asarray(j.axis if j.axis is not None else (1.0, 0.0, 0.0), dtype=float)
        if j.type != "fixed" and np.linalg.norm(axis) < 1e-9:
            raise ConversionError(f"{path}: joint '{j.name}' has a zero axis")
        axis = axis / max(np.linalg.norm(axis), 1e-12)
        lim = j.limit
        lower = float(lim.lower) if lim is not None and lim.lower is not None else -np.inf
        upper = float(lim.upper) if lim is not None and lim.upper is not None else np.inf
        if j.type == "continuous":
            lower, upper = -np.inf, np.inf
        elif j.type in ("revolute", "prismatic") and not (np.isfinite(lower) and np.isfinite(upper)):
            raise ConversionError(f"{path}: joint '{j.name}' ({j.type}) needs <limit lower= upper=>")
        if lower > upper:
            raise ConversionError(f"{path}: joint '{j.name}' has lower limit {lower} > upper {upper}")
        effort = float(lim.effort) if lim is not None and lim.effort is not None else np.inf
        velocity = float(lim.velocity) if lim is not None and lim.velocity is not None else np.inf
        mimic = None
        if j.mimic is not None:
            mimic = (j.mimic.joint, float(j.mimic.multiplier or 1.0), float(j.mimic.offset or 0.0))
        origin = j.origin if j.origin is not None else np.eye(4)
        joints_in_file.append(
            Joint(j.name, j.type, j.parent, j.child, origin, axis, lower, upper, effort, velocity, mimic)
        )

    names = [j.name for j in joints_in_file]
    for j in joints_in_file:
        if names.count(j.name) > 1:
            raise ConversionError(f"{path}: joint '{j.name}' is defined twice")
        if j.mimic is not None and j.mimic[0] not in names:
            raise ConversionError(f"{path}: joint '{j.name}' mimics unknown joint '{j.mimic[0]}'")
    children = [j.child for j in joints_in_file]
    for c in set(children):
        if children.count(c) > 1:
            raise ConversionError(f"{path}: link '{c}' is the child of more than one joint (closed loop)")
    roots = [name for name in links if name not in children]
    if len(roots) != 1:
        raise ConversionError(f"{path}: expected exactly one root link, found {sorted(roots)}")

    ordered: list[Joint] = []

    def visit(link: str) -> None:
        for j in joints_in_file:  # file order breaks ties, as Newton's topological_sort does
            if j.parent == link:
                ordered.append(j)
                visit(j.child)

    visit(roots[0])
    if len(ordered) != len(joints_in_file):
        raise ConversionError(f"{path}: the joint graph is not a tree rooted at '{roots[0]}'")
    return Robot(robot.name, os.path.abspath(path), links, ordered, roots[0], skipped)
