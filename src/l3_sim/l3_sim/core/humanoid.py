"""The humanoid stabilisation task of the paper's Experiment 2 (Sec. 5.2), in PyBullet.

Model (``nao_model``): built by code from the SimSpark/RoboCup 3D "nao" dimensions and masses
(``docs/reference.md#the-humanoid``), primitive shapes only. The torso (box 0.10 x 0.10 x 0.18 m,
1.2171 kg) carries the neck, head (sphere r 0.065 m), both arms and the hip yaw/roll parts as
rigid masses; each leg has a thigh (box 0.07 x 0.07 x 0.14, 0.275 kg), a shank (box 0.08 x
0.07 x 0.11, 0.225 kg) and a foot (box 0.08 x 0.16 x 0.02, 0.2 kg, with the 0.125 kg ankle part
at its joint). Hip axis 0.115 m below and 0.01 m behind the torso centre, 0.055 m to each
side; hip to knee 0.12 m, knee to ankle 0.10 m, ankle to sole 0.05 m. Total 4.6071 kg; standing
height 0.605 m (sole to the top of the head).

Joints: hip, knee and ankle pitch, left = right, position controlled (PyBullet's motor with a
torque limit); every other joint is fixed. Sign convention (SimSpark's, whose limits are used):
viewed from the robot's left, anticlockwise is positive for each joint's child relative to its
parent, so hip > 0 swings the thigh forward (flexion), knee < 0 bends it, ankle > 0 lifts the
toes; with the feet flat the torso's pitch is ankle + knee + hip (forward lean positive).
Limits: hip [-25, 100] deg, knee [-130, 1], ankle [-45, 75].

Task (the paper's 7 actions): every control cycle (``control_s`` = 20 ms) one action moves
the target angle of one joint by +-0.5 deg (``hip+``, ``hip-``, ``knee+``, ``knee-``,
``ankle+``, ``ankle-``) or does nothing (``none``). Start: standing straight with the whole
body leaning by an angle ~ U[-20, 20] deg at the ankle (feet flat; ``start_lean_deg``), drawn
again while it lies inside the goal band (``start_outside_goal``), so that no goal is counted
for a start. The paper leaves open, and these settings choose (``HumanoidSettings``):

* goal ("equilibrium"): torso pitch within +-``goal_pitch_deg`` of upright and its rate below
  ``goal_rate`` rad/s while standing (``goal: torso``), or the whole body's lean, the line from
  the ankle axis to the centre of mass, within that band and turning slower than that
  (``goal: com``); reward +1 there, -1 on every other step;
* ``after_goal`` / ``after_fall``: ``restart`` (a new random lean, the 120 s episode goes on, so
  an episode counts how many times the robot reached equilibrium, Fig. 8's y axis) or ``end``
  (the episode ends there); a fall is the torso pitched beyond ``fall_pitch_deg`` or its
  centre below ``fall_height`` m;
* the episode is ``episode_s`` = 120 s of control cycles (6000 decisions);
* state ``(ankle, knee, hip, torso_pitch, torso_pitch_rate)``: the measured joint angles and
  the torso's pitch in rad, its pitch rate in rad/s.

Speed: ``num_trials`` robots share one DIRECT physics world (collisions between robots are
filtered out, each robot touches only the ground), stepped at ``physics_hz`` (50 Hz:
SimSpark's own 20 ms step) with the ``solver`` chosen (Bullet's MLCP Dantzig by default: at
50 Hz it holds the motors' targets better than PyBullet's default solver with 20 sweeps at
100 Hz, for half the cost); the per-robot calls of a step are bound to the world once and
the torso pitch of all robots is computed in one numpy expression. See README for the
measured cost.
"""

from __future__ import annotations

import contextlib
import os
import sys
from dataclasses import dataclass, replace
from functools import partial

import numpy as np

from l3_common.limits import MAX_ROBOTS
from l3_sim.core.domain import (
    ResetResult,
    StepResult,
    check_first_trial,
    check_num_trials,
    reset_streams,
    validate_actions,
    with_options,
)
from l3_sim.core.scene import IDENTITY, Shape

DEG = np.pi / 180.0
ACTION_NAMES = ("hip+", "hip-", "knee+", "knee-", "ankle+", "ankle-", "none")
STATE_NAMES = ("ankle", "knee", "hip", "torso_pitch", "torso_pitch_rate")
JOINTS = ("hip", "knee", "ankle")  # per leg, in the model's link order
JOINT_LIMITS_DEG = {"hip": (-25.0, 100.0), "knee": (-130.0, 1.0), "ankle": (-45.0, 75.0)}
# action -> (joint index in JOINTS, target change in deg); none moves nothing
ACTION_DELTAS = {"hip+": (0, 0.5), "hip-": (0, -0.5), "knee+": (1, 0.5), "knee-": (1, -0.5),
                 "ankle+": (2, 0.5), "ankle-": (2, -0.5)}  # fmt: skip
