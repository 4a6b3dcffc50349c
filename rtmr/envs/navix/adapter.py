"""The Navix adapter (see the package docstring).

Choices the mapping leaves open, and what they are here:

- **Keys.** Navix keeps a key in its state and splits it itself; the adapter writes rtmr's key for
  the step into the state before each Navix step, so a trajectory is a function of rtmr's keys
  alone (the contract's "same key, same trajectory", batch = loop).
- **Auto-reset.** Navix's ``step`` resets an ended episode itself; rtmr's vector runner resets,
  so the adapter steps a timestep marked as a transition, and Navix's own reset never runs inside
  a step.
- **Ends.** Terminated = Navix's termination (the goal reached, a ball hit); truncated = the
  episode reached ``horizon`` steps without that (Navix's own ``max_steps`` by default).
  ``success`` is a termination with the goal-reached event and no ball hit, ``collision`` one
  with a ball hit (a step with both is a collision, as in the gridworlds).
- **Controls.** Navix's action set as it is (MiniGrid's: rotate ccw, rotate cw, forward, pickup,
  drop, toggle, done). ``stay_action`` is ``done``, which leaves the state as it is; no
  ``avoid_action`` is declared (moving away from a ball needs turning first: no one-step rule), so
  Avoid Obstacles While Waiting is refused here.
- **Planner.** The shortest 4-connected path (``rtmr.core.planner.grid_shortest_path``) from the
  player to the goal over the cells that are not walls, with the balls' cells blocked as they were
  when the plan was asked for. Waypoints are cells (x = column, y = row).
- **Observation.** Navix's symbolic grid [H, W, 3] (tag, colour, state) scaled to [0, 1] by each
  layer's largest value (10, 5, 3), plus the plan's cells as a fourth channel: float32 [H, W, 4].
"""

from __future__ import annotations

import functools
from typing import Any

import jax
import jax.numpy as jnp
from flax import struct

from rtmr.core.interface import ObservationSpec, Transition
from rtmr.core.planner import Plan, empty_plan, grid_shortest_path
from rtmr.core.realtime import PlanningEnvironment
from rtmr.core.validation import ConfigError, check_int

#: The Navix environments rtmr registers under their own names.
NAVIX_NAMES = ("Navix-Empty-Random-8x8-v0", "Navix-Dynamic-Obstacles-6x6-Random-v0")
#: The symbolic layers' largest values (entity tag, colour, state/direction), for scaling.
SYMBOL_SCALE = (10.0, 5.0, 3.0)
CHANNELS = ("tag", "colour", "state", "plan")


def _navix():
    try:
        import navix
    except ImportError as err:
        raise ConfigError(f"the Navix environments need the navix package: pip install 'rtmr[navix]' ({err})") from None
    return navix


@struct.dataclass
class NavixParams:
    horizon: jax.Array  # [] int32, steps before truncation


@struct.dataclass
class NavixState:
    timestep: Any  # navix Timestep (its state holds the grid and the entities)
    t: jax.Array  # [] int32
    success: jax.Array  # [] bool
    collision: jax.Array  # [] bool
    episode_return: jax.Array  # [] float32


def _typed(key: jax.Array) -> jax.Array:
    """A typed key (Navix splits typed keys; rtmr may hand raw uint32 ones)."""
    return key if jnp.issubdtype(key.dtype, jax.dtypes.prng_key) else jax.random.wrap_key_data(key)


def _kept(timestep: Any) -> Any:
    """``timestep`` with its state's key as raw data: it is replaced before every step, and raw
    data keeps the state plain arrays (host copies, comparisons)."""
    key = timestep.state.key
    raw = jax.random.key_data(key) if jnp.issubdtype(key.dtype, jax.dtypes.prng_key) else key
    return timestep.replace(state=timestep.state.replace(key=raw))


