"""What differs between the closed-loop families in ``rgg bench fuzz``, one kit per family (the
``fuzz_kit`` part of ``rgg_ros.families``): the bad states only that task has, the steps and goals
its states carry, the plan defects its simulator must refuse, and how a plan for its simulator
looks. ``ClosedLoopCaseMaker`` and ``ClosedLoopFuzzer`` ask the kit and never the family name.

The case half is plain python; the simulator half imports its message builders when called.
"""
from __future__ import annotations

import numpy as np

from rgg_ros.domains.locomotion import MIN_ROOT_Z

OFF_TABLE_M = 5.0                  # a block moved this far off the table
FLOATING_M = 0.5                   # a free block lifted this far into the air
BEYOND_LIMIT_RAD = 0.5             # a joint moved this far past its limit (beyond any soft-limit margin)
HOPPER_BEYOND_LIMIT_RAD = 2.0      # locomotion limits are soft (the data go 0.75 rad past them)
STATE_NAMES_OF_ANOTHER_TASK = ("root_z", "root_angle", "thigh", "leg", "foot", "root_vx", "root_vz", "root_vangle",
                               "thigh_vel", "leg_vel", "foot_vel")
STACKING_NAMES = tuple(f"joint_{j}" for j in range(1, 8)) + tuple(
    f"block{b}_{f}" for b in range(4) for f in ("x", "y", "z", "qx", "qy", "qz", "qw", "attached"))
TRAJECTORY_DEFECTS = {   # defect -> what the simulator must do with it: refuse (True) or take / ignore it (False)
    "NaN position": True, "inf position": True, "huge point count": True, "wrong joint names": True,
    "a point with too few values": True, "times going backwards": True, "span of years": True,
    "stamp of a state never published": True, "empty": False, "valid": False, "beyond the limits": False}
LOCOMOTION_DEFECTS = {"NaN effort": True, "NaN velocity": True, "efforts of the wrong size": True}
PAST_LIMITS = 10.0                 # a plan value no joint or torque takes ("beyond the limits")


