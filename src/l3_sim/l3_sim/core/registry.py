"""Named domains: ``make_domain(name, num_trials, seed, **options)``."""

from __future__ import annotations

from collections.abc import Callable

from l3_sim.core.acrobot import acrobot
from l3_sim.core.domain import Domain
from l3_sim.core.humanoid import humanoid
from l3_sim.core.mountain_car import mountain_car_2d, mountain_car_3d

DOMAINS: dict[str, Callable[..., Domain]] = {
    "mountain_car_2d": mountain_car_2d,
    "mountain_car_3d": mountain_car_3d,
    "acrobot": acrobot,
    "humanoid": humanoid,  # PyBullet, imported when one is made
}


def make_domain(name: str, num_trials: int = 1, seed: int | None = None, **options) -> Domain:
    """Build a registered domain; unknown names raise ValueError listing the known ones."""
    try:
        factory = DOMAINS[name]
    except KeyError:
        raise ValueError(f"unknown domain {name!r}; known domains: {sorted(DOMAINS)}") from None
    return factory(num_trials=num_trials, seed=seed, **options)
