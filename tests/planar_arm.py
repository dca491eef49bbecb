"""A two-link planar arm as a URDF, for the cell's closed-form tests (test_cell.py,
test_cell_vendor.py): two revolute joints about z, point masses at the links' ends (M1 at
L1, M2 at L2 from their joints), the tool at the second link's end."""

from __future__ import annotations

L1, L2, M1, M2 = 0.6, 0.4, 12.0, 5.0


def planar_urdf(folder):
    """The arm's URDF written into ``folder``; its path."""
    tiny = 'ixx="1e-9" iyy="1e-9" izz="1e-9" ixy="0" ixz="0" iyz="0"'
    text = f"""<?xml version="1.0"?>
<robot name="planar">
  <link name="base_link"/>
  <link name="link1"><inertial><origin xyz="{L1} 0 0"/><mass value="{M1}"/>
    <inertia {tiny}/></inertial></link>
  <link name="link2"><inertial><origin xyz="{L2} 0 0"/><mass value="{M2}"/>
    <inertia {tiny}/></inertial></link>
  <link name="tool0"/>
  <joint name="j1" type="revolute"><parent link="base_link"/><child link="link1"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="link1"/><child link="link2"/>
    <origin xyz="{L1} 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="tool" type="fixed"><parent link="link2"/><child link="tool0"/>
    <origin xyz="{L2} 0 0"/></joint>
</robot>"""
    path = folder / "planar.urdf"
    path.write_text(text)
    return path