AFTER = ("restart", "end")
SOLVERS = ("dantzig", "sequential_impulse")
LEGS = ("merged", "two")
# what "equilibrium" reads (``HumanoidSettings.goal``): the torso's pitch (the state's, Eq. 15's
# "leaning") | the whole body's lean: the centre of mass over the ankle axis
GOALS = ("torso", "com")
GROUND_GROUP, ROBOT_GROUP = 1, 2  # collision filter bits: robots touch the ground, not each other


@dataclass(frozen=True)
class Part:
    """A rigid mass of the model: name, kg, centre relative to its link's joint (x fwd, y left, z up)."""

    name: str
    mass: float
    centre: tuple[float, float, float]
    box: tuple[float, float, float] | None = None  # full extents (m); None: a sphere or a point
    radius: float = 0.0


@dataclass(frozen=True)
class NaoModel:
    """Per link (``torso``, then per leg ``thigh``, ``shank``, ``foot``) its parts; joint
    positions relative to the parent link's joint (the torso's reference is its centre)."""

    torso: tuple[Part, ...]
    thigh: tuple[Part, ...]
    shank: tuple[Part, ...]
    foot: tuple[Part, ...]
    hip_offset: tuple[float, float, float]  # from the torso centre, left leg (+y); right mirrors
    knee_offset: tuple[float, float, float]
    ankle_offset: tuple[float, float, float]
    sole_below_ankle: float

    def parts(self) -> list[Part]:
        return [*self.torso, *(p for _ in range(2) for p in (*self.thigh, *self.shank, *self.foot))]

    @property
    def total_mass(self) -> float:
        return float(sum(p.mass for p in self.parts()))

    @property
    def standing_height(self) -> float:
        """Sole to the top of the head, legs straight (m)."""
        head = max(p.centre[2] + p.radius for p in self.torso)
        legs = -self.hip_offset[2] - self.knee_offset[2] - self.ankle_offset[2] + self.sole_below_ankle
        return float(head + legs)


def nao_model() -> NaoModel:
    """SimSpark's nao (naoleg.rsg, naorobottypes.rb type 0; masses cross-checked with magmapy)."""
    half_torso = 0.09
    torso = (
        Part("torso", 1.2171, (0.0, 0.0, 0.0), box=(0.10, 0.10, 0.18)),
        Part("neck", 0.05, (0.0, 0.0, half_torso + 0.0)),
        Part("head", 0.35, (0.0, 0.0, 0.22 - 0.065), radius=0.065),  # head top 0.22 above the centre
        # arms hanging at the sides: shoulder, upper arm, elbow, lower arm (each side)
        *(
            Part(f"{side}_{name}", m, (0.0, y, z))
            for side, y in (("l", 0.098), ("r", -0.098))
            for name, m, z in (
                ("shoulder", 0.07, 0.075),
                ("upper_arm", 0.15, 0.03),
                ("elbow", 0.035, -0.015),
                ("lower_arm", 0.2, -0.07),
            )
        ),
        # hip yaw-pitch and hip roll parts sit at the hip axes (their joints are fixed)
        *(Part(f"{side}_hip", 0.09 + 0.125, (-0.01, y, -0.115)) for side, y in (("l", 0.055), ("r", -0.055))),
    )
    thigh = (Part("thigh", 0.275, (0.0, 0.0, -0.04), box=(0.07, 0.07, 0.14)),)
    shank = (Part("shank", 0.225, (0.0, 0.0, -0.045), box=(0.08, 0.07, 0.11)),)
    foot = (
        Part("foot", 0.2, (0.0, 0.0, -0.04), box=(0.16, 0.08, 0.02)),
        Part("ankle", 0.125, (0.0, 0.0, 0.0)),
    )
    return NaoModel(torso, thigh, shank, foot, hip_offset=(-0.01, 0.055, -0.115), knee_offset=(0.0, 0.0, -0.12),
                    ankle_offset=(0.0, 0.0, -0.10), sole_below_ankle=0.05)  # fmt: skip


# drawn only (renders and markers): boxes for the arms, whose masses the physics keeps as points
ARM_BOXES = (("upper_arm", (0.06, 0.06, 0.09), 0.03), ("lower_arm", (0.05, 0.05, 0.11), -0.07))
ARM_Y = 0.098  # the arms' parts hang at the torso's sides (nao_model)
GREY, BLUE, DARK = (0.75, 0.75, 0.8, 1.0), (0.25, 0.4, 0.8, 1.0), (0.2, 0.2, 0.3, 1.0)


