"""The visual geometry of a URDF robot, for the viewer: :func:`urdf_visuals`, :func:`visual_poses`.

The URDF reader (:mod:`linkwork.io.urdf`) keeps no visuals, so the file's XML is read again here (the
standard library's parser, a file with a ``<!DOCTYPE`` refused as the reader refuses it; numbers read
with ``float``, nothing evaluated).  Each ``<link><visual>`` with a ``<geometry>`` of ``<box size>``,
``<cylinder radius length>``, ``<sphere radius>`` or ``<mesh filename [scale]>`` becomes a
:class:`Visual`: the body it rides on and its placement T_BV (the visual ``<origin xyz rpy>``; a link
that is not a body of the model — merged through a fixed joint — rides on the body it was merged into,
with the fixed joints' origins composed in front).  Its world pose is T_WB · T_BV.

Mesh files: ``package://pkg/rest`` is looked for in a folder named ``pkg`` in the URDF's folder or any
folder above it (then in ``$ROS_PACKAGE_PATH``); ``file:///abs`` and plain paths (relative to the URDF's
folder) are files.  A file that is missing or that trimesh cannot read is a note, not an error.

>>> import numpy as np, linkwork as lw
>>> text = '''<robot name="r"><link name="base"><visual><origin xyz="0 0 0.5"/>
...   <geometry><box size="0.1 0.2 1"/></geometry></visual></link></robot>'''
>>> model = lw.io.parse_urdf(text)
>>> (vis,), notes = urdf_visuals(text, model)
>>> vis.body, vis.kind, vis.size, vis.p_BV.tolist(), notes
('base', 'box', (0.1, 0.2, 1.0), [0.0, 0.0, 0.5], [])
>>> R, p = visual_poses(lw.kinematics(model, []), [vis])
>>> p.tolist()
[[0.0, 0.0, 0.5]]
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ModelError
from ..so3 import rpy_to_R

__all__ = ["Visual", "urdf_visuals", "visual_poses", "visual_mesh", "resolve_mesh_path"]

_KINDS = ("box", "cylinder", "sphere", "mesh")


@dataclass(frozen=True)
class Visual:
    """One ``<visual>`` of a URDF link: the ``body`` (a model body name) it is fixed on, its placement
    ``R_BV``, ``p_BV`` in that body's frame, ``kind`` (box, cylinder, sphere, mesh), ``size`` (box: x, y, z;
    cylinder: radius, length along z; sphere: radius; mesh: the scale x, y, z), ``path`` (a mesh's file,
    or None), ``rgba`` (0–1, or None) and ``name`` (link:index, unique)."""

    name: str
    link: str
    body: str
    R_BV: np.ndarray
    p_BV: np.ndarray
    kind: str
    size: tuple
    path: Path | None = None
    rgba: tuple | None = None


def _floats(el, key: str, n: int, default):
    text = None if el is None else el.get(key)
    if text is None:
        return tuple(float(x) for x in default)
    vals = tuple(float(x) for x in text.split())
    if len(vals) != n or not all(math.isfinite(v) for v in vals):
        raise ValueError(f"{key}={text!r} must be {n} finite numbers")
    return vals


def _placement(el):
    """(R, p) of an ``<origin xyz rpy>`` element (identity when absent)."""
    R = np.asarray(rpy_to_R(np.array(_floats(el, "rpy", 3, (0, 0, 0)))), float)
    return R, np.array(_floats(el, "xyz", 3, (0, 0, 0)))


def _is_text(source) -> bool:
    return isinstance(source, bytes) or (isinstance(source, str) and source.lstrip("\ufeff \t\r\n").startswith("<"))


def _read(source) -> ET.Element:
    if _is_text(source):
        data = source.encode() if isinstance(source, str) else source
    else:
        try:
            data = Path(source).read_bytes()
        except OSError as e:
            raise ModelError(f"cannot read URDF file {str(source)!r}: {e.strerror or e}") from None
    if b"<!DOCTYPE" in data or b"<!ENTITY" in data:
        raise ModelError("the URDF has a <!DOCTYPE>/<!ENTITY> declaration; URDF needs none (refused)")
    try:
        return ET.fromstring(data)
    except ET.ParseError as e:
        raise ModelError(f"cannot read the URDF's XML: {e}") from None


def _carrier(link: str, joints: dict, names: set):
    """(body, R, p): the model body that link rides on and the link frame's placement in it, or None."""
    R, p = np.eye(3), np.zeros(3)
    seen = set()
    while link not in names:
        j = joints.get(link)
        if j is None or j.get("type") != "fixed" or link in seen:
            return None
        seen.add(link)
        Rj, pj = _placement(j.find("origin"))
        R, p = Rj @ R, Rj @ p + pj                    # T_parent,link = T_origin · T_link,...
        parent = j.find("parent")
        link = parent.get("link") if parent is not None else None
    return link, R, p


