"""The hammer test (paper, section VI): strike the nail with the held hammer.

The motion knows the tool only through its geometry (which parts are joined to the handle, where their
surfaces are), never which construction it is, so a hammer fails only because the physics says so.
"""

from __future__ import annotations

import numpy as np

from ...control._tool import intact
from ...control.grasping import part_world_mesh
from ...control.motions import (
    CLOSE,
    REACH_IK_ANGLE_TOL,
    REACH_IK_TOL,
    Arm,
    MotionResult,
    Status,
    move_to,
    waypoints,
)
from ...control.pose import Pose
from ...control.primitives import tool_parts
from ...control.tool_test import HeldTool, Plan, Stage, ToolTest, run_tool_test
from ...sim.boundary import ToolEnv
from .geometry import STRIKE_DEPTH, STRIKE_HEIGHT, STRIKE_HOLD, STRIKE_SPEED, strike_face, tool_rotation

#: The joint-speed bound of the controller during the blow [rad/s] (its speed: :data:`.geometry.STRIKE_SPEED`).
STRIKE_JOINT_SPEED = 8.0
#: Speed [m/s] of the lift back to the ready pose between blows.
MOVE_SPEED_UP = 0.3
#: After the press, the command eases back to the hand over this long [s] (see :func:`_ease_off`).
EASE_OFF_TIME = 0.3
#: The swing's joint path is traced with the IK in steps of SWING_TRACE_STEP [m] along the line from above the
#: nail to the bottom of the blow; a step that moves a joint more than SWING_JUMP [rad] is a change of arm
#: posture (a 7-joint arm holds one hand pose in a family of postures, and the family followed from one end
#: of a line can end before the other). A blow that crosses one asks the wrist for far more than its torque
#: (Sawyer: 0.6 rad in 2 mm, 7x the 9 N m of its wrist joints, the hand 2 cm off the line at the nail).
SWING_TRACE_STEP = 0.002
SWING_JUMP = 0.1
#: Directions [deg] of the handle in the horizontal plane tried for the blow, relative to the line from the
#: robot's base to the nail.
STRIKE_HEADINGS_DEG = (0.0, 30.0, -30.0, 60.0, -60.0, 90.0, -90.0, 120.0, -120.0, 150.0, -150.0, 180.0)


def _strike_face(env: ToolEnv, handle_part: str, grip: np.ndarray):
    """The striking face of the held hammer (:func:`.geometry.strike_face` on the parts' meshes): its outward
    normal (3,) and the point (3,) aimed at in the world, and the handle's direction (3,) from the grip."""
    heads = [p for p in tool_parts(env, handle_part) if p != handle_part]
    points = np.vstack([part_world_mesh(env, p).vertices for p in heads])
    handle_points = np.asarray(part_world_mesh(env, handle_part).vertices)
    return strike_face(points, handle_points, grip, _joint_point(env, handle_part, heads, points))


def _joint_point(env: ToolEnv, handle_part: str, heads: list[str], points: np.ndarray) -> np.ndarray:
    """Where the head meets the handle: the handle's engaged magnet (else the head point nearest the handle)."""
    data, model = env.mj_data, env.mj_model
    for pair in env.magnets.pairs:
        if (
            pair.state == "engaged"
            and {pair.a.part, pair.b.part} & {handle_part}
            and {pair.a.part, pair.b.part} & set(heads)
        ):
            magnet = pair.a if pair.a.part == handle_part else pair.b
            return data.site_xpos[model.site(magnet.site).id].copy()
    handle_points = np.asarray(part_world_mesh(env, handle_part).vertices)
    distances = np.linalg.norm(points[:, None, :] - handle_points[None, :, :], axis=2)
    return points[np.unravel_index(np.argmin(distances), distances.shape)[0]]