def visual_parts(model: NaoModel, legs: str) -> dict[str, tuple[tuple[Part, tuple[float, ...]], ...]]:
    """What is drawn of each link (``torso``, ``thigh``, ``shank``, ``foot``), relative to its joint,
    with a colour: the solid parts, the arms as boxes at the torso's sides, and with ``merged``
    legs both legs and both feet at their places (the physics merges them into one sagittal
    leg; these shapes have no mass and no collision)."""
    torso = [(p, GREY) for p in model.torso if p.box is not None or p.radius > 0]
    for side in (1.0, -1.0):
        for name, box, z in ARM_BOXES:
            torso.append((Part(name, 0.0, (0.0, side * ARM_Y, z), box=box), GREY))
    out = {"torso": tuple(torso)}
    colours = {"thigh": BLUE, "shank": BLUE, "foot": DARK}
    for link in ("thigh", "shank", "foot"):
        parts = [p for p in getattr(model, link) if p.box is not None]
        if legs == "merged":  # the link's frame is on the body's midline: a leg at each hip
            parts = [replace(p, centre=(p.centre[0], side * model.hip_offset[1], p.centre[2]))
                     for side in (1.0, -1.0) for p in parts]  # fmt: skip
        out[link] = tuple((p, colours[link]) for p in parts)
    return out


