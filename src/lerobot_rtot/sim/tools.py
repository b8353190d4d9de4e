"""What the robot holds, in the tool frame (origin between the fingers, +z approach, fingers close along y).

Both embodiments mount the same tool fragments, so a task behaves the same on the floating gripper and the
Panda. The `tcp` site is the point that twists rotate about; `ee_cam` looks past the tool.
"""

from __future__ import annotations

GRIPPER = "gripper"
SPOON = "spoon"
TOOLS = (GRIPPER, SPOON)


def tool_xml(tool: str, cam_pos: str) -> str:
    cam = f'<camera name="ee_cam" pos="{cam_pos}" xyaxes="0 1 0 0.794 0 -0.607" fovy="70"/>'
    if tool == GRIPPER:
        return cam + '<site name="tcp" pos="0 0 0" size="0.004" rgba="1 0 0 0.5" group="4"/>'
    if tool == SPOON:
        # A scoop plate with three low walls, open towards +x; the tcp is its front lip, so tilting pivots there.
        w = 'rgba=".9 .9 .9 1" friction="0.6 0.005 0.0002"'
        return cam + f"""
      <geom name="spoon_handle" type="capsule" fromto="0 0 -0.06 0 0 0.08" size="0.006" rgba=".7 .5 .3 1"
            mass="0.05" contype="0" conaffinity="0"/>
      <body name="scoop" pos="0 0 0.09">
        <geom name="scoop_bottom" type="box" size="0.035 0.03 0.002" mass="0.03" {w}/>
        <geom name="scoop_back" type="box" size="0.002 0.03 0.012" pos="-0.035 0 -0.010" mass="0.01" {w}/>
        <geom name="scoop_left" type="box" size="0.035 0.002 0.012" pos="0 0.03 -0.010" mass="0.01" {w}/>
        <geom name="scoop_right" type="box" size="0.035 0.002 0.012" pos="0 -0.03 -0.010" mass="0.01" {w}/>
        <site name="tcp" pos="0.035 0 0" size="0.004" rgba="1 0 0 0.5" group="4"/>
      </body>"""
    raise ValueError(f"unknown tool {tool!r}; choose one of {TOOLS}")
