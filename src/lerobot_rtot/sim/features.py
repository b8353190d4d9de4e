"""Names of the state and action entries as LeRobot sees them.

LeRobot's rollout passes only scalar features ending in `.pos` or `.vel` to a policy, so the pose matrix
entries are `.pos` and the twist components `.vel`; the gripper is a position in both.
"""

STATE_NAMES: tuple[str, ...] = (*(f"ee.m{r}{c}.pos" for r in range(4) for c in range(4)), "gripper.pos")
ACTION_NAMES: tuple[str, ...] = ("ee.vx.vel", "ee.vy.vel", "ee.vz.vel", "ee.wx.vel", "ee.wy.vel", "ee.wz.vel",
                                 "gripper.pos")