class Strike(ToolTest):
    """The hammer's test on the skeleton of :mod:`toolmacgyver.control.tool_test` (see :func:`strike`)."""

    unreachable = (
        "no heading of the handle puts the hammer's face over the nail with a swing the arm can follow"
    )
    settle_steps = 0  # the blows end with the hammer eased off the nail

    def __init__(self, *, speed: float, max_blows: int, headings_deg: tuple[float, ...]):
        self.speed, self.max_blows, self.headings_deg = speed, max_blows, tuple(headings_deg)

    def prepare(self, env: ToolEnv, tool: HeldTool) -> dict:
        normal, face, handle = _strike_face(env, tool.handle, tool.site.position)
        part = tool.part
        return {
            "target": _nail_top(env),
            "face_part": part.inverse().apply(face),
            "normal_part": part.rotation.T @ normal,
            "handle_axis_part": part.rotation.T @ handle,
            "grip": tool.site.position,
            "handle": tool.handle,
        }

    def plan(self, env: ToolEnv, tool: HeldTool, heading: np.ndarray, context: dict, option=None):
        rotation = tool_rotation(context["normal_part"], context["handle_axis_part"], heading)
        poses = []
        for height in (STRIKE_HEIGHT + 0.05, STRIKE_HEIGHT, -STRIKE_DEPTH):
            origin = context["target"] + np.array([0.0, 0.0, height]) - rotation @ context["face_part"]
            poses.append(Pose.from_matrix(origin, rotation).compose(tool.part_from_site))
        return [Stage(name, pose) for name, pose in zip(("above", "ready", "bottom"), poses, strict=True)]

    def feasible(self, env: ToolEnv, arm: Arm, plan: Plan, context: dict) -> Plan | None:
        if _Swing.plan(arm, plan.pose("above"), plan.pose("bottom")) is None:
            return None  # no swing the arm can follow from above the nail at this heading
        return plan

    def approach(self, env: ToolEnv, arm: Arm, plan: Plan, context: dict, record) -> MotionResult | None:
        """Turn the tool over where it is (clear of the table), come above the nail, take a posture that can
        follow the swing, and come to the ready height; every move paced to the joints' torque limits."""
        above, ready, bottom = plan.pose("above"), plan.pose("ready"), plan.pose("bottom")
        turn = Pose(context["grip"], above.quat_wxyz)
        swing = None
        for name, pose in (("turn", turn), ("above", above), ("posture", above), ("ready", ready)):
            if name == "posture":  # the swing from the posture the arm came in, else turn the arm into one
                swing = _Swing.plan(arm, above, bottom, start=arm.controller.goal_joints)
                if swing is None:
                    return record.result(
                        Status.UNREACHABLE,
                        "no swing the arm can follow from above the nail",
                        heading_deg=plan.heading_deg,
                    )
            moved = move_to(
                env,
                pose,
                gripper=CLOSE,
                arm=arm,
                tolerance=0.01,
                angle_tolerance=0.05,
                settle_steps=30,
                posture=None if swing is None else swing.at(pose),
                paced=True,
            )
            if not moved.ok:
                return record.failure_of(moved, f"during {name}", heading_deg=plan.heading_deg)
        heads = [p for p in tool_parts(env, context["handle"]) if p != context["handle"]]
        if not heads:
            return record.result(
                Status.BROKE, "the head came off before the blow", heading_deg=plan.heading_deg
            )
        context.update(swing=swing, head_body=env.part_body_ids[heads[0]])
        context["depth_before"] = env.fixture.measure(env.mj_data)["nail_depth"]
        return None

    def perform(self, env: ToolEnv, arm: Arm, plan: Plan, context: dict, record) -> MotionResult | None:
        """Up to :attr:`max_blows` blows along the swing, each eased off, until the nail is in or the tool is
        not whole."""
        ready, bottom, swing = plan.pose("ready"), plan.pose("bottom"), context["swing"]
        controller = arm.controller
        saved_speed = controller.max_joint_speed
        context["impact_speeds"], context["blows"] = [], 0
        try:
            while context["blows"] < self.max_blows:
                context["blows"] += 1
                controller.max_joint_speed = STRIKE_JOINT_SPEED
                speed = _blow(env, arm, ready, bottom, self.speed, context["head_body"], swing)
                context["impact_speeds"].append(speed)
                controller.max_joint_speed = saved_speed
                _ease_off(env, arm, bottom, swing)
                if env._check_success() or not intact(env, context["handle"]):
                    break
                lift = waypoints(arm.commanded_pose, ready, period=controller.period, speed=MOVE_SPEED_UP)
                arm.follow(lift, CLOSE, joints=[swing.at(pose) for pose in lift])
        finally:
            controller.max_joint_speed = saved_speed
            controller.hold_current()
        return None

    def finish(self, env: ToolEnv, arm: Arm, plan: Plan, context: dict) -> None:
        lifted = move_to(
            env,
            arm.site_pose.translated([0, 0, 0.1]),
            gripper=CLOSE,
            arm=arm,
            tolerance=0.02,
            angle_tolerance=0.1,
        )
        context["lifted"] = lifted.ok

    def measure(self, env: ToolEnv, plan: Plan, context: dict) -> dict:
        depth = env.fixture.measure(env.mj_data)["nail_depth"]
        return {
            "nail_depth": depth,
            "driven": depth - context["depth_before"],
            "impact_speeds": context["impact_speeds"],
            "blows": context["blows"],
            "lifted": context["lifted"],
        }

    def missed(self, env: ToolEnv, details: dict) -> str:
        return (
            f"the nail went in {details['nail_depth'] * 1e3:.1f} mm of "
            f"{env.fixture.spec.success_depth * 1e3:.0f}"
        )