class LocomotionKit:
    """Hopper, Walker2d, HalfCheetah: the plan is the actuated joints' positions, velocities and
    torques at every control step."""

    goal_without_goals = ("goal label on a task without goals", "either")   # the label is read and not used
    trajectory_defects = dict(TRAJECTORY_DEFECTS, **LOCOMOTION_DEFECTS)

    def __init__(self, domain):
        self.domain = domain
        self.names = tuple(domain.layout.observations)
        self._joints = None

    # ------------------------------------------------------------------ cases
    def names_of_another_task(self, values: list) -> tuple[list, tuple]:
        return values, STACKING_NAMES[:len(values)]

    def bad_value_options(self, rng: np.random.Generator) -> list:
        """(what, edit of the state's values) of the bad states only this task has."""
        names = self.names
        joint = str(rng.choice([n for n in names if n.endswith(("thigh", "leg", "foot"))
                                or n in ("bthigh", "fthigh", "bshin", "fshin", "bfoot", "ffoot")]))
        k = names.index(joint)
        robot = self.domain.robot
        sign = float(rng.choice([-1.0, 1.0]))
        options = [(f"{joint} {HOPPER_BEYOND_LIMIT_RAD:g} rad past its limit",
                    lambda v: v.__setitem__(k, (3.0 if sign > 0 else -4.0) + sign * HOPPER_BEYOND_LIMIT_RAD)),
                   ("root_z -5 (under the floor)", lambda v: v.__setitem__(0, -5.0)),
                   (f"root_z {MIN_ROOT_Z[robot] - 0.05:.3g} (torso in the floor)",
                    lambda v: v.__setitem__(0, MIN_ROOT_Z[robot] - 0.05)),
                   ("root_vx 1e4", lambda v: v.__setitem__(names.index("root_vx"), 1e4))]
        if robot != "halfcheetah":   # its root_z is relative to the start height: zero is standing
            options.append(("all-zero state (torso in the floor)", lambda v: v.__setitem__(slice(None), [0.0] * len(v))))
        return options

    def valid_step(self, rng: np.random.Generator) -> int:
        return int(rng.integers(0, 1000))

    # ------------------------------------------------------------------ plans to the simulator
    def joints(self):
        if self._joints is None:
            from rgg_ros.nodes.closed_loop_outputs import ClosedLoopMessages

            self._joints = ClosedLoopMessages(self.domain).joints
        return self._joints

    def plan_start(self, state: np.ndarray, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(the plan's first positions, the state's) to compare: every actuated joint."""
        return positions, state[list(self.joints().position_index)]

    def simulator_plan(self, state: np.ndarray) -> tuple[list, list, list | None, list | None, int]:
        """(joint names, positions, velocities, torques, step in ns) of a valid plan from ``state``."""
        from rgg_ros.interface.messages import NS_PER_S

        j = self.joints()
        rows = [[float(state[i]) for i in j.position_index] for _ in range(4)]
        vel = [[float(state[i]) for i in j.velocity_index] for _ in range(4)]
        eff = [[0.0] * len(j.joints) for _ in range(4)]
        return list(j.joints), rows, vel, eff, round(float(self.domain.control_dt) * NS_PER_S)

    def past_the_limits(self, rows: list, eff: list | None) -> tuple[list, list | None]:
        """The plan with torques past the action space (clipped and reported by the simulator)."""
        return rows, [[PAST_LIMITS] * len(eff[0]) for _ in rows]

    def gripper_part(self, state: np.ndarray, stamp_ns: int):
        """The plan's part beside the joints' (None: it has none)."""
        return None


class StackingKit:
    """Kuka block stacking: the plan is the arm's joint targets every 4 control steps, and the
    gripper's part (which blocks are held), paired with it by stamp."""

    goal_without_goals = ("goal order [0, 1, 2, 3] to a task without goals", "refuse")   # a goal-less task refuses one
    trajectory_defects = TRAJECTORY_DEFECTS
    KNOTS, STRIDE = 32, 4          # the plan sent to the simulator: its knots, control steps per knot

    def __init__(self, domain):
        self.domain = domain
        self.names = tuple(domain.layout.observations)
        kin = domain.kinematics
        self.lower, self.upper = np.asarray(kin.lower, float), np.asarray(kin.upper, float)

    # ------------------------------------------------------------------ cases
    def names_of_another_task(self, values: list) -> tuple[list, tuple]:
        return (values + [0.0] * 11)[:11], STATE_NAMES_OF_ANOTHER_TASK

    def bad_value_options(self, rng: np.random.Generator) -> list:
        """(what, edit of the state's values) of the bad states only this task has."""
        j = int(rng.integers(len(self.lower)))
        b, c = (int(v) for v in rng.choice(4, size=2, replace=False))
        base = 7 + 8 * b
        return [
            (f"joint_{j + 1} {BEYOND_LIMIT_RAD} rad above its limit",
             lambda v: v.__setitem__(j, float(self.upper[j]) + BEYOND_LIMIT_RAD)),
            (f"joint_{j + 1} {BEYOND_LIMIT_RAD} rad below its limit",
             lambda v: v.__setitem__(j, float(self.lower[j]) - BEYOND_LIMIT_RAD)),
            (f"block{b} inside block{c}", lambda v: v.__setitem__(slice(base, base + 3), v[7 + 8 * c:7 + 8 * c + 3])),
            (f"block{b} sunk into the table", lambda v: v.__setitem__(base + 2, -0.05)),
            (f"block{b} {OFF_TABLE_M:g} m off the table", lambda v: v.__setitem__(base, v[base] + OFF_TABLE_M)),
            (f"block{b} quaternion all zero", lambda v: v.__setitem__(slice(base + 3, base + 7), [0.0] * 4)),
            (f"block{b} attached 0.5", lambda v: v.__setitem__(base + 7, 0.5)),
            (f"block{b} and block{c} held at once", lambda v: (v.__setitem__(base + 7, 1.0),
                                                               v.__setitem__(7 + 8 * c + 7, 1.0))),
            (f"block{b} free {FLOATING_M:g} m up", lambda v: (v.__setitem__(base + 2, v[base + 2] + FLOATING_M),
                                                              v.__setitem__(base + 7, 0.0)))]

    def valid_step(self, rng: np.random.Generator) -> int:
        return int(rng.choice([0, 128, 256]))   # the first control step of a plan

    # ------------------------------------------------------------------ plans to the simulator
    def plan_start(self, state: np.ndarray, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(the plan's first positions, the state's) to compare: the arm's joints."""
        from rgg_ros.interface.stacking_messages import N_ARM_JOINTS

        return positions[:N_ARM_JOINTS], state[:N_ARM_JOINTS]

    def simulator_plan(self, state: np.ndarray) -> tuple[list, list, list | None, list | None, int]:
        """(joint names, positions, no velocities, no torques, step in ns) of a valid plan from ``state``."""
        from rgg_ros.interface.messages import NS_PER_S
        from rgg_ros.interface.stacking_messages import ARM_JOINTS, N_ARM_JOINTS

        row = list(state[:N_ARM_JOINTS])
        rows = [list(row) for _ in range(self.KNOTS)]
        return list(ARM_JOINTS), rows, None, None, round(self.STRIDE * float(self.domain.control_dt) * NS_PER_S)

    def past_the_limits(self, rows: list, eff: list | None) -> tuple[list, list | None]:
        """The plan with a joint target past its limit (clipped and reported by the simulator)."""
        for r in rows[1:]:
            r[0] = PAST_LIMITS
        return rows, eff

    def gripper_part(self, state: np.ndarray, stamp_ns: int):
        """A valid gripper part: every block kept as the state holds it."""
        from rgg_ros.interface.stacking_messages import attach_trajectory

        knots = np.tile(np.asarray(state, dtype=np.float64), (self.KNOTS, 1))
        return attach_trajectory(knots, self.STRIDE, float(self.domain.control_dt), "map", stamp_ns)

