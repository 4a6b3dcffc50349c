"""Small hand-made maps and state edits for testing the gridworlds (Warehouse, Evade)."""

from __future__ import annotations

import jax.numpy as jnp

from rtmr.core.interface import STAY
from rtmr.envs.gridworld.motion import Burst
from rtmr.envs.warehouse import Robots

#: A 48 × 10-unit corridor: agent and robot centres fit at y in {4, 5, 6}, x in [4, 44].
CORRIDOR = ("#" * 24,) + ("#" + "." * 22 + "#",) * 3 + ("#" * 24,)

#: A 40 × 40-unit room with a wall block in the middle (cells 8..11).
ROOM = tuple(
    "".join("#" if (i in (0, 19) or j in (0, 19) or (8 <= i <= 11 and 8 <= j <= 11)) else "." for i in range(20))
    for j in range(20)
)

#: Settings under which only the agent and the obstacles change the reward: a still goal, no progress term.
QUIET = dict(goal_move_prob=0.0, progress_weight=0.0)


def idle_goal(x: int, y: int) -> Burst:
    """A goal standing at (x, y)."""
    return Burst(position=jnp.array([x, y], jnp.int32), direction=jnp.int32(0), remaining=jnp.int32(0))


def place(state, agent=None, goal=None, obstacles=None):
    """``state`` with the agent, the goal (idle) or the obstacle state replaced."""
    if agent is not None:
        state = state.replace(agent=jnp.array(agent, jnp.int32))
    if goal is not None:
        state = state.replace(goal=idle_goal(*goal))
    if obstacles is not None:
        state = state.replace(obstacles=obstacles, previous_obstacles=obstacles.position)
    return state


def robots(positions, destinations, directions) -> Robots:
    """Warehouse robots at ``positions`` ((x, y) each) bound for station indices ``destinations``."""
    return Robots(
        position=jnp.array(positions, jnp.int32).reshape(-1, 2),
        destination=jnp.array(destinations, jnp.int32),
        direction=jnp.array(directions, jnp.int32),
    )


def stay(n: int) -> list[int]:
    """``n`` Stay actions."""
    return [STAY] * n