@contextlib.contextmanager
def _quiet_stdout():
    """Silence the process's C-level standard output for the duration (file descriptor 1)."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


def _centre_of_mass(parts: tuple[Part, ...]) -> np.ndarray:
    masses = np.array([p.mass for p in parts])
    return (masses[:, None] * np.array([p.centre for p in parts])).sum(axis=0) / masses.sum()


@dataclass(frozen=True)
class HumanoidSettings:
    """Task and simulation settings (units: s, Hz, deg, rad/s, m, N m)."""

    control_s: float = 0.02  # SimSpark's 20 ms server cycle: one decision per cycle
    episode_s: float = 120.0  # the paper's episode length
    # SimSpark's own physics step ($serverSimulationStep = 0.02 s): one physics step per cycle
    physics_hz: float = 50.0
    # dantzig: Bullet's MLCP solver (exact per robot) | sequential_impulse: PyBullet's default,
    # solver_iterations Gauss-Seidel sweeps. A held 7-deg lean at 50 Hz: the ankle stays within
    # 0.2 deg with dantzig; with sequential_impulse it swings by 5 deg and the robot falls (README)
    solver: str = "dantzig"
    solver_iterations: int = 20
    joint_force: float = 10.0  # position motor torque limit, N m
    joint_gain: float = 1.0  # PyBullet position gain of the motors (0.3 lets the ankle give way)
    start_lean_deg: float = 20.0  # start: lean ~ U[-20, 20] deg at the ankle
    # a start inside the goal band (|lean| <= goal_pitch_deg, at rest) would count a goal for no
    # action at all: such a lean is drawn again from the robot's stream, so every goal is reached
    # by acting | false: keep the draw (about one start in ten is then a goal at +-20 / +-2 deg)
    start_outside_goal: bool = True
    # the goal: ``goal`` within +-goal_pitch_deg of upright, its rate below goal_rate rad/s.
    # torso: the torso's pitch and pitch rate | com: the lean of the line from the ankle axis to
    # the whole body's centre of mass (PyBullet's link masses and centres), its rate the change
    # over one control step
    goal: str = "torso"
    goal_pitch_deg: float = 2.0
    goal_rate: float = 0.2
    fall_pitch_deg: float = 50.0
    fall_height: float = 0.2  # torso centre height (m) below which the robot has fallen
    after_goal: str = "restart"
    after_fall: str = "restart"
    # merged: one sagittal leg carrying both legs' masses, its foot as wide as the stance (exact
    # for left = right commands without roll, half the contacts and links) | two: both legs
    legs: str = "merged"
    # m between neighbouring robots of one world along y (collisions between robots are filtered
    # either way). 1.0: the layout every committed experiment ran with; there robot 0 moves bit for
    # bit as a robot alone, the others as PyBullet's rounding at their place allows (the solver's
    # choices can amplify it). 0.0: every robot at the origin, each one bit for bit as alone
    # (the gymnasium environments' setting, l3_sim.envs)
    robot_spacing: float = 1.0
    gui: bool = False  # a PyBullet window instead of DIRECT (needs a display)

    def __post_init__(self) -> None:
        for name in ("after_goal", "after_fall"):
            if getattr(self, name) not in AFTER:
                raise ValueError(f"unknown {name} {getattr(self, name)!r}; expected one of {AFTER}")
        if self.legs not in LEGS:
            raise ValueError(f"unknown legs {self.legs!r}; expected one of {LEGS}")
        if self.solver not in SOLVERS:
            raise ValueError(f"unknown solver {self.solver!r}; expected one of {SOLVERS}")
        if self.goal not in GOALS:
            raise ValueError(f"unknown goal {self.goal!r}; expected one of {GOALS}")
        positive = ("control_s", "episode_s", "physics_hz", "joint_force", "joint_gain", "goal_pitch_deg",
                    "goal_rate", "fall_pitch_deg", "fall_height")  # fmt: skip
        for name in positive:
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
        if not (np.isfinite(self.robot_spacing) and self.robot_spacing >= 0):
            raise ValueError(f"robot_spacing must be a finite number >= 0, got {self.robot_spacing!r}")
        if not 0 <= self.start_lean_deg <= 45:
            raise ValueError("start_lean_deg must lie in [0, 45]")
        if self.start_outside_goal and self.start_lean_deg <= self.goal_pitch_deg:
            raise ValueError("start_outside_goal needs start_lean_deg > goal_pitch_deg (no start lies outside it)")
        if self.solver_iterations < 1:
            raise ValueError("solver_iterations must be >= 1")
        steps = self.control_s * self.physics_hz
        if abs(steps - round(steps)) > 1e-9 or round(steps) < 1:
            raise ValueError("physics_hz * control_s must be a whole number of physics steps >= 1")

    @property
    def physics_steps(self) -> int:
        return round(self.control_s * self.physics_hz)

    @property
    def max_steps(self) -> int:
        return round(self.episode_s / self.control_s)


class Humanoid:
    """``num_trials`` humanoids in one PyBullet world, stepped in lockstep (``l3_sim.core.domain``).

    The PyBullet client belongs to this object: ``close()`` (or garbage collection) disconnects it.
    """

    name = "humanoid"
    state_names = STATE_NAMES
    action_names = ACTION_NAMES
    joint_names = tuple(f"{side}_{j}_pitch" for side in ("left", "right") for j in JOINTS)

    def __init__(self, num_trials: int = 1, seed: int | None = None, settings: HumanoidSettings | None = None,
                 first_trial: int = 0):  # fmt: skip
        import pybullet
        from pybullet_utils.bullet_client import BulletClient

        check_num_trials(num_trials, MAX_ROBOTS)
        self.num_trials = num_trials
        # the experiment's index of robot 0: its streams (``TrialStreams``) and its place in the
        # world, so a world of robots k..k+n-1 (a shard) moves them as the experiment's world does
        self.first_trial = check_first_trial(first_trial)
        self.settings = s = settings or HumanoidSettings()
        self.seed = seed
        self.model = nao_model()
        self._pb = pybullet
        with _quiet_stdout():  # PyBullet's C code prints "argv[0]=" on every connect
            self._client = BulletClient(connection_mode=pybullet.GUI if s.gui else pybullet.DIRECT)
        # the calls made per robot per step, bound to this world once (BulletClient makes a new
        # functools.partial on every attribute access: about 2.3 us a call here)
        cid = self._client._client
        self._joint_states, self._base_pose, self._base_velocity, self._motor, self._step_world, self._links = (
            partial(f, physicsClientId=cid)
            for f in (pybullet.getJointStates, pybullet.getBasePositionAndOrientation, pybullet.getBaseVelocity,
                      pybullet.setJointMotorControl2, pybullet.stepSimulation, pybullet.getLinkStates)
        )  # fmt: skip
        self._spacing = s.robot_spacing  # m between robots along y (they never touch: collisions are filtered)
        self._legs = 1 if s.legs == "merged" else 2  # joints: hip, knee, ankle per leg
        self._motor_joints = list(range(3 * self._legs))
        self._force = s.joint_force * (2 // self._legs)  # a merged leg's motor drives both legs

        limits = np.array([JOINT_LIMITS_DEG[j] for j in JOINTS]) * DEG
        self._low, self._high = limits[:, 0], limits[:, 1]
        self.state_low = np.array([self._low[2], self._low[1], self._low[0], -np.pi, -50.0])
        self.state_high = np.array([self._high[2], self._high[1], self._high[0], np.pi, 50.0])
        # per action the joint it moves (-1: none) and by how much (rad)
        self._action_joint = np.array([ACTION_DELTAS[a][0] if a in ACTION_DELTAS else -1 for a in ACTION_NAMES])
        self._action_delta = np.array([ACTION_DELTAS[a][1] * DEG if a in ACTION_DELTAS else 0.0 for a in ACTION_NAMES])
        self.reset(seed)

    # -- model -------------------------------------------------------------------------------
    def _world(self) -> None:
        """A new physics world: ground and robots. Every ``reset`` builds one, so a run does not
        depend on what the world did before (PyBullet's solver keeps contact and warm-start state)."""
        c, s = self._client, self.settings
        c.resetSimulation()
        c.setGravity(0, 0, -9.81)
        solver = self._pb.CONSTRAINT_SOLVER_LCP_DANTZIG if s.solver == "dantzig" else self._pb.CONSTRAINT_SOLVER_LCP_SI
        with _quiet_stdout():  # a solver change prints "switched solver"
            c.setPhysicsEngineParameter(fixedTimeStep=1.0 / s.physics_hz, numSolverIterations=s.solver_iterations,
                                        deterministicOverlappingPairs=1, constraintSolverType=solver)  # fmt: skip
        ground = c.createMultiBody(0, c.createCollisionShape(self._pb.GEOM_PLANE))
        c.setCollisionFilterGroupMask(ground, -1, GROUND_GROUP, GROUND_GROUP | ROBOT_GROUP)
        c.changeDynamics(ground, -1, lateralFriction=1.0)
        self._robots = [self._build(i) for i in range(self.num_trials)]
        body = self._robots[0]  # (every robot is built alike) the masses as PyBullet holds them
        self._masses = np.array([c.getDynamicsInfo(body, link)[0] for link in range(-1, c.getNumJoints(body))])

    def _y(self, index: int) -> float:
        """Where robot ``index`` of this world stands along y (m): the experiment's trial
        ``first_trial + index`` times ``robot_spacing``."""
        return (self.first_trial + index) * self._spacing

    def _build(self, index: int) -> int:
        """One robot as a PyBullet multibody: the torso as base, per leg thigh, shank, foot."""
        c, pb, m = self._client, self._pb, self.model

        def geometry(parts) -> tuple[list, list, list, list]:
            """PyBullet's kinds, radii, half extents and frame positions of boxes and spheres."""
            kinds = [pb.GEOM_BOX if p.box is not None else pb.GEOM_SPHERE for p in parts]
            half = [[b / 2 for b in p.box] if p.box is not None else [0, 0, 0] for p in parts]
            return kinds, [p.radius for p in parts], half, [list(p.centre) for p in parts]

        def collision(parts: tuple[Part, ...]) -> int:
            """The collision shape of a link's solid parts, placed relative to its joint."""
            kinds, radii, half, where = geometry([p for p in parts if p.box is not None or p.radius > 0])
            return c.createCollisionShapeArray(kinds, radii=radii, halfExtents=half, collisionFramePositions=where)

        def visual(drawn) -> int:
            """The visual shape of what is drawn of a link (``visual_parts``)."""
            kinds, radii, half, where = geometry([p for p, _ in drawn])
            return c.createVisualShapeArray(kinds, radii=radii, halfExtents=half, visualFramePositions=where,
                                            rgbaColors=[list(colour) for _, colour in drawn])  # fmt: skip

        # every link frame sits at its joint (the torso's at its centre); masses at their centres
        links = {"torso": m.torso, "thigh": m.thigh, "shank": m.shank, "foot": m.foot}
        sides = (1.0, -1.0)
        if self._legs == 1:  # both legs as one in the sagittal plane: masses doubled, shapes as wide
            width = 2 * m.hip_offset[1]  # as the stance, so the merged foot covers both feet

            def merged(part: Part) -> Part:
                box = None if part.box is None else (part.box[0], part.box[1] + width, part.box[2])
                return replace(part, mass=2 * part.mass, box=box)

            links.update({k: tuple(map(merged, links[k])) for k in ("thigh", "shank", "foot")})
            sides = (0.0,)
        com = {name: list(_centre_of_mass(parts)) for name, parts in links.items()}
        masses = {name: sum(p.mass for p in parts) for name, parts in links.items()}
        drawn = visual_parts(m, self.settings.legs)
        base_col, base_vis = collision(m.torso), visual(drawn["torso"])
        leg = {name: (collision(links[name]), visual(drawn[name])) for name in ("thigh", "shank", "foot")}
        link_masses, cols, viss, positions, inertial, parents = [], [], [], [], [], []
        for side in sides:
            hip = [m.hip_offset[0], side * m.hip_offset[1], m.hip_offset[2]]
            for k, (name, offset) in enumerate((("thigh", hip), ("shank", m.knee_offset), ("foot", m.ankle_offset))):
                link_masses.append(masses[name])
                cols.append(leg[name][0])
                viss.append(leg[name][1])
                positions.append(list(offset))
                inertial.append(com[name])
                # createMultiBody's parent indices: 0 the base, k + 1 the k-th link
                parents.append(0 if k == 0 else len(link_masses) - 1)
        body = c.createMultiBody(
            baseMass=masses["torso"],
            baseCollisionShapeIndex=base_col,
            baseVisualShapeIndex=base_vis,
            basePosition=[0.0, self._y(index), 1.0],
            baseInertialFramePosition=com["torso"],
            linkMasses=link_masses,
            linkCollisionShapeIndices=cols,
            linkVisualShapeIndices=viss,
            linkPositions=positions,
            linkOrientations=[[0, 0, 0, 1]] * len(link_masses),
            linkInertialFramePositions=inertial,
            linkInertialFrameOrientations=[[0, 0, 0, 1]] * len(link_masses),
            linkParentIndices=parents,
            linkJointTypes=[pb.JOINT_REVOLUTE] * len(link_masses),
            linkJointAxis=[[0, -1, 0]] * len(link_masses),
        )
        for link in range(-1, len(link_masses)):
            # only the feet touch the ground (a fall is detected from the torso, before it lands)
            touches = link % 3 == 2
            c.setCollisionFilterGroupMask(body, link, ROBOT_GROUP if touches else 0, GROUND_GROUP if touches else 0)
            c.changeDynamics(body, link, lateralFriction=1.0, linearDamping=0.0, angularDamping=0.0)
        return body

    # -- the Domain protocol -----------------------------------------------------------------
    def reset(self, seed: int | None = None, *, streams=None) -> ResetResult:
        """A new world, every robot at a start lean from its stream (``CompiledDomain.reset``)."""
        if seed is not None:
            self.seed = seed
        self._world()
        self._streams = reset_streams(self.seed, self.num_trials, self.first_trial, streams)
        self._targets = np.zeros((self.num_trials, 3))
        self._steps = np.zeros(self.num_trials, dtype=np.int64)
        self._state = np.zeros((self.num_trials, len(STATE_NAMES)))
        self._height = np.zeros(self.num_trials)  # torso centre of mass above the ground (m)
        self._lean = np.zeros(self.num_trials)  # goal "com": the body's lean over the ankle (rad)
        self._lean_rate = np.zeros(self.num_trials)  # its change over the last control step (rad/s)
        self._start(np.arange(self.num_trials))
        return ResetResult(self._state.copy())

    def _start(self, trials: np.ndarray) -> None:
        """Stand the robots of ``trials`` up straight, the whole body leaning at the ankle."""
        c, m = self._client, self.model
        ankle_in_torso = np.add(np.add(m.hip_offset, m.knee_offset), m.ankle_offset) * [1.0, 0.0, 1.0]
        torso_com = _centre_of_mass(m.torso)
        for i in trials:
            lean = self._start_lean(int(i))
            # the body rotates about the ankle axis (pitch +lean = forward), feet flat on the ground
            rot = np.array([[np.cos(lean), 0, np.sin(lean)], [0, 1, 0], [-np.sin(lean), 0, np.cos(lean)]])
            ankle = np.array([0.0, self._y(i), m.sole_below_ankle])
            centre = ankle - rot @ ankle_in_torso
            c.resetBasePositionAndOrientation(self._robots[i], list(centre + rot @ torso_com),
                                              c.getQuaternionFromEuler([0.0, lean, 0.0]))  # fmt: skip
            c.resetBaseVelocity(self._robots[i], [0, 0, 0], [0, 0, 0])
            self._targets[i] = [0.0, 0.0, lean]  # hip, knee, ankle
            for leg in range(0, 3 * self._legs, 3):
                for j in range(3):
                    c.resetJointState(self._robots[i], leg + j, self._targets[i, j], 0.0)
            self._command(int(i))
            self._steps[i] = 0
        self._measure(trials)
        self._lean_rate[trials] = 0.0  # (at rest)

    def _start_lean(self, i: int) -> float:
        """Robot ``i``'s next start lean (rad) from its stream: ~ U[-start_lean_deg, start_lean_deg]
        deg, drawn again while it lies in the goal band when ``start_outside_goal``."""
        s = self.settings
        while True:
            lean_deg = float(self._streams[i].uniform(-s.start_lean_deg, s.start_lean_deg))
            if not s.start_outside_goal or abs(lean_deg) > s.goal_pitch_deg:
                return lean_deg * DEG

    def _command(self, i: int) -> None:
        """Send robot ``i``'s target angles of every joint to its motors."""
        for j in range(3):
            self._motor_to(i, j, float(self._targets[i, j]))

    def _motor_to(self, i: int, joint: int, target: float) -> None:
        """Robot ``i``'s motor of ``joint`` (an index into ``JOINTS``, each leg) to ``target`` rad."""
        body, control, gain = self._robots[i], self._pb.POSITION_CONTROL, self.settings.joint_gain
        for leg in range(0, 3 * self._legs, 3):
            # positional: targetPosition, targetVelocity, force, positionGain
            self._motor(body, leg + joint, control, target, 0.0, self._force, gain)

    def _measure(self, trials) -> None:
        """Read the state (joint angles, torso pitch and pitch rate) and torso height of ``trials``.

        The pitch is the y angle of PyBullet's roll-pitch-yaw (``getEulerFromQuaternion``),
        asin(-2 (x z - w y)) of the torso quaternion, computed for all trials at once.
        """
        trials = np.asarray(trials, dtype=np.int64)
        robots, joints, pose, velocity = self._robots, self._joint_states, self._base_pose, self._base_velocity
        rows = []  # per trial: ankle, knee, hip, pitch rate, height, quaternion x, y, z, w, torso centre x, y, z
        for i in trials.tolist():
            body = robots[i]
            hip, knee, ankle = joints(body, (0, 1, 2))
            pos, quat = pose(body)
            rows.append((ankle[0], knee[0], hip[0], velocity(body)[1][1], pos[2], *quat, *pos))
        m = np.array(rows)
        x, y, z, w = m[:, 5:9].T
        pitch = np.arcsin(np.clip(-2.0 * (x * z - w * y), -1.0, 1.0))
        self._state[trials] = np.column_stack([m[:, :3], pitch, m[:, 3]])
        self._height[trials] = m[:, 4]
        if self.settings.goal == "com":
            centres = zip(trials.tolist(), m[:, 9:12], strict=True)
            lean = np.array([self._body_lean(robots[i], pos) for i, pos in centres])
            self._lean_rate[trials] = (lean - self._lean[trials]) / self.settings.control_s
            self._lean[trials] = lean

    def _body_lean(self, body: int, base: np.ndarray) -> float:
        """The lean (rad, forward positive) of the line from the ankle axis to the body's centre of
        mass: the mass-weighted centres of the torso (``base``) and every link, as PyBullet's
        forward kinematics places them; the ankle is the foot link's frame (its joint)."""
        links = self._links(body, list(range(len(self._masses) - 1)), computeForwardKinematics=1)
        centres = np.array([base, *(link[0] for link in links)])
        com = self._masses @ centres / self._masses.sum()
        ankle = np.asarray(links[2][4])  # (two legs: the left foot's; the legs move alike in x and z)
        return float(np.arctan2(com[0] - ankle[0], com[2] - ankle[2]))

    def _standing_and_balanced(self) -> tuple[np.ndarray, np.ndarray]:
        """Per trial: fallen, and at the goal (upright, slow, standing)."""
        s = self.settings
        pitch, rate = self._state[:, 3], self._state[:, 4]
        fallen = (np.abs(pitch) > s.fall_pitch_deg * DEG) | (self._height < s.fall_height)
        lean, lean_rate = (pitch, rate) if s.goal == "torso" else (self._lean, self._lean_rate)
        goal = ~fallen & (np.abs(lean) <= s.goal_pitch_deg * DEG) & (np.abs(lean_rate) <= s.goal_rate)
        return fallen, goal

    def step(self, actions: np.ndarray) -> StepResult:
        acts = validate_actions(actions, self.num_trials, len(ACTION_NAMES))
        n, s = self.num_trials, self.settings
        live = acts >= 0
        moving = np.flatnonzero(live)
        joints = np.where(live, self._action_joint[acts], -1)
        rows = np.flatnonzero(joints >= 0)
        if len(rows):  # the moved targets, clipped to the joints' limits, sent to their motors
            cols = joints[rows]
            targets = np.minimum(np.maximum(self._targets[rows, cols] + self._action_delta[acts[rows]],
                                            self._low[cols]), self._high[cols])  # fmt: skip
            self._targets[rows, cols] = targets
            for i, joint, target in zip(rows.tolist(), cols.tolist(), targets.tolist(), strict=True):
                self._motor_to(i, joint, target)
        for _ in range(s.physics_steps):
            self._step_world()
        self._measure(range(n))
        fallen, goal = self._standing_and_balanced()
        rewards = np.where(goal, 1.0, -1.0)
        rewards[acts < 0] = 0.0
        self._steps[moving] += 1
        held = acts < 0
        final = self._state.copy()
        ends_at_goal = goal & ~held & (s.after_goal == "end")
        ends_fallen = fallen & ~held & (s.after_fall == "end")
        terminated = ends_at_goal | ends_fallen
        truncated = ~terminated & ~held & (self._steps >= s.max_steps)
        restart = (goal & ~held) | (fallen & ~held) | truncated
        if restart.any():
            kept = self._steps.copy()
            self._start(np.flatnonzero(restart))
            continuing = restart & ~terminated & ~truncated
            self._steps[continuing] = kept[continuing]  # a restart inside the episode keeps its clock
        return StepResult(self._state.copy(), final, rewards, terminated, truncated)

    # -- extras the sim node uses when present -------------------------------------------------
    def joint_positions(self) -> np.ndarray:
        """Measured joint angles (rad) per trial, in ``joint_names`` order (N, 6); a merged leg
        gives both sides its angles."""
        c = self._client
        angles = np.array([[js[0] for js in c.getJointStates(b, self._motor_joints)] for b in self._robots])
        return np.tile(angles, (1, 2)) if self._legs == 1 else angles

    def torso_poses(self) -> np.ndarray:
        """Per trial the torso's position (m) and orientation quaternion (x, y, z, w), (N, 7)."""
        c = self._client
        return np.array([np.r_[pose[0], pose[1]] for pose in map(c.getBasePositionAndOrientation, self._robots)])

    def scene(self, trials) -> list[Shape]:
        """What PyBullet draws of ``trials`` (``l3_sim.core.scene``): every visual shape of each
        robot (``visual_parts``) at its simulated pose, and the ground (``trial`` -1). A link's
        visual frame is relative to the link's own frame (its joint; the base's is the torso's
        centre, the base pose PyBullet reports being its centre of mass)."""
        c, pb = self._client, self._pb
        shapes = [Shape("box", -1, (0.0, 0.0, -0.005), IDENTITY, (4.0, 2.0 + self._y(max(trials, default=0)),
                        0.01), (0.85, 0.87, 0.9, 1.0), static=True)]  # fmt: skip
        for i in trials:
            body = self._robots[i]
            com, orientation = self._base_pose(body)
            inertial = c.getDynamicsInfo(body, -1)[3]  # the base's inertial frame, in the base frame
            base = c.multiplyTransforms(com, orientation, *c.invertTransform(inertial, IDENTITY))
            links = c.getLinkStates(body, list(range(c.getNumJoints(body))), computeForwardKinematics=1)
            for visual in c.getVisualShapeData(body):
                link, kind, dims, local_pos, local_orn, rgba = visual[1], visual[2], visual[3], visual[5], \
                    visual[6], visual[7]  # fmt: skip
                frame = base if link == -1 else (links[link][4], links[link][5])
                pos, quat = c.multiplyTransforms(frame[0], frame[1], local_pos, local_orn)
                size = tuple(dims) if kind == pb.GEOM_BOX else (2 * dims[0],) * 3
                shapes.append(Shape("box" if kind == pb.GEOM_BOX else "sphere", int(i), tuple(pos), tuple(quat),
                                    tuple(float(v) for v in size), tuple(rgba)))  # fmt: skip
        return shapes

    def render(self, trial: int = 0, width: int = 480, height: int = 360) -> np.ndarray:
        """An offscreen RGB picture (height, width, 3) of one robot, seen from its left and front."""
        c = self._client
        pos, _ = c.getBasePositionAndOrientation(self._robots[trial])
        view = c.computeViewMatrixFromYawPitchRoll([pos[0], pos[1], 0.3], 1.3, 35.0, -10.0, 0.0, 2)
        proj = c.computeProjectionMatrixFOV(45.0, width / height, 0.05, 5.0)
        _, _, rgba, _, _ = c.getCameraImage(width, height, view, proj, renderer=self._pb.ER_TINY_RENDERER)
        return np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[:, :, :3]

    def close(self) -> None:
        if getattr(self, "_client", None) is not None:
            self._client.disconnect()
            self._client = None

    def __del__(self) -> None:
        with contextlib.suppress(Exception):  # interpreter shutdown may have removed pybullet
            self.close()


def humanoid(num_trials: int = 1, seed: int | None = None, first_trial: int = 0, **options) -> Humanoid:
    """The paper's humanoid stabilisation task (state ankle, knee, hip, torso pitch and rate)."""
    return Humanoid(num_trials, seed, with_options(HumanoidSettings(), options, "humanoid"), first_trial)
