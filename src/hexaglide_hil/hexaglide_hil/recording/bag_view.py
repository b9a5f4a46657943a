"""``bag_view``: the robot as a bag shows it to RViz / Foxglove, rendered headless from its TF and URDF.

    bag_view BAG [--time S] [--out robot.png] [--fixed-frame hexaglide_base]

Reads ``robot_description`` (std_msgs/String; any topic of that name), ``/tf_static`` and ``/tf``
(tf2_msgs/TFMessage) and ``joint_states`` from the bag, checks the TF tree (:func:`tf_tree`: every frame must
connect to the fixed frame), composes each link's pose at bag time ``--time`` (seconds from the start; the newest
transform at or before it, as a viewer does) and draws the URDF's box / cylinder / sphere visuals with their
colors (matplotlib, no display). Foxglove itself cannot run on these machines; this is what its 3D panel draws
from the same topics (docs/ros_interfaces.md, "Foxglove").
"""
from __future__ import annotations

import argparse
import math
import sys
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

import numpy as np

from .bagread import open_bag
from .bagio import BagError
from hexaglide_kinematics.rotations import quat_to_matrix

from .session_data import _deserializer

FIXED_FRAME = "hexaglide_base"


@dataclass
class BagTf:
    """What a TF viewer gets from a bag: the description, the static and timed transforms, the joint states."""

    description: str = ""
    description_topic: str = ""
    static: dict[str, tuple[str, np.ndarray]] = field(default_factory=dict)        # child -> (parent, 4x4)
    timed: dict[str, list[tuple[int, str, np.ndarray]]] = field(default_factory=dict)   # child -> [(t_ns, parent, T)]
    joint_states: int = 0
    t0_ns: int = 0
    t1_ns: int = 0


def _mat(tr: Any) -> np.ndarray:
    T = np.eye(4)
    q = tr.rotation
    T[:3, :3] = quat_to_matrix(np.array([q.x, q.y, q.z, q.w]))
    T[:3, 3] = [tr.translation.x, tr.translation.y, tr.translation.z]
    return T


def read_bag_tf(bag: str | Path) -> BagTf:
    """The TF topics, robot_description and the joint_states count of a bag."""
    reader = open_bag(bag)
    out = BagTf(t0_ns=reader.start_time, t1_ns=reader.end_time)
    try:
        conns = [c for c in reader.connections
                 if c.topic in ("/tf", "/tf_static") or c.topic.endswith("robot_description")
                 or c.topic.endswith("joint_states")]
        deser = _deserializer(reader)
        for conn, log_ns, raw in reader.messages(connections=conns):
            if conn.topic.endswith("joint_states"):
                out.joint_states += 1
                continue
            msg = deser(raw, conn.msgtype)
            if conn.topic.endswith("robot_description"):
                out.description = out.description or msg.data
                out.description_topic = out.description_topic or conn.topic
                continue
            for t in msg.transforms:
                T = _mat(t.transform)
                if conn.topic == "/tf_static":
                    out.static[t.child_frame_id] = (t.header.frame_id, T)
                else:
                    st = t.header.stamp.sec * 1_000_000_000 + t.header.stamp.nanosec
                    out.timed.setdefault(t.child_frame_id, []).append((st or log_ns, t.header.frame_id, T))
    finally:
        reader.close()
    for v in out.timed.values():
        v.sort(key=lambda x: x[0])
    return out


def tf_tree(tf: BagTf) -> dict[str, str]:
    """child -> parent of every frame in the bag (static and timed; one parent each, as tf2 requires)."""
    parents = {c: p for c, (p, _) in tf.static.items()}
    for c, rows in tf.timed.items():
        ps = {p for _, p, _ in rows}
        if len(ps) > 1 or (c in parents and parents[c] not in ps):
            raise ValueError(f"frame {c!r} has several parents: {sorted(ps | {parents.get(c, '')} - {''})}")
        parents[c] = rows[0][1]
    return parents


def unconnected(parents: dict[str, str], root: str = FIXED_FRAME) -> list[str]:
    """Frames whose chain of parents does not end at ``root`` (or loops)."""
    bad = []
    for f in set(parents) | set(parents.values()):
        seen, cur = set(), f
        while cur != root and cur in parents and cur not in seen:
            seen.add(cur)
            cur = parents[cur]
        if cur != root:
            bad.append(f)
    return sorted(bad)


def poses_at(tf: BagTf, t_ns: int, root: str = FIXED_FRAME) -> dict[str, np.ndarray]:
    """4x4 pose in ``root`` of every frame at bag time ``t_ns`` (newest transform at or before it)."""
    local: dict[str, tuple[str, np.ndarray]] = dict(tf.static)
    for c, rows in tf.timed.items():
        ts = [r[0] for r in rows]
        k = max(0, int(np.searchsorted(ts, t_ns, side="right")) - 1)
        local[c] = (rows[k][1], rows[k][2])
    out = {root: np.eye(4)}

    def get(f: str, depth: int = 0) -> Optional[np.ndarray]:
        if f in out:
            return out[f]
        if f not in local or depth > 64:
            return None
        parent, T = local[f]
        P = get(parent, depth + 1)
        if P is None:
            return None
        out[f] = P @ T
        return out[f]
    for f in list(local):
        get(f)
    return out


