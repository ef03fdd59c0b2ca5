"""The viewer's URDF visuals (linkwork.viewer.meshes, docs/viewer.md): a small URDF written by the test —
a <box> on the base, an STL mesh (written by trimesh) found through package://, a cylinder on a link
hung by a fixed joint, a missing mesh file — drawn at lw.kinematics' body pose composed by hand with
the visual <origin>, moved (not re-added) as the pose changes, toggled by the *meshes* box.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import linkwork as lw
from helpers import erd_robots_dir
from linkwork.viewer import Viewer, ViewerState
from linkwork.viewer.meshes import resolve_mesh_path, urdf_visuals, visual_mesh, visual_poses

import trimesh  # noqa: E402 - viser's dependency (the view and test extras): never skipped


def rpy(r, p, y):
    """R_z(y) R_y(p) R_x(r), written out (the reference for the URDF's rpy)."""
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def quat_matrix(wxyz):
    w, x, y, z = np.asarray(wxyz, float) / np.linalg.norm(wxyz)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


URDF = """<robot name="arm">
  <material name="steel"><color rgba="0.6 0.6 0.7 1"/></material>
  <link name="base">
    <visual><origin xyz="0 0 0.05" rpy="0 0 0.3"/><geometry><box size="0.3 0.2 0.1"/></geometry>
      <material name="steel"/></visual>
  </link>
  <link name="upper">
    <visual><origin xyz="0.25 0 0" rpy="0.1 1.5707963267948966 0.2"/>
      <geometry><mesh filename="package://mypkg/meshes/part.stl" scale="2 1 1"/></geometry></visual>
    <visual><geometry><mesh filename="meshes/missing.stl"/></geometry></visual>
  </link>
  <link name="tool">
    <visual><origin xyz="0 0.05 0" rpy="0.4 0 0"/><geometry><cylinder radius="0.02" length="0.1"/></geometry></visual>
  </link>
  <joint name="shoulder" type="revolute">
    <parent link="base"/><child link="upper"/><origin xyz="0 0 0.1" rpy="0.2 0 0"/>
    <axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="1" velocity="1"/>
  </joint>
  <joint name="flange" type="fixed">
    <parent link="upper"/><child link="tool"/><origin xyz="0.5 0 0" rpy="0 0.3 0"/>
  </joint>
</robot>"""

#: the visual origins of the file, by link: (xyz, rpy)
ORIGINS = {"base": ((0, 0, 0.05), (0, 0, 0.3)), "upper": ((0.25, 0, 0), (0.1, math.pi / 2, 0.2)),
           "tool": ((0, 0.05, 0), (0.4, 0, 0))}


@pytest.fixture
def robot(tmp_path):
    """The URDF in robot/urdf/arm.urdf; the STL in mypkg/meshes/part.stl, two folders up (package://)."""
    (tmp_path / "robot" / "urdf").mkdir(parents=True)
    (tmp_path / "mypkg" / "meshes").mkdir(parents=True)
    trimesh.creation.box(extents=(0.5, 0.05, 0.05)).export(tmp_path / "mypkg" / "meshes" / "part.stl")
    path = tmp_path / "robot" / "urdf" / "arm.urdf"
    path.write_text(URDF)
    return path


def hand_pose(kin, body, link):
    """T_WB (lw.kinematics) · T_BV (the file's visual origin), composed by hand."""
    i = kin.model.names.index(body)
    xyz, ang = ORIGINS[link]
    R_WB, p_WB = np.asarray(kin.R_WB[i], float), np.asarray(kin.p_WB[i], float)
    return R_WB @ rpy(*ang), R_WB @ np.array(xyz, float) + p_WB


def test_the_visuals_of_a_urdf_ride_on_their_bodies_at_their_origins(robot):
    model = lw.load_urdf(robot)
    visuals, notes = urdf_visuals(robot, model)
    assert [(v.link, v.kind) for v in visuals] == [("base", "box"), ("upper", "mesh"), ("tool", "cylinder")]
    assert notes == ["mesh not found: meshes/missing.stl (link upper)"]
    assert visuals[1].path == robot.parents[2] / "mypkg" / "meshes" / "part.stl" and visuals[1].size == (2, 1, 1)
    assert visuals[0].size == (0.3, 0.2, 0.1) and visuals[0].rgba == (0.6, 0.6, 0.7, 1.0)
    np.testing.assert_allclose(visual_mesh(visuals[1]).extents, (1.0, 0.05, 0.05), atol=1e-9)   # 0.5 × 2 in x
    np.testing.assert_allclose(visual_mesh(visuals[2]).extents, (0.04, 0.04, 0.1), atol=1e-9)   # r, length on z
    for q in (0.0, 0.8, -1.3):
        kin = lw.kinematics(model, [q])
        R, p = visual_poses(kin, visuals)
        for k, vis in enumerate(visuals):
            Rh, ph = hand_pose(kin, vis.link, vis.link)
            np.testing.assert_allclose(R[k], Rh, atol=1e-12)
            np.testing.assert_allclose(p[k], ph, atol=1e-12)


def test_a_link_merged_by_a_fixed_joint_rides_on_the_body_it_was_merged_into(robot):
    merged = lw.reduction.merge_fixed(lw.load_urdf(robot), keep=["base"])     # tool becomes a frame on upper
    assert "tool" not in merged.names and "tool" in merged.frames
    (tool,) = [v for v in urdf_visuals(robot, merged)[0] if v.link == "tool"]
    assert tool.body == "upper"
    kin = lw.kinematics(merged, [0.6])
    R, p = visual_poses(kin, [tool])
    fm = kin.frame("tool")                                     # merge_fixed's own placement of the link
    xyz, ang = ORIGINS["tool"]
    np.testing.assert_allclose(R[0], np.asarray(fm.R_WF) @ rpy(*ang), atol=1e-12)
    np.testing.assert_allclose(p[0], np.asarray(fm.R_WF) @ np.array(xyz) + np.asarray(fm.p_WF), atol=1e-12)


def test_mesh_paths_resolve_package_relative_and_file_urls(tmp_path, robot):
    base = robot.parent
    part = robot.parents[2] / "mypkg" / "meshes" / "part.stl"
    assert resolve_mesh_path("package://mypkg/meshes/part.stl", base) == part
    assert resolve_mesh_path("package://otherpkg/part.stl", base) is None
    assert resolve_mesh_path("../../mypkg/meshes/part.stl", base) == base / "../../mypkg/meshes/part.stl"
    assert resolve_mesh_path(f"file://{part}", base) == part
    assert resolve_mesh_path("http://example.com/part.stl", base) is None
    bad = tmp_path / "bad.urdf"
    bad.write_text('<!DOCTYPE r [<!ENTITY a "b">]><robot name="r"><link name="a"/></robot>')
    with pytest.raises(lw.errors.ModelError, match="DOCTYPE"):
        urdf_visuals(bad, lw.load_urdf(robot))


def test_the_viewer_draws_the_meshes_moves_them_and_the_box_hides_them(robot):
    v = Viewer(str(robot), port=0)
    try:
        st = v.state
        assert isinstance(st, ViewerState) and st.urdf == robot
        assert "mesh not found: meshes/missing.stl (link upper)" in v.status.content
        assert [vis.link for vis, _ in v.visual_nodes] == ["base", "upper", "tool"]
        handles = [h for _, h in v.visual_nodes]
        for q in (0.9, -0.4):
            assert v.move({"shoulder": q})
            kin = lw.kinematics(st.tree, [q])
            for vis, h in v.visual_nodes:
                Rh, ph = hand_pose(kin, vis.body, vis.link)
                np.testing.assert_allclose(np.asarray(h.position), ph, atol=1e-6)
                np.testing.assert_allclose(quat_matrix(h.wxyz), Rh, atol=1e-6)
        assert [h for _, h in v.visual_nodes] == handles        # moved, not added again
        assert all(h.visible for h in handles)
        small = float(v._nodes["joints_small"].point_size)          # joint markers smaller beside meshes
        v.meshes.value = False
        assert not any(h.visible for h in handles)
        assert "joints_small" not in v._nodes and float(v._nodes["joints"].point_size) > 2 * small
        v.meshes.value = True
        assert all(h.visible for h in handles) and "joints" not in v._nodes
    finally:
        v.stop()


def test_a_tree_without_a_urdf_has_no_meshes():
    v = Viewer("ur5", port=0)
    try:
        assert v.visual_nodes == [] and v.meshes is None and "mesh" not in v.status.content
    finally:
        v.stop()


def test_the_ur5s_collada_meshes_load_and_sit_where_pinocchio_puts_them():
    """example-robot-data's UR5 (seven .dae visuals through package://, read by trimesh with pycollada):
    every mesh has triangles, and each visual's world pose equals Pinocchio's visual geometry placement
    (buildGeomFromUrdf + updateGeometryPlacements, an independent reader) at random joint values."""
    import pinocchio as pin

    path = erd_robots_dir() / "ur_description/urdf/ur5_robot.urdf"
    model = lw.load_urdf(path)
    visuals, notes = urdf_visuals(path, model)
    assert notes == [] and len(visuals) == 7
    assert all(len(visual_mesh(v).faces) > 500 for v in visuals)
    pm = pin.buildModelFromUrdf(str(path))
    gm = pin.buildGeomFromUrdf(pm, str(path), pin.GeometryType.VISUAL,
                               package_dirs=[str(erd_robots_dir().parent.parent)])
    assert [g.name.rsplit("_", 1)[0] for g in gm.geometryObjects] == [v.body for v in visuals]
    data, gdata = pm.createData(), gm.createData()
    for q in np.random.default_rng(2).uniform(-2, 2, (3, model.nq)):
        qp = np.array([q[model.q_position(pm.names[j])] for j in range(1, pm.njoints)])
        pin.forwardKinematics(pm, data, qp)
        pin.updateGeometryPlacements(pm, data, gm, gdata)
        R, p = visual_poses(lw.kinematics(model, q), visuals)
        for k in range(gm.ngeoms):
            np.testing.assert_allclose(p[k], gdata.oMg[k].translation, atol=1e-12)
            np.testing.assert_allclose(R[k], gdata.oMg[k].rotation, atol=1e-12)
