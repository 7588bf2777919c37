"""Other PyBullet bodies for the merged-leg humanoid, measured against today's (issue 32).

Today each robot is a multibody whose torso is a free (floating) base: reading its state takes
three PyBullet calls a robot (joint states, base pose, base velocity). Two bodies that would
read a whole world or a whole robot in one call, built here from the same model
(``l3_sim.core.humanoid.nao_model``, merged legs) and measured beside today's:

* ``world``: every robot of a world as a branch of one fixed-base multibody, each torso on
  x and z slides and a pitch joint at its centre of mass, so that one ``getJointStates``
  serves the whole world. PyBullet caps a multibody at 128 links (21 robots of 6 links).
* ``planar``: the same branch as a fixed-base multibody of its own per robot, one
  ``getJointStates`` call per robot.

Per body: PyBullet's stepSimulation per robot (us) at several world sizes, and for
``planar`` the state after 5 steps of 20 ms holding still under the Dantzig setting and under
sequential impulse with 1 and 20 iterations, beside today's body (the first robot's ankle,
knee, hip, torso pitch and pitch rate). Prints a table; measures, never changes, the model.

    python bench/humanoid_bodies.py
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np
import pybullet as pb
from pybullet_utils.bullet_client import BulletClient

from l3_sim.core import make_domain
from l3_sim.core.humanoid import DEG, GROUND_GROUP, ROBOT_GROUP, _centre_of_mass, _quiet_stdout, nao_model

LINKS_PER_ROBOT = 6  # x slide, z slide, torso (pitch), thigh, shank, foot


def _world(solver: str = "dantzig", iterations: int = 20) -> BulletClient:
    with _quiet_stdout():
        c = BulletClient(pb.DIRECT)
        c.setGravity(0, 0, -9.81)
        kind = pb.CONSTRAINT_SOLVER_LCP_DANTZIG if solver == "dantzig" else pb.CONSTRAINT_SOLVER_LCP_SI
        c.setPhysicsEngineParameter(fixedTimeStep=0.02, numSolverIterations=iterations,
                                    deterministicOverlappingPairs=1, constraintSolverType=kind)  # fmt: skip
    ground = c.createMultiBody(0, c.createCollisionShape(pb.GEOM_PLANE))
    c.setCollisionFilterGroupMask(ground, -1, GROUND_GROUP, GROUND_GROUP | ROBOT_GROUP)
    c.changeDynamics(ground, -1, lateralFriction=1.0)
    return c


def _branches(c: BulletClient, robots: int, per_body: int, leans: np.ndarray) -> list[int]:
    """``robots`` planar robots, ``per_body`` of them per fixed-base multibody, standing at ``leans``."""
    m = nao_model()
    width = 2 * m.hip_offset[1]

    def merged(p):
        return replace(p, mass=2 * p.mass, box=None if p.box is None else (p.box[0], p.box[1] + width, p.box[2]))

    torso_com = _centre_of_mass(m.torso)
    links = {"torso": tuple(replace(p, centre=tuple(np.subtract(p.centre, torso_com))) for p in m.torso),
             **{k: tuple(map(merged, getattr(m, k))) for k in ("thigh", "shank", "foot")}}  # fmt: skip

    def shape(parts):
        solid = [p for p in parts if p.box is not None or p.radius > 0]
        return c.createCollisionShapeArray(
            [pb.GEOM_BOX if p.box is not None else pb.GEOM_SPHERE for p in solid], radii=[p.radius for p in solid],
            halfExtents=[[b / 2 for b in p.box] if p.box is not None else [0, 0, 0] for p in solid],
            collisionFramePositions=[list(p.centre) for p in solid])  # fmt: skip

    com = {k: list(_centre_of_mass(v)) for k, v in links.items()}
    mass = {k: sum(p.mass for p in v) for k, v in links.items()}
    cols = {k: shape(v) for k, v in links.items()}
    hip = list(np.subtract([m.hip_offset[0], 0.0, m.hip_offset[2]], torso_com))
    bodies = []
    for first in range(0, robots, per_body):
        spec = []
        for r in range(first, min(first + per_body, robots)):
            k = len(spec)  # createMultiBody's parents: 0 the base, j + 1 link j
            y = float(r) if per_body > 1 else 0.0
            spec += [(0.0, -1, [0, y, 0], [0, 0, 0], 0, pb.JOINT_PRISMATIC, [1, 0, 0]),
                     (0.0, -1, [0, 0, 0], [0, 0, 0], k + 1, pb.JOINT_PRISMATIC, [0, 0, 1]),
                     (mass["torso"], cols["torso"], [0, 0, 0], com["torso"], k + 2, pb.JOINT_REVOLUTE, [0, 1, 0]),
                     (mass["thigh"], cols["thigh"], hip, com["thigh"], k + 3, pb.JOINT_REVOLUTE, [0, -1, 0]),
                     (mass["shank"], cols["shank"], list(m.knee_offset), com["shank"], k + 4, pb.JOINT_REVOLUTE,
                      [0, -1, 0]),
                     (mass["foot"], cols["foot"], list(m.ankle_offset), com["foot"], k + 5, pb.JOINT_REVOLUTE,
                      [0, -1, 0])]  # fmt: skip
        lm, lc, lp, li, par, jt, ax = map(list, zip(*spec, strict=True))
        n = len(lm)
        body = c.createMultiBody(baseMass=0, basePosition=[0, first if per_body == 1 else 0, 0], linkMasses=lm,
                                 linkCollisionShapeIndices=lc, linkVisualShapeIndices=[-1] * n, linkPositions=lp,
                                 linkOrientations=[[0, 0, 0, 1]] * n, linkInertialFramePositions=li,
                                 linkInertialFrameOrientations=[[0, 0, 0, 1]] * n, linkParentIndices=par,
                                 linkJointTypes=jt, linkJointAxis=ax)  # fmt: skip
        for link in range(-1, n):
            foot = link % LINKS_PER_ROBOT == LINKS_PER_ROBOT - 1
            c.setCollisionFilterGroupMask(body, link, ROBOT_GROUP if foot else 0, GROUND_GROUP if foot else 0)
            c.changeDynamics(body, link, lateralFriction=1.0, linearDamping=0.0, angularDamping=0.0)
        free = [j for j in range(n) if j % LINKS_PER_ROBOT < 3]
        c.setJointMotorControlArray(body, free, pb.VELOCITY_CONTROL, forces=[0.0] * len(free))
        ankle_in_torso = np.add(np.add(m.hip_offset, m.knee_offset), m.ankle_offset) * [1.0, 0.0, 1.0]
        for k, lean in enumerate(leans[first : first + per_body]):
            rot = np.array([[np.cos(lean), 0, np.sin(lean)], [0, 1, 0], [-np.sin(lean), 0, np.cos(lean)]])
            centre = np.array([0.0, 0.0, m.sole_below_ankle]) - rot @ ankle_in_torso
            at = centre + rot @ torso_com
            for j, q in enumerate((at[0], at[2], lean, 0.0, 0.0, lean)):
                c.resetJointState(body, LINKS_PER_ROBOT * k + j, q, 0.0)
            motors = [LINKS_PER_ROBOT * k + 3 + j for j in range(3)]
            c.setJointMotorControlArray(body, motors, pb.POSITION_CONTROL, targetPositions=[0.0, 0.0, lean],
                                        forces=[20.0] * 3, positionGains=[1.0] * 3)  # fmt: skip
        bodies.append(body)
    return bodies


def physics_us(robots: int, per_body: int, steps: int = 100) -> float:
    c = _world()
    _branches(c, robots, per_body, np.full(robots, 5 * DEG))
    t0 = time.perf_counter()
    for _ in range(steps):
        c.stepSimulation()
    c.disconnect()
    return (time.perf_counter() - t0) / steps / robots * 1e6


def floating_us(robots: int, steps: int = 100) -> float:
    env = make_domain("humanoid", robots, 0, start_lean_deg=5.0)
    t0 = time.perf_counter()
    for _ in range(steps):
        env._client.stepSimulation()
    env.close()
    return (time.perf_counter() - t0) / steps / robots * 1e6


def held(solver: str, iterations: int, lean: float) -> np.ndarray:
    """The planar robot's (ankle, knee, hip, torso pitch, pitch rate) after 5 steps held still."""
    c = _world(solver, iterations)
    (body,) = _branches(c, 1, 1, np.array([lean]))
    for _ in range(5):
        c.stepSimulation()
    _, pitch, hip, knee, ankle = c.getJointStates(body, [1, 2, 3, 4, 5])
    c.disconnect()
    return np.array([ankle[0], knee[0], hip[0], pitch[0], pitch[1]])


def main() -> int:
    print("| robots in the world | floating (today), µs per robot | world: one multibody | planar: one per robot |")
    print("|---|---|---|---|")
    for n in (1, 10, 20, 30):
        world = f"{physics_us(n, n):.1f}" if n * LINKS_PER_ROBOT <= 128 else "– (over 128 links)"
        print(f"| {n} | {floating_us(n):.1f} | {world} | {physics_us(n, 1):.1f} |")
    env = make_domain("humanoid", 1, 5, solver_iterations=20)
    lean = float(env.reset().states[0, 0])
    for _ in range(5):
        today = env.step(np.array([6])).final_states[0]
    env.close()
    np.set_printoptions(precision=5, suppress=True)
    print(f"\nafter 5 steps held still at a lean of {lean / DEG:.2f} deg (ankle, knee, hip, pitch rad; rate rad/s):")
    print(f"  floating, dantzig (today)     {today}")
    for solver, iterations in (("dantzig", 20), ("sequential_impulse", 20), ("dantzig", 1), ("sequential_impulse", 1)):
        print(f"  planar, {solver:<18} x{iterations:<3} {held(solver, iterations, lean)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