# ---------------------------------------------------------------------------------------------------------------
# drawing
# ---------------------------------------------------------------------------------------------------------------
def _origin(el: Optional[ET.Element]) -> np.ndarray:
    from hexaglide_kinematics import rotations as rot

    T = np.eye(4)
    if el is not None:
        T[:3, 3] = [float(v) for v in el.get("xyz", "0 0 0").split()]
        T[:3, :3] = rot.rpy_to_matrix(np.array([float(v) for v in el.get("rpy", "0 0 0").split()]))
    return T


def _surfaces(geom: ET.Element) -> list[np.ndarray]:
    """Quads (k, 4, 3) of a URDF primitive in its own frame."""
    box, cyl, sph = geom.find("box"), geom.find("cylinder"), geom.find("sphere")
    if box is not None:
        sx, sy, sz = (0.5 * float(v) for v in box.get("size").split())
        c = np.array([[x, y, z] for x in (-sx, sx) for y in (-sy, sy) for z in (-sz, sz)])
        faces = [[0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 3, 7, 6], [0, 2, 6, 4], [1, 3, 7, 5]]
        return [c[f] for f in faces]
    if cyl is not None:
        r, h = float(cyl.get("radius")), float(cyl.get("length"))
        a = np.linspace(0, 2 * math.pi, 17)
        ring = np.stack([r * np.cos(a), r * np.sin(a)], -1)
        return [np.array([[*ring[i], -h / 2], [*ring[i + 1], -h / 2], [*ring[i + 1], h / 2], [*ring[i], h / 2]])
                for i in range(16)]
    if sph is not None:
        r = float(sph.get("radius"))
        u, v = np.meshgrid(np.linspace(0, 2 * math.pi, 9), np.linspace(0, math.pi, 6))
        P = np.stack([r * np.cos(u) * np.sin(v), r * np.sin(u) * np.sin(v), r * np.cos(v)], -1)
        return [np.array([P[i, j], P[i, j + 1], P[i + 1, j + 1], P[i + 1, j]]) for i in range(5) for j in range(8)]
    return []


def render(tf: BagTf, t_ns: int, out: str | Path, root: str = FIXED_FRAME, title: str = "") -> Path:
    """Draw every visual of the description at bag time ``t_ns`` into ``out`` (PNG)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    robot = ET.fromstring(tf.description)
    colors = {m.get("name"): [float(v) for v in m.find("color").get("rgba").split()]
              for m in robot.findall("material") if m.find("color") is not None}
    poses = poses_at(tf, t_ns, root)
    fig = plt.figure(figsize=(9, 7))
    ax = fig.add_subplot(projection="3d")
    pts = []
    for link in robot.findall("link"):
        W = poses.get(link.get("name"))
        if W is None:
            continue
        for vis in link.findall("visual"):
            T = W @ _origin(vis.find("origin"))
            mat = vis.find("material")
            rgba = colors.get(mat.get("name") if mat is not None else "", [0.2, 0.5, 1.0, 1.0])
            quads = [(T[:3, :3] @ q.T).T + T[:3, 3] for q in _surfaces(vis.find("geometry"))]
            if quads:
                ax.add_collection3d(Poly3DCollection(quads, facecolor=rgba[:3], edgecolor=(0, 0, 0, 0.15),
                                                     linewidths=0.2, alpha=rgba[3]))
                pts += [q for q in quads]
    if pts:
        P = np.concatenate(pts)
        lo, hi = P.min(0), P.max(0)
        c, r = 0.5 * (lo + hi), 0.5 * float(np.max(hi - lo))
        ax.set_xlim(c[0] - r, c[0] + r)
        ax.set_ylim(c[1] - r, c[1] + r)
        ax.set_zlim(max(c[2] - r, lo[2] - 0.05), max(c[2] - r, lo[2] - 0.05) + 2 * r)
    ax.set_xlabel("x [m] (rails)")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.view_init(elev=22, azim=-58)
    ax.set_title(title or f"{robot.get('name')} at t = {(t_ns - tf.t0_ns) / 1e9:.2f} s (frame {root})", fontsize=10)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="bag_view", description=__doc__.split("\n\n")[0])
    ap.add_argument("bag", help="bag directory, its metadata.yaml, or an .mcap")
    ap.add_argument("--time", type=float, default=None, help="seconds from the bag start (default: the middle)")
    ap.add_argument("--out", default="robot.png", help="PNG to write")
    ap.add_argument("--fixed-frame", default=FIXED_FRAME)
    a = ap.parse_args(argv)
    try:
        tf = read_bag_tf(a.bag)
        if not tf.description:
            raise BagError(f"{a.bag}: no robot_description topic in the bag")
        bad = unconnected(tf_tree(tf), a.fixed_frame)
        if bad:
            raise BagError(f"{a.bag}: frames not connected to {a.fixed_frame}: {bad}")
        t = tf.t0_ns + int(1e9 * a.time) if a.time is not None else (tf.t0_ns + tf.t1_ns) // 2
        print(render(tf, t, a.out, a.fixed_frame))
    except (BagError, OSError, ValueError, ET.ParseError) as exc:
        print(f"bag_view: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
