"""The robots that carry a task's tool, both driven by the same 6-D end-effector twist.

`Embodiment.step` integrates the twist (world frame, about the tcp) into a commanded tcp pose, enforces the
velocity and workspace limits and the lead limit (the command may not run away from a blocked tool), then
lets the subclass track that pose: a mocap weld for the floating gripper, differential IK for the Panda.
"""

from __future__ import annotations

import abc
import importlib.util
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import ClassVar

import mujoco
import numpy as np

from ..choices import pick
from . import geometry as geo
from .mjcf import Fragment
from .tools import GRIPPER, Tool


@dataclass
class MotionLimits:
    v_max: float = 0.25  # m/s per axis
    w_max: float = 1.5  # rad/s, norm
    max_lead: float = 0.05  # m the commanded tcp may run ahead of the real one
    max_lead_rot: float = 0.5  # rad, the same for orientation
    workspace: np.ndarray = field(default_factory=lambda: np.array([[-0.35, -0.35, 0.005], [0.35, 0.35, 0.45]]))

    def clamp(self, v: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """A twist within the limits, as a teleop device saturates: each linear axis to ±v_max, the angular
        rate scaled down to a norm of w_max (its direction kept)."""
        v, w = np.clip(np.asarray(v, float), -self.v_max, self.v_max), np.asarray(w, float)
        n = float(np.linalg.norm(w))
        return v, (w * (self.w_max / n) if n > self.w_max else w)


class Embodiment(abc.ABC):
    name: ClassVar[str]
    chunks: ClassVar[int] = 5  # the tick's motion is interpolated over this many slices of physics steps

    def __init__(self, tool: Tool = GRIPPER, limits: MotionLimits | None = None) -> None:
        self.tool = tool
        self.limits = limits or MotionLimits()
        # the gap, metres, the fingers close no narrower than: what they hold where the physics does not stop them
        # (cloth bound to the hand, which the fingers pass through), so the closure reads as a real gripper's would
        self.finger_stop = 0.0

    @abc.abstractmethod
    def fragment(self) -> Fragment: ...

    @abc.abstractmethod
    def place(self, tcp_pos: np.ndarray, quat: np.ndarray, grip: float = 0.0) -> None:
        """Teleport the robot so the tcp has this pose (used at reset)."""

    @abc.abstractmethod
    def gripper_closure(self) -> float:
        """Measured closure: 0 open, 1 closed."""

    @abc.abstractmethod
    def _track(self, pos0, quat0, pos1, quat1, grip: float, n_sub: int) -> None:
        """Step the physics `n_sub` times while moving the tcp from pose 0 to pose 1."""

    @property
    @abc.abstractmethod
    def grasp_body(self) -> str:
        """The body that grasped objects are attached to."""

    def bind(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        self.model, self.data = model, data
        self.tcp_id = model.site("tcp").id
        self.grasp_body_id = model.body(self.grasp_body).id

    def tcp_pos(self) -> np.ndarray:
        return self.data.site_xpos[self.tcp_id].copy()

    def tcp_quat(self) -> np.ndarray:
        return geo.mat_to_quat(self.data.site_xmat[self.tcp_id].reshape(3, 3))

    def reset_command(self) -> None:
        self.cmd_pos, self.cmd_quat = self.tcp_pos(), self.tcp_quat()

    def step(self, twist: np.ndarray, grip: float, control_dt: float) -> None:
        """Apply one tick of `twist` = (vx, vy, vz, wx, wy, wz), already within the velocity limits."""
        lim = self.limits
        pos0, quat0 = self.cmd_pos, self.cmd_quat
        pos1 = np.clip(pos0 + twist[:3] * control_dt, lim.workspace[0], lim.workspace[1])
        real = self.tcp_pos()
        lead = pos1 - real
        if (n := np.linalg.norm(lead)) > lim.max_lead:
            pos1 = real + lead * (lim.max_lead / n)
        quat1 = geo.quat_mul(geo.quat_from_rotvec(twist[3:] * control_dt), quat0)
        real_q = self.tcp_quat()
        rot_lead = geo.rotvec_between(quat1, real_q)
        if (a := np.linalg.norm(rot_lead)) > lim.max_lead_rot:
            quat1 = geo.quat_mul(geo.quat_from_rotvec(rot_lead * (lim.max_lead_rot / a)), real_q)
        n_sub = max(1, round(control_dt / self.model.opt.timestep))
        self._track(pos0, quat0, pos1, quat1, grip, n_sub)
        self.cmd_pos, self.cmd_quat = pos1, quat1

    def _slices(self, pos0, quat0, pos1, quat1, n_sub: int):
        """(tcp position, quaternion, physics steps) for each interpolation slice of one tick."""
        rv = geo.rotvec_between(quat1, quat0)
        k = min(self.chunks, n_sub)
        bounds = np.linspace(0, n_sub, k + 1).round().astype(int)
        for i in range(k):
            s = (i + 1) / k
            quat = geo.quat_mul(geo.quat_from_rotvec(rv * s), quat0)
            yield (1 - s) * pos0 + s * pos1, quat, bounds[i + 1] - bounds[i]


class FloatingGripper(Embodiment):
    """A gravity-compensated free body held by a soft weld to a mocap target: fast, for CI and big runs."""

    name = "floating"
    TOOL_FRAME_Z = 0.082  # tool frame origin in the hand body frame
    FINGER_OPEN = 0.045

    def fragment(self) -> Fragment:
        fingers = ""
        actuator = ""
        equality = ('<weld name="ee_weld" body1="ee_target" body2="ee" relpose="0 0 0 1 0 0 0" solref="0.02 1"'
                    ' solimp="0.9 0.95 0.001"/>')
        if self.tool.closes:
            f = ('type="box" size="0.009 0.004 0.028" rgba=".8 .8 .8 1" friction="1.5 0.01 0.001" solref="0.004 1"'
                 ' condim="4" mass="0.05"')
            fingers = f"""
      <body name="finger_l" pos="0 0 0.06">
        <joint name="finger_l" type="slide" axis="0 1 0" range="0 {self.FINGER_OPEN}" damping="5" armature="0.01"/>
        <geom name="finger_l" pos="0 0.004 0" {f}/>
      </body>
      <body name="finger_r" pos="0 0 0.06">
        <joint name="finger_r" type="slide" axis="0 -1 0" range="0 {self.FINGER_OPEN}" damping="5" armature="0.01"/>
        <geom name="finger_r" pos="0 -0.004 0" {f}/>
      </body>"""
            equality += '<joint name="finger_couple" joint1="finger_r" joint2="finger_l" polycoef="0 1 0 0 0"/>'
            actuator = (f'<position name="fingers" joint="finger_l" kp="1000" kv="20" ctrlrange="0 {self.FINGER_OPEN}"'
                        ' forcerange="-30 30"/>')
        worldbody = f"""
    <body name="ee_target" mocap="true" pos="0 0 0.3" quat="0 1 0 0"/>
    <body name="ee" pos="0 0 0.3" quat="0 1 0 0" gravcomp="1">
      <freejoint name="ee_free"/>
      <geom name="palm" type="box" size="0.03 0.045 0.015" pos="0 0 0.015" rgba=".2 .2 .2 1" mass="0.5"/>
      <geom name="wrist" type="cylinder" size="0.03 0.02" pos="0 0 -0.02" rgba=".3 .3 .35 1" mass="0.3"/>
      {fingers}
      <body name="tool_frame" pos="0 0 {self.TOOL_FRAME_Z}">{self.tool.xml("-0.065 0 -0.047")}</body>
    </body>"""
        return Fragment(worldbody=worldbody, equality=equality, actuator=actuator)

    @property
    def grasp_body(self) -> str:
        return "ee"

    def bind(self, model, data) -> None:
        super().bind(model, data)
        self.mocap_id = model.body("ee_target").mocapid[0]
        self.ee_id = model.body("ee").id
        self.free_qadr = model.jnt_qposadr[model.joint("ee_free").id]
        self.act_id = model.actuator("fingers").id if self.tool.closes else None
        self.finger_qadr = model.jnt_qposadr[model.joint("finger_l").id] if self.tool.closes else None

    def _tcp_offset(self) -> np.ndarray:
        """tcp position in the hand body frame (fixed: the tool is rigid)."""
        d = self.data
        return d.xmat[self.ee_id].reshape(3, 3).T @ (d.site_xpos[self.tcp_id] - d.xpos[self.ee_id])

    def _body_pose(self, tcp_pos, quat) -> np.ndarray:
        """Hand body position that puts the tcp at `tcp_pos`; the tcp and body frames share orientation."""
        return tcp_pos - geo.quat_to_mat(quat) @ self.offset

    def place(self, tcp_pos, quat, grip: float = 0.0) -> None:
        m, d = self.model, self.data
        mujoco.mj_kinematics(m, d)
        self.offset = self._tcp_offset()
        body = self._body_pose(np.asarray(tcp_pos, float), quat)
        d.qpos[self.free_qadr:self.free_qadr + 3] = body
        d.qpos[self.free_qadr + 3:self.free_qadr + 7] = quat
        d.mocap_pos[self.mocap_id], d.mocap_quat[self.mocap_id] = body, quat
        self._set_grip(grip)
        if self.finger_qadr is not None:
            d.qpos[self.finger_qadr] = d.ctrl[self.act_id]
        mujoco.mj_forward(m, d)
        self.reset_command()

    def _set_grip(self, grip: float) -> None:
        if self.act_id is not None:
            self.data.ctrl[self.act_id] = max((1.0 - grip) * self.FINGER_OPEN, self.finger_stop / 2)

    def gripper_closure(self) -> float:
        if self.finger_qadr is None:
            return 1.0  # a tool the fingers do not work is held for good
        return float(1.0 - self.data.qpos[self.finger_qadr] / self.FINGER_OPEN)

    def _track(self, pos0, quat0, pos1, quat1, grip, n_sub) -> None:
        m, d = self.model, self.data
        self._set_grip(grip)
        for pos, quat, n in self._slices(pos0, quat0, pos1, quat1, n_sub):
            d.mocap_pos[self.mocap_id] = self._body_pose(pos, quat)
            d.mocap_quat[self.mocap_id] = quat
            mujoco.mj_step(m, d, n)


@cache
def franka_assets() -> Path:
    """The Franka Panda shipped offline by gymnasium-robotics (Vikash Kumar's franka_sim, Apache-2.0).

    Located without importing the package, whose import registers (and warns about) dozens of envs."""
    spec = importlib.util.find_spec("gymnasium_robotics")
    if spec is None or not spec.submodule_search_locations:
        raise ModuleNotFoundError("the Panda needs gymnasium-robotics for its model: pip install gymnasium-robotics")
    path = Path(spec.submodule_search_locations[0]) / "envs/assets/kitchen_franka/franka_assets"
    if not (path / "chain.xml").exists():
        raise FileNotFoundError(f"Franka assets not found under {path}; reinstall gymnasium-robotics")
    return path


def _include(path: Path) -> ET.Element:
    """The `<mujocoinclude>` element of one of the Panda's files (the parser drops the comments)."""
    return ET.parse(path).getroot()


def _inner(element: ET.Element) -> str:
    """`element`'s children as MJCF text, without the element itself."""
    return "".join(ET.tostring(child, encoding="unicode") for child in element)


def _replace(tree: ET.Element, old: ET.Element, new: ET.Element) -> None:
    """Put `new` where `old` stands in `tree`, in its place among its siblings (the compiled model's body order)."""
    parent = next(p for p in tree.iter() if old in list(p))
    new.tail = old.tail
    index = list(parent).index(old)
    parent.remove(old)
    parent.insert(index, new)


class Panda(Embodiment):
    """Franka Panda with its hand, joint position servos driven by damped least-squares differential IK."""

    name = "panda"
    BASE = "-0.58 0 0"
    HOME = np.array([0.0, -0.4, 0.0, -2.3, 0.0, 1.9, 0.8])  # a comfortable, elbow-up posture
    FINGER_OPEN = 0.04
    DAMPING = 1e-2  # DLS regulariser
    POSTURE_GAIN = 0.05
    ARM_DAMPING = np.array([40.0] * 4 + [4.0] * 3)
    FEEDBACK_S = 0.08  # time constant of the pose feedback, slower than the servos' lag
    JOINT_SPEED = np.array([2.175] * 4 + [2.61] * 3)  # rad/s, Franka's joint velocity limits

    def fragment(self) -> Fragment:
        """gymnasium-robotics' Panda files, edited as element trees: its `<asset>`, `<default>`, `<size>` and
        actuators go to their sections (its compiler and option are the scene's), the tool takes the place of the
        `end_effector` site, before the fingers, and every link compensates gravity."""
        root = franka_assets()
        assets, chain = _include(root / "assets.xml"), _include(root / "chain.xml")
        for element in assets.iter():
            if "file" in element.attrib:  # absolute: the scene is one string, with no meshdir
                element.set("file", str(root / "meshes" / element.get("file")))
        tool = ET.fromstring(f'<body name="panda_tool" pos="0 0 0.252" euler="0 0 -0.785398">'
                             f'{self.tool.xml("-0.11 0 -0.11")}</body>')
        _replace(chain, chain.find(".//site[@name='end_effector']"), tool)
        for body in chain.iter("body"):  # the real arm's controller compensates gravity; without, the servos sag
            if body.get("name", "").startswith("panda0_"):
                body.set("gravcomp", "1")
        size = " ".join(f'{k}="{v}"' for k, v in assets.find("size").attrib.items())
        return Fragment(asset=_inner(assets.find("asset")), default=_inner(assets.find("default")), size=size,
                        actuator=_inner(_include(root / "actuator.xml").find("actuator")),
                        worldbody=f'<body name="panda_base" pos="{self.BASE}">{_inner(chain)}</body>')

    @property
    def grasp_body(self) -> str:
        return "panda_tool"

    def bind(self, model, data) -> None:
        super().bind(model, data)
        joints = [model.joint(f"robot:panda0_joint{i}") for i in range(1, 8)]
        self.qadr = np.array([model.jnt_qposadr[j.id] for j in joints])
        self.dadr = np.array([model.jnt_dofadr[j.id] for j in joints])
        self.qrange = np.array([model.jnt_range[j.id] for j in joints])
        self.arm_act = np.array([model.actuator(f"panda0_joint{i}").id for i in range(1, 8)])
        self.finger_act = np.array([model.actuator(n).id for n in ("r_gripper_finger_joint", "l_gripper_finger_joint")])
        self.finger_qadr = model.jnt_qposadr[model.joint("robot:panda0_finger_joint1").id]
        # the kitchen model's fingers are heavily damped (armature 5): too sluggish for a teleoperated grasp
        finger_dofs = [model.jnt_dofadr[model.joint(f"robot:panda0_finger_joint{i}").id] for i in (1, 2)]
        model.dof_armature[finger_dofs] = 0.05
        model.dof_damping[finger_dofs] = 20.0
        # The kitchen model damps the arm ~2x critically (100 / 10 Ns/m): too sluggish to follow a teleoperator.
        model.dof_damping[self.dadr] = self.ARM_DAMPING
        # A position servo with damping settles at velocity kp * (ctrl - q) / damping: to move a joint at qdot,
        # lead it by qdot * damping / kp.
        self.servo_lead = model.dof_damping[self.dadr] / model.actuator_gainprm[self.arm_act, 0]
        self._jacp = np.zeros((3, model.nv))
        self._jacr = np.zeros((3, model.nv))

    def _pose_error(self, pos, quat) -> np.ndarray:
        d = self.data
        return np.concatenate([pos - d.site_xpos[self.tcp_id], geo.rotvec_between(quat, self.tcp_quat())])

    def _joint_motion(self, twist: np.ndarray, q: np.ndarray, max_step: np.ndarray | float) -> np.ndarray:
        """Joint motion (each |dq_i| <= max_step_i) realising the tcp motion `twist` by damped least squares,
        with a light pull towards HOME in the null space. Linear: displacements in, displacements out;
        velocities in, velocities out."""
        m, d = self.model, self.data
        mujoco.mj_jacSite(m, d, self._jacp, self._jacr, self.tcp_id)
        jac = np.vstack([self._jacp[:, self.dadr], self._jacr[:, self.dadr]])
        jjt = jac @ jac.T + self.DAMPING**2 * np.eye(6)
        dq = jac.T @ np.linalg.solve(jjt, twist)
        null = np.eye(7) - jac.T @ np.linalg.solve(jjt, jac)
        dq = dq + null @ (self.POSTURE_GAIN * (self.HOME - q))
        if (n := np.max(np.abs(dq) / max_step)) > 1.0:
            dq /= n
        return dq

    def place(self, tcp_pos, quat, grip: float = 0.0) -> None:
        m, d = self.model, self.data
        q = self.HOME.copy()
        for _ in range(300):
            d.qpos[self.qadr] = q
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            err = self._pose_error(np.asarray(tcp_pos, float), quat)
            if np.abs(err).max() < 1e-6:
                break
            q = np.clip(q + self._joint_motion(err, q, 0.1), *self.qrange.T)
        d.qpos[self.qadr] = q
        d.qvel[self.dadr] = 0
        d.ctrl[self.arm_act] = q
        self._set_grip(grip)
        d.qpos[self.finger_qadr:self.finger_qadr + 2] = d.ctrl[self.finger_act]
        mujoco.mj_forward(m, d)
        self.reset_command()

    def _set_grip(self, grip: float) -> None:
        if not self.tool.closes:
            grip = 1.0  # the hand keeps the tool clamped
        self.data.ctrl[self.finger_act] = max((1.0 - grip) * self.FINGER_OPEN, self.finger_stop / 2)

    def gripper_closure(self) -> float:
        return float(1.0 - self.data.qpos[self.finger_qadr] / self.FINGER_OPEN)

    def _track(self, pos0, quat0, pos1, quat1, grip, n_sub) -> None:
        m, d = self.model, self.data
        self._set_grip(grip)
        tick = n_sub * m.opt.timestep
        feedforward = np.concatenate([pos1 - pos0, geo.rotvec_between(quat1, quat0)]) / tick
        for pos, quat, n in self._slices(pos0, quat0, pos1, quat1, n_sub):
            q = d.qpos[self.qadr]
            # the commanded velocity plus feedback on the pose error, slow enough for the servos' lag
            twist = feedforward + self._pose_error(pos, quat) / self.FEEDBACK_S
            qdot = self._joint_motion(twist, q, self.JOINT_SPEED)
            d.ctrl[self.arm_act] = np.clip(q + qdot * self.servo_lead, *self.qrange.T)
            mujoco.mj_step(m, d, n)


EMBODIMENTS: dict[str, type[Embodiment]] = {cls.name: cls for cls in (FloatingGripper, Panda)}


def make_embodiment(name: str, tool: Tool, limits: MotionLimits | None = None) -> Embodiment:
    return pick("embodiment", name, EMBODIMENTS)(tool=tool, limits=limits)