def _geometry(vis, base: Path | None):
    geo = vis.find("geometry")
    shape = next((g for g in (geo if geo is not None else []) if g.tag in _KINDS), None)
    if shape is None:
        raise ValueError("no box, cylinder, sphere or mesh in <geometry>")
    if shape.tag == "box":
        return "box", _floats(shape, "size", 3, (1, 1, 1)), None
    if shape.tag == "cylinder":
        return "cylinder", (float(shape.get("radius", 1)), float(shape.get("length", 1))), None
    if shape.tag == "sphere":
        return "sphere", (float(shape.get("radius", 1)),), None
    filename = shape.get("filename", "")
    return "mesh", _floats(shape, "scale", 3, (1, 1, 1)), resolve_mesh_path(filename, base)


def _colours(robot) -> dict:
    out = {}
    for m in robot.findall("material"):
        c = m.find("color")
        if m.get("name") and c is not None:
            out[m.get("name")] = _floats(c, "rgba", 4, (0.7, 0.7, 0.7, 1))
    return out


def _rgba(vis, named: dict):
    m = vis.find("material")
    if m is None:
        return None
    c = m.find("color")
    return _floats(c, "rgba", 4, (0.7, 0.7, 0.7, 1)) if c is not None else named.get(m.get("name"))


def urdf_visuals(source, model, *, base: Path | None = None):
    """(visuals, notes): the :class:`Visual` list of a URDF (a file path or its text) for ``model`` (the
    Model the reader made of it) and one-line notes of what cannot be drawn (a missing mesh file, a
    link that is not in the model, a malformed visual).  ``base``: the folder relative paths start from
    (default: the file's folder, or the current one for text)."""
    if base is None:
        base = Path.cwd() if _is_text(source) else Path(source).resolve().parent
    robot = _read(source)
    joints = {j.find("child").get("link"): j for j in robot.findall("joint") if j.find("child") is not None}
    names, named = set(model.names), _colours(robot)
    visuals, notes = [], []
    for link in robot.findall("link"):
        lname = link.get("name", "")
        for k, vis in enumerate(link.findall("visual")):
            carrier = _carrier(lname, joints, names)
            if carrier is None:
                notes.append(f"link {lname}: not a body of the model (not drawn)")
                break
            body, R_BL, p_BL = carrier
            try:
                R_LV, p_LV = _placement(vis.find("origin"))
                kind, size, path = _geometry(vis, base)
                rgba = _rgba(vis, named)
            except (ValueError, TypeError) as e:
                notes.append(f"link {lname}, visual {k + 1}: {e}")
                continue
            if kind == "mesh" and (path is None or not path.is_file()):
                filename = vis.find("geometry").find("mesh").get("filename", "")
                notes.append(f"mesh not found: {filename} (link {lname})")
                continue
            visuals.append(Visual(f"{lname}:{k}", lname, body, R_BL @ R_LV, R_BL @ p_LV + p_BL, kind,
                                  tuple(float(x) for x in size), path, rgba))
    return visuals, notes


def resolve_mesh_path(filename: str, base: Path) -> Path | None:
    """The file a URDF ``<mesh filename>`` names (see the module's text), or None if none is found.

    >>> resolve_mesh_path("https://example.com/a.stl", Path(".")) is None    # nothing is fetched
    True
    """
    if filename.startswith("package://"):
        pkg, _, rest = filename[len("package://"):].partition("/")
        roots = [base, *base.parents] + [Path(p) for p in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if p]
        for d in roots:
            for cand in (d / pkg / rest, d / rest if d.name == pkg else None):
                if cand is not None and cand.is_file():
                    return cand
        return None
    if filename.startswith("file://"):
        return Path(filename[len("file://"):])
    if "://" in filename or not filename:
        return None
    p = Path(filename)
    return p if p.is_absolute() else base / p


def visual_mesh(visual: Visual):
    """The trimesh.Trimesh of a visual in its own frame V (a primitive centred at V, a cylinder along z;
    a mesh file loaded and scaled), coloured by its ``rgba``.  Raises ModelError when trimesh cannot read it."""
    import trimesh

    if visual.kind == "box":
        mesh = trimesh.creation.box(extents=visual.size)
    elif visual.kind == "cylinder":
        mesh = trimesh.creation.cylinder(radius=visual.size[0], height=visual.size[1], sections=32)
    elif visual.kind == "sphere":
        mesh = trimesh.creation.icosphere(subdivisions=2, radius=visual.size[0])
    else:
        try:
            mesh = trimesh.load(str(visual.path), force="mesh")
        except Exception as e:  # noqa: BLE001 - trimesh raises many kinds; one note for all
            raise ModelError(f"cannot read mesh {visual.path}: {e}") from None
        if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
            raise ModelError(f"cannot read mesh {visual.path}: no triangles")
        mesh.apply_transform(np.diag([*visual.size, 1.0]))
    if visual.rgba is not None:
        mesh.visual.face_colors = np.round(np.array(visual.rgba) * 255).astype(np.uint8)
    return mesh


def visual_poses(kin, visuals):
    """(R_WV (k, 3, 3), p_WV (k, 3)): each visual's world pose, T_WB · T_BV with T_WB from ``kin``."""
    R = np.zeros((len(visuals), 3, 3))
    p = np.zeros((len(visuals), 3))
    for i, v in enumerate(visuals):
        b = kin.index(v.body)
        R_WB, p_WB = np.asarray(kin.R_WB[b], float), np.asarray(kin.p_WB[b], float)
        R[i], p[i] = R_WB @ v.R_BV, R_WB @ v.p_BV + p_WB
    return R, p
