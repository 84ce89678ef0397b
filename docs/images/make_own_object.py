"""Draw docs/images/own_object.png: a three-hull decomposition in millimetres, read through a URDF, united, grasped.

The object is a "T" of three boxes written as one OBJ file in millimetres (as a convex decomposition is), with a
URDF beside it that scales it to metres (``scale="0.001 0.001 0.001"``) and gives its mass. egws reads the URDF,
unites the three hulls (their internal facets never enter the task wrench space) and the Barrett hand's pinch from
above is evaluated and drawn with the facets coloured by the push they resist.

Run: python docs/images/make_own_object.py   (writes docs/images/own_object.png and prints the load report)
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import trimesh

from egws import GraspAnalyzer, load_object
from egws.hand import barrett_hand
from egws.objects import obj_text
from egws.plotting import render_grasp

OUT = Path(__file__).with_name("own_object.png")

URDF = """<robot name="tee">
  <link name="tee">
    <inertial><mass value="0.15"/><origin xyz="0 0 0"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
    <collision><geometry><mesh filename="package://tee/meshes/tee_mm.obj" scale="0.001 0.001 0.001"/></geometry>
    </collision>
  </link>
</robot>
"""


def tee_in_mm() -> trimesh.Trimesh:
    """Three overlapping boxes [mm]: a 60 x 40 x 24 bar on a 24 x 40 x 70 stem, and a 30 x 30 x 30 knob."""
    parts = []
    for extents, centre in (((60, 40, 24), (0, 0, 28)), ((24, 40, 70), (0, 0, -7)), ((30, 30, 30), (0, 0, -40))):
        box = trimesh.creation.box(extents=extents)
        box.apply_translation(centre)
        parts.append(box)
    return trimesh.util.concatenate(parts)


def main() -> None:
    """Write the files, load the URDF, evaluate the pinch and draw it."""
    folder = Path(tempfile.mkdtemp(prefix="egws_tee_"))
    mesh_path = folder / "tee" / "meshes" / "tee_mm.obj"
    mesh_path.parent.mkdir(parents=True)
    mesh_path.write_text(obj_text(tee_in_mm()), encoding="ascii")
    urdf = folder / "tee" / "urdf" / "tee.urdf"
    urdf.parent.mkdir()
    urdf.write_text(URDF)
    obj = load_object(urdf)
    print("\n".join(obj.report.lines()))
    hand = barrett_hand(torque_limits=1.0)
    result = GraspAnalyzer(hand, obj).grasp("pinch", approach=(0.0, 0.0, -1.0))
    print(f"Q = {result.q:.4g} N")
    render_grasp(hand, obj, result, OUT, title="tee.urdf: 3 hulls in mm, united")
    print(OUT)


if __name__ == "__main__":
    main()
