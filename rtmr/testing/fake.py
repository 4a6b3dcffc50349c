"""``FakePlanningEnv``: the smallest ``PlanningEnvironment``, for testing code that drives one.

A walker on a line of ``size`` cells, starting at a random cell left of the goal (the last cell).
Actions: 0 back, 1 stay, 2 forward; with probability ``slip`` a move does not happen. Reward 1 on
reaching the goal (termination); truncation at ``horizon``. The plan is the cells from the walker
to the goal; the observation is ``[size, 2]`` uint8 (walker, plan), 255 where set.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import struct

from rtmr.core.interface import Transition
from rtmr.core.planner import Plan, empty_plan
from rtmr.core.realtime import PlanningEnvironment
from rtmr.core.validation import check_int, check_number


@struct.dataclass
class FakeParams:
    horizon: jax.Array  # [] int32, steps before truncation
    slip: jax.Array  # [] float32, P(a move does not happen)


@struct.dataclass
class FakeState:
    position: jax.Array  # [] int32 cell
    t: jax.Array  # [] int32 steps taken this episode
    success: jax.Array  # [] bool the goal was reached
    episode_return: jax.Array  # [] float32


class FakePlanningEnv(PlanningEnvironment):
    """See the module docstring; ``size`` cells (static), plans of at most ``size`` waypoints."""

    num_actions = 3

    def __init__(self, size: int = 6):
        self.size = check_int("size", size, 2)

    def default_params(self, horizon: int = 8, slip: float = 0.25) -> FakeParams:
        check_int("horizon", horizon, 1)
        check_number("slip", slip, 0.0, 1.0)
        return FakeParams(horizon=jnp.int32(horizon), slip=jnp.float32(slip))

    def init(self, key: jax.Array, params: FakeParams) -> FakeState:
        return FakeState(
            position=jax.random.randint(key, (), 0, self.size - 1),
            t=jnp.zeros((), jnp.int32),
            success=jnp.zeros((), bool),
            episode_return=jnp.zeros((), jnp.float32),
        )

    def transition(self, key: jax.Array, state: FakeState, action: jax.Array, params: FakeParams) -> Transition:
        moves = jax.random.uniform(key) >= params.slip
        position = jnp.clip(state.position + jnp.where(moves, action - 1, 0), 0, self.size - 1).astype(jnp.int32)
        success = position == self.size - 1
        reward = success.astype(jnp.float32)
        t = state.t + 1
        new = FakeState(position=position, t=t, success=success, episode_return=state.episode_return + reward)
        return Transition(state=new, reward=reward, terminated=success, truncated=~success & (t >= params.horizon))

    def empty_plan(self) -> Plan:
        return empty_plan(self.size)

    def plan(self, state: FakeState, params: FakeParams) -> Plan:
        cells = jnp.arange(self.size)
        x = jnp.minimum(state.position + cells, self.size - 1).astype(jnp.float32)
        waypoints = jnp.stack([x, jnp.zeros_like(x)], axis=-1)
        return Plan(waypoints=waypoints, count=(self.size - state.position).astype(jnp.int32), partial=jnp.zeros((), bool))

    def draw(self, state: FakeState, plan: Plan, params: FakeParams) -> jax.Array:
        cells = jnp.arange(self.size)
        walker = cells == state.position
        valid = jnp.arange(plan.capacity) < plan.count
        index = jnp.where(valid, plan.waypoints[:, 0].astype(jnp.int32), self.size)
        on_plan = jnp.zeros((self.size,), bool).at[index].set(True, mode="drop")
        return jnp.stack([walker, on_plan], axis=-1).astype(jnp.uint8) * jnp.uint8(255)

    def metrics(self, state: FakeState) -> dict[str, jax.Array]:
        return {
            "success": state.success.astype(jnp.float32),
            "length": state.t.astype(jnp.float32),
            "return": state.episode_return,
        }
