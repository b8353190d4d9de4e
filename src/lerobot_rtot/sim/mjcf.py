"""Composition of one MJCF model from the task's and the embodiment's fragments.

Both sides contribute named sections; `compose` concatenates them into a single model string, so a task
never needs to know which robot carries its tool and vice versa.
"""

from __future__ import annotations

from dataclasses import dataclass, fields


@dataclass
class Fragment:
    asset: str = ""
    default: str = ""
    worldbody: str = ""
    equality: str = ""
    actuator: str = ""
    contact: str = ""
    size: str = ""  # attributes of <size>, e.g. 'memory="64M"'

    def __add__(self, other: Fragment) -> Fragment:
        return Fragment(**{f.name: " ".join(filter(None, (getattr(self, f.name), getattr(other, f.name))))
                           for f in fields(self)})


def visual(offscreen_px: int) -> str:
    """Offscreen rendering tuned for llvmpipe: no MSAA, cheap sphere tessellation (shadows go off per scene)."""
    return f"""
  <visual>
    <global offwidth="{offscreen_px}" offheight="{offscreen_px}"/>
    <quality shadowsize="0" offsamples="0" numslices="12" numstacks="8"/>
    <headlight ambient=".4 .4 .4" diffuse=".6 .6 .6"/>
  </visual>"""


TABLE = Fragment(
    asset="""
    <texture name="grid" type="2d" builtin="checker" width="256" height="256" rgb1=".45 .42 .38" rgb2=".5 .47 .43"/>
    <material name="table" texture="grid" texrepeat="8 8" reflectance="0"/>
    <texture name="sky" type="skybox" builtin="gradient" rgb1=".6 .7 .8" rgb2=".2 .2 .25" width="32" height="32"/>""",
    worldbody="""
    <light pos="0.3 -0.3 1.2" dir="-0.2 0.2 -1" castshadow="false" diffuse=".7 .7 .7"/>
    <geom name="table" type="plane" size="1 1 0.02" material="table" friction="0.8 0.01 0.001"
          contype="3" conaffinity="3"/>""",  # bit 2 too: objects on collision layer 2 (cloth) meet only the table
)


def compose(name: str, option: str, parts: Fragment, offscreen_px: int) -> str:
    def section(tag: str, body: str) -> str:
        return f"<{tag}>{body}</{tag}>" if body.strip() else ""

    size = f"<size {parts.size}/>" if parts.size else ""
    return f"""<mujoco model="{name}">
  <compiler angle="radian"/>
  {option}
  {size}
  {visual(offscreen_px)}
  {section("default", parts.default)}
  {section("asset", parts.asset)}
  <worldbody>{parts.worldbody}</worldbody>
  {section("contact", parts.contact)}
  {section("equality", parts.equality)}
  {section("actuator", parts.actuator)}
</mujoco>"""