class NavixEnv(PlanningEnvironment):
    """A Navix environment as a ``PlanningEnvironment`` (module docstring)."""

    def __init__(self, navix_id: str = "Navix-Empty-Random-8x8-v0", plan_capacity: int = 64):
        navix = _navix()
        if navix_id not in navix.registry():
            raise ConfigError(f"navix_id={navix_id!r} is not allowed: Navix has no such environment")
        self.navix_id = navix_id
        self.inner = navix.make(navix_id)
        self.height, self.width = int(self.inner.height), int(self.inner.width)
        self.plan_capacity = check_int("plan_capacity", plan_capacity, 2)
        actions = tuple(self.inner.action_set)
        self.num_actions = len(actions)
        self.stay_action = actions.index(navix.actions.done) if navix.actions.done in actions else None

    @property
    def name(self) -> str:
        return self.navix_id

    def default_params(self, horizon: int | None = None) -> NavixParams:
        horizon = self.inner.max_steps if horizon is None else horizon
        return NavixParams(horizon=jnp.int32(check_int("horizon", horizon, 1)))

    def observation_spec(self) -> ObservationSpec:
        return ObservationSpec(image=(self.height, self.width, 4), image_dtype="float32", channels=CHANNELS)

    def init(self, key: jax.Array, params: NavixParams) -> NavixState:
        false = jnp.zeros((), bool)
        return NavixState(timestep=_kept(self.inner.reset(_typed(key))), t=jnp.zeros((), jnp.int32), success=false,
                          collision=false, episode_return=jnp.zeros((), jnp.float32))

    def transition(self, key: jax.Array, state: NavixState, action: jax.Array, params: NavixParams) -> Transition:
        ts = state.timestep
        ts = ts.replace(step_type=jnp.zeros_like(ts.step_type), state=ts.state.replace(key=_typed(key)))
        nxt = self.inner.step(ts, jnp.asarray(action, jnp.int32))
        terminated = nxt.step_type == 2
        events = nxt.state.events
        t = state.t + 1
        reward = jnp.asarray(nxt.reward, jnp.float32)
        collision = terminated & events.ball_hit.happened
        # A step that reaches the goal and is hit counts as a collision, not a success (the
        # gridworlds' rule: success is reaching the goal without colliding).
        new = NavixState(timestep=_kept(nxt), t=t, success=terminated & events.goal_reached.happened & ~collision,
                         collision=collision, episode_return=state.episode_return + reward)
        return Transition(state=new, reward=reward, terminated=terminated, truncated=~terminated & (t >= params.horizon))

    def empty_plan(self) -> Plan:
        return empty_plan(self.plan_capacity)

    def plan(self, state: NavixState, params: NavixParams) -> Plan:
        s = state.timestep.state
        free = s.grid != -1  # [H, W]: -1 is a wall
        if "ball" in s.entities:
            rows, cols = s.entities["ball"].position[:, 0], s.entities["ball"].position[:, 1]
            free = free.at[rows, cols].set(False, mode="drop")
        player = s.entities["player"].position[0]
        goal = s.entities["goal"].position[0]
        path = grid_shortest_path(free, player[::-1], goal[::-1], self.plan_capacity)  # (x, y) = (col, row)
        return Plan(waypoints=path.cells.astype(jnp.float32), count=path.count, partial=~path.reached)

    def draw(self, state: NavixState, plan: Plan, params: NavixParams) -> jax.Array:
        symbols = state.timestep.observation.astype(jnp.float32) / jnp.asarray(SYMBOL_SCALE, jnp.float32)
        cells = plan.waypoints.astype(jnp.int32)
        rows = jnp.where(jnp.arange(plan.capacity) < plan.count, cells[:, 1], self.height)  # off the grid: dropped
        line = jnp.zeros((self.height, self.width), jnp.float32).at[rows, cells[:, 0]].set(1.0, mode="drop")
        return jnp.concatenate([symbols, line[..., None]], axis=-1)

    def metrics(self, state: NavixState) -> dict[str, jax.Array]:
        return {"success": state.success.astype(jnp.float32), "collision": state.collision.astype(jnp.float32),
                "length": state.t.astype(jnp.float32), "return": state.episode_return}


@functools.lru_cache(maxsize=None)
def bound(name: str) -> type:
    """``NavixEnv`` fixed to the Navix environment ``name`` (one class per name), the class
    ``rtmr.make(name)`` builds."""

    class Bound(NavixEnv):
        def __init__(self, plan_capacity: int = 64):
            super().__init__(name, plan_capacity)

    Bound.__name__ = Bound.__qualname__ = "NavixEnv"
    return Bound
