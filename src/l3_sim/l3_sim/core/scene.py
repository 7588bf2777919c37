"""What a domain looks like, as shapes in one world frame (``world``, metres, z up): the sim
node turns them into ``visualization_msgs/MarkerArray`` (rviz, Foxglove, the bag) and the
in-process live view into Foxglove scene updates, so both draw the same thing.

A domain offers ``scene(trials)``: the shapes of the listed trials. The humanoid reports what
PyBullet draws (every visual shape at its simulated pose; ``Humanoid.scene``). The mountain
cars and the Acrobot are drawn from their states here: a car on its track or surface (height
``sin(3 q) / 3`` per axis, the potential whose slope gives the gravity term ``cos(3 q)`` of
Eq. 9) with the goal line, the Acrobot's two links from the pivot. The trials of those domains
are laid side by side along y, ``TRIAL_SPACING`` metres apart (the humanoid's robots stand
where the simulation puts them).
"""

from __future__ import annotations

import functools
import itertools
from dataclasses import dataclass

import numpy as np

TRIAL_SPACING = 2.5  # m between the drawn trials of a mountain car or an Acrobot
KINDS = ("box", "sphere", "cylinder", "line_strip", "line_list", "triangles")
SURFACE_GRID = 13  # grid lines per axis of the 3D car's surface (a wireframe)
TRACK, CAR, GOAL, LINK, PIVOT = (0.3, 0.3, 0.3, 1.0), (0.85, 0.25, 0.15, 1.0), (0.2, 0.6, 0.25, 1.0), \
    (0.25, 0.4, 0.8, 1.0), (0.2, 0.2, 0.2, 1.0)  # fmt: skip
IDENTITY = (0.0, 0.0, 0.0, 1.0)


@dataclass(frozen=True)
class Shape:
    """One drawn shape of one trial. ``size``: a box's full extents, a sphere's or cylinder's
    diameters (x, y) and length (z), a line's width (x); ``points`` (line strips and lists,
    triangle lists) are in the shape's frame. ``static`` shapes (tracks, surfaces, goals) do not
    move: a publisher may send them less often than the others."""

    kind: str
    trial: int
    position: tuple[float, float, float]
    orientation: tuple[float, float, float, float]  # quaternion x, y, z, w
    size: tuple[float, float, float]
    colour: tuple[float, float, float, float]  # RGBA, 0..1
    points: tuple[tuple[float, float, float], ...] = ()
    static: bool = False


def height(q: np.ndarray) -> np.ndarray:
    """The mountain car's track height over position ``q`` (one axis)."""
    return np.sin(3.0 * np.asarray(q)) / 3.0


def mountain_car_scene(state: np.ndarray, trial: int, slot: int, position_min: float, position_max: float,
                       goal_position: float) -> list[Shape]:  # fmt: skip
    """A car (2D: state (x, x_dot); 3D: (x, x_dot, y, y_dot)) on its track or surface, drawn
    at ``slot`` of the side-by-side layout, with the goal."""
    y0 = slot * TRIAL_SPACING
    axes = len(state) // 2
    if axes == 1:
        track = _track(position_min, position_max)
        x = float(state[0])
        return [Shape("line_strip", trial, (0.0, y0, 0.0), IDENTITY, (0.01, 0.0, 0.0), TRACK, track, static=True),
                Shape("cylinder", trial, (goal_position, y0, float(height(goal_position)) + 0.1), IDENTITY,
                      (0.01, 0.01, 0.2), GOAL, static=True),
                Shape("sphere", trial, (x, y0, float(height(x)) + 0.04), IDENTITY, (0.08,) * 3, CAR)]  # fmt: skip
    wire = _surface_wire(position_min, position_max)
    x, y = float(state[0]), float(state[2])
    centre, extent = (goal_position + position_max) / 2, position_max - goal_position
    return [Shape("line_list", trial, (0.0, y0, 0.0), IDENTITY, (0.005, 0.0, 0.0), TRACK, wire, static=True),
            Shape("box", trial, (centre, y0 + centre, 2 * float(height(goal_position)) + 0.01), IDENTITY,
                  (extent, extent, 0.02), GOAL, static=True),
            Shape("sphere", trial, (x, y0 + y, float(height(x) + height(y)) + 0.04), IDENTITY, (0.08, 0.08, 0.08),
                  CAR)]  # fmt: skip


@functools.cache
def _track(position_min: float, position_max: float) -> tuple[tuple[float, float, float], ...]:
    """The 2D car's track, 37 points of ``height`` (computed once per range: a scene is drawn
    at the observers' rate, from the simulator's control path)."""
    return tuple((float(q), 0.0, float(height(q))) for q in np.linspace(position_min, position_max, 37))


@functools.cache
def _surface_wire(position_min: float, position_max: float) -> tuple[tuple[float, float, float], ...]:
    """The 3D car's surface ``height(x) + height(y)`` as a wireframe, segments along x and
    along y over ``SURFACE_GRID`` grid lines (computed once per range, as ``_track``)."""
    grid = np.linspace(position_min, position_max, SURFACE_GRID)
    lines = []
    for a in grid:
        for b0, b1 in itertools.pairwise(grid):
            lines += [(b0, a), (b1, a), (a, b0), (a, b1)]
    return tuple((float(x), float(y), float(height(x) + height(y))) for x, y in lines)


def acrobot_scene(state: np.ndarray, trial: int, slot: int) -> list[Shape]:
    """The Acrobot's two 1 m links in the x-z plane from a pivot 2.2 m up (theta1 = 0 hangs
    straight down), at ``slot`` of the side-by-side layout, with the goal line one link above
    the pivot."""
    y0, top = slot * TRIAL_SPACING, 2.2
    theta1, theta2 = float(state[0]), float(state[1])
    pivot = np.array([0.0, y0, top])
    elbow = pivot + np.array([np.sin(theta1), 0.0, -np.cos(theta1)])
    tip = elbow + np.array([np.sin(theta1 + theta2), 0.0, -np.cos(theta1 + theta2)])

    def point(p) -> tuple[float, float, float]:
        return (float(p[0]), float(p[1]), float(p[2]))

    return [Shape("line_strip", trial, (0.0, 0.0, 0.0), IDENTITY, (0.06, 0.0, 0.0), LINK,
                  (point(pivot), point(elbow), point(tip))),
            Shape("line_strip", trial, (0.0, 0.0, 0.0), IDENTITY, (0.01, 0.0, 0.0), GOAL,
                  ((-2.0, y0, top + 1.0), (2.0, y0, top + 1.0)), static=True),
            Shape("sphere", trial, point(pivot), IDENTITY, (0.08, 0.08, 0.08), PIVOT)]  # fmt: skip