def strike(
    env: ToolEnv,
    handle_part: str,
    *,
    speed: float = STRIKE_SPEED,
    max_blows: int = 3,
    headings_deg: tuple[float, ...] = STRIKE_HEADINGS_DEG,
    arm: Arm | None = None,
) -> MotionResult:
    """Swing the held hammer down onto the nail and report whether it was driven with the tool intact.

    The head's striking face (see :func:`_strike_face`) is turned to face down and brought above the nail with
    the handle level, then the grip is driven down at ``speed`` [m/s] to :data:`STRIKE_DEPTH` below the nail
    head and held there briefly, up to ``max_blows`` times until the nail is in. The moves there are paced to
    the joints' torque limits, and the blow follows a joint path traced along its line (:class:`_Swing`); when
    the arm's posture above the nail cannot follow the line down without a change of posture, the arm is
    first turned, in place, into one that can. ``ok`` is the environment's
    success check (nail driven at least the spec's ``success_depth`` and no magnet joint broken since the
    reset).

    ``details``: ``nail_depth`` [m], ``driven`` [m], ``peak_loads`` (pair -> [N], over the blows),
    ``impact_speeds`` [m/s] of the head just before the nail first moved, per blow, ``blows``,
    ``heading_deg`` (the handle's direction relative to the line from the robot to the nail; the first
    reachable of ``headings_deg`` is used).
    """
    test = Strike(speed=speed, max_blows=max_blows, headings_deg=headings_deg)
    return run_tool_test(test, env, handle_part, arm=arm)


class _Swing:
    """The arm's joint path along the vertical line of the blow, from above the nail to the bottom.

    The blow follows it step by step (the controller's IK starts each step at the path's joints), so the arm
    keeps one posture and the hand stays on the line.
    """

    def __init__(self, top: Pose, bottom: Pose, joints: np.ndarray):
        self.top, self.bottom = top, bottom
        self.joints = np.asarray(joints, dtype=float)  # (k + 1, n), top to bottom, evenly spaced
        self.fractions = np.linspace(0.0, 1.0, len(self.joints))

    @classmethod
    def plan(cls, arm: Arm, top: Pose, bottom: Pose, *, start: np.ndarray | None = None) -> _Swing | None:
        """The path traced down from ``start`` (n,) [rad], the arm's posture at ``top`` (default: the offline
        IK's); when that one has to change posture on the way (:data:`SWING_JUMP`), the path traced up from
        the bottom (the arm is then turned into that posture above the nail). None when neither is
        continuous."""
        ik = arm.controller.ik
        down = None
        if start is None:
            reached = arm.reach(top)
            start = np.asarray(reached.q) if reached.converged else None
        if start is not None:
            down, ok = cls._trace(ik, top, bottom, np.asarray(start, dtype=float))
            if ok:
                return cls(top, bottom, down)
        ends = [] if down is None else [down[-1]]
        end = arm.reach(bottom)
        if end.converged:
            ends.append(np.asarray(end.q))
        for q_end in ends:
            up, ok = cls._trace(ik, bottom, top, q_end)
            if ok:
                return cls(top, bottom, up[::-1])
        return None

    @staticmethod
    def _trace(ik, start: Pose, end: Pose, q: np.ndarray) -> tuple[np.ndarray, bool]:
        """IK solutions (k + 1, n) along the line from ``start`` (where ``q`` is a solution) to ``end``, and
        whether every step converged without a posture change."""
        distance = float(np.linalg.norm(end.position - start.position))
        count = max(2, int(np.ceil(distance / SWING_TRACE_STEP)))
        path, ok = [np.asarray(q, dtype=float)], True
        for pose in start.interpolate(end, np.arange(1, count + 1) / count):
            result = ik.solve(pose, path[-1], position_tol=REACH_IK_TOL, orientation_tol=REACH_IK_ANGLE_TOL)
            ok = ok and result.converged and float(np.abs(result.q - path[-1]).max()) <= SWING_JUMP
            path.append(np.array(result.q))
        return np.array(path), ok

    def at(self, pose: Pose) -> np.ndarray:
        """The path's joints (n,) [rad] at the height of ``pose`` on the line (clipped to its ends)."""
        line = self.bottom.position - self.top.position
        fraction = float(np.clip((pose.position - self.top.position) @ line / (line @ line), 0.0, 1.0))
        return np.array([np.interp(fraction, self.fractions, j) for j in self.joints.T])


def _blow(
    env: ToolEnv, arm: Arm, ready: Pose, bottom: Pose, speed: float, head_body: int, swing: _Swing
) -> float:
    """One blow: from ``ready`` down to ``bottom`` at constant ``speed`` [m/s] along ``swing``, then a short
    press; returns the head's speed [m/s] just before the nail first moved (0 if it did not)."""
    data = env.mj_data
    depth = env.fixture.measure(data)["nail_depth"]
    distance = float(np.linalg.norm(bottom.position - ready.position))
    count = max(2, int(np.ceil(distance / (speed * arm.controller.period))))
    line = ready.interpolate(bottom, np.arange(1, count + 1) / count)
    hold = int(np.ceil(STRIKE_HOLD / arm.controller.period))
    impact = 0.0
    for pose in [*line, *[bottom] * hold]:
        before = _body_speed(env, head_body)
        arm.controller.seed(swing.at(pose))
        arm.step(pose, CLOSE)
        if impact == 0.0 and env.fixture.measure(data)["nail_depth"] > depth + 1e-4:
            impact = before
    return impact


def _ease_off(env: ToolEnv, arm: Arm, bottom: Pose, swing: _Swing) -> None:
    """End the press after a blow gradually: the command moves from ``bottom`` (below the nail's head) back
    to where the hand is over :data:`EASE_OFF_TIME`, then holds there. Letting go of the press in one step
    springs the bent magnet joint back: 10 N, breaking a joint the blow itself loaded with 6 N (measured)."""
    count = max(1, int(np.ceil(EASE_OFF_TIME / arm.controller.period)))
    for pose in bottom.interpolate(arm.site_pose, np.arange(1, count + 1) / count):
        arm.controller.seed(swing.at(pose))
        arm.step(pose, CLOSE)
    arm.controller.hold_current()


def _nail_top(env: ToolEnv) -> np.ndarray:
    data, model = env.mj_data, env.mj_model
    geom = model.geom("fixture_nail_head0").id
    return data.geom_xpos[geom] + [0.0, 0.0, model.geom_size[geom][1]]


def _body_speed(env: ToolEnv, body: int) -> float:
    """Linear speed [m/s] of a body's origin (from MuJoCo's body velocity, world frame)."""
    import mujoco

    velocity = np.zeros(6)
    mujoco.mj_objectVelocity(env.mj_model, env.mj_data, mujoco.mjtObj.mjOBJ_BODY, body, velocity, 0)
    return float(np.linalg.norm(velocity[3:]))
