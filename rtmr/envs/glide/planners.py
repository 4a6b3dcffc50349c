"""``mppi``: model-predictive path integral control in JAX, Glide's planner f.

Planned from the state at request time (the real-time wrapper hands the planner the state the
agent saw when it asked), under a **constant-velocity model**: every disk and the goal keep the
velocity of their current burst (``dynamics.drift_velocity``; zero for an idle one), clipped to
their free box. One plan, for ``samples`` S, ``horizon`` H and ``iterations`` I (static):

1. the mean acceleration sequence [H, 2] starts as full acceleration straight at the goal;
2. each iteration draws S sequences around the mean (Gaussian, ``noise × acceleration`` per
   component; the first sample is the mean itself, so the best cost never gets worse), each
   acceleration projected onto the bound ``|a| <= acceleration``; rolls every sequence out through
   the agent's own dynamics (``dynamics.glide``, ``max_speed``); scores it (below); and moves the
   mean to the softmax(-cost / ``temperature``)-weighted average of the samples;
3. the plan is the best rollout seen over all iterations: its positions, the agent's position at
   request time first, as waypoints in world units, ending on the first step inside the goal's
   reach. ``partial`` when that rollout touches a predicted disk or a wall, or never reaches the
   goal within H steps.

The cost of a rollout: the mean over its steps of the distance to the predicted goal (0 from the
step it is reached on), plus ``collision_cost`` × (1 + the share of its steps in contact) when it
comes within ``plan_margin`` of touching a predicted disk or a wall before reaching the goal, plus
``control_cost`` × the mean of |a|² / acceleration².

Randomness: ``fold_in(key(state.seed), state.t)``: the state's own seed (drawn at reset) and its
step, so the same state gives the same plan, and the planner needs no key argument.

Work: S × H × I rollout steps, whatever the state (``work``): ``rtmr latency --by work`` turns it
into a δ that is the same on any machine, and a planner twice as large is twice as slow.

Sizes: ``MPPI(samples, horizon, iterations)``; each left None (the registered ``mppi``) is the
environment's own setting, ``Glide(plan_samples=256, plan_horizon=20, plan_iterations=3)``, so
``rtmr.make("Glide-v0", plan_samples=512)`` (``--options plan_samples=512``) makes a larger
planner that a run's options record.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
from flax import struct

from rtmr.core.planner import Plan, Planner
from rtmr.core.validation import ConfigError, check_int, check_number
from rtmr.envs.glide import dynamics
from rtmr.envs.glide.types import Arena, GlideParams, GlideState


def _project(accelerations: jax.Array, bound: jax.Array) -> jax.Array:
    """[..., 2] accelerations scaled back onto the ball ``|a| <= bound``."""
    return dynamics.limit_speed(accelerations, bound)


def predicted(arena: Arena, state: GlideState, params: GlideParams, horizon: int) -> tuple[jax.Array, jax.Array]:
    """The constant-velocity model: (disks [H, K, 2], goal [H, 2]) float32 centres at steps 1..H
    after ``state``, each clipped to its free box."""
    steps = jnp.arange(1, horizon + 1, dtype=jnp.float32)
    obstacles, goal = state.obstacles, state.goal
    disks = obstacles.position + steps[:, None, None] * dynamics.drift_velocity(obstacles, params.obstacle_speed)
    goals = goal.position + steps[:, None] * dynamics.drift_velocity(goal, params.goal_speed)
    return jnp.clip(disks, *arena.free_box(arena.obstacle_radius)), jnp.clip(goals, *arena.free_box(arena.goal_radius))


def rollout(state: GlideState, params: GlideParams, accelerations: jax.Array) -> jax.Array:
    """Positions [S, H, 2] at steps 1..H of the agent driven by ``accelerations`` [S, H, 2] from
    ``state`` (its position and velocity), through the environment's own point mass."""

    def step(carry, a):
        x, v = carry
        x, v = dynamics.glide(x, v, a, params.max_speed)
        return (x, v), x

    s = accelerations.shape[0]
    start = (jnp.broadcast_to(state.agent, (s, 2)), jnp.broadcast_to(state.velocity, (s, 2)))
    _, xs = jax.lax.scan(step, start, jnp.swapaxes(accelerations, 0, 1))
    return jnp.swapaxes(xs, 0, 1)


@struct.dataclass
class Score:
    """What rollouts are scored on."""

    hit: jax.Array  # [S, H] bool, within the margin of a predicted disk or a wall, on a step before the goal
    distance: jax.Array  # [S, H] float32, the distance still to go to the predicted goal (0 once reached)
    arrive: jax.Array  # [S, H] bool, the goal is first reached on this step, without contact


def score(arena: Arena, positions: jax.Array, disks: jax.Array, goals: jax.Array, margin: jax.Array) -> Score:
    """Score rollouts ``positions`` [S, H, 2] against the predicted ``disks`` [H, K, 2] and
    ``goals`` [H, 2], keeping ``margin`` units from disks and walls."""
    distance = jnp.linalg.norm(positions - goals[None], axis=-1)  # [S, H]
    at_goal = distance < arena.agent_radius + arena.goal_radius
    ended = jnp.cumsum(at_goal, axis=1) - at_goal > 0  # reached on an earlier step: the episode is over
    gaps = jnp.linalg.norm(positions[:, :, None, :] - disks[None], axis=-1)  # [S, H, K]
    hit_disk = jnp.any(gaps < arena.agent_radius + arena.obstacle_radius + margin, axis=-1)
    low, high = arena.free_box(arena.agent_radius)
    hit_wall = ~dynamics.inside(positions, low + margin, high - margin)
    hit = (hit_disk | hit_wall) & ~ended
    return Score(hit=hit, distance=jnp.where(ended | at_goal, 0.0, distance), arrive=at_goal & ~ended & ~hit)


def costs(scored: Score, accelerations: jax.Array, bound: jax.Array, collision_cost: float, control_cost: float
          ) -> jax.Array:
    """[S] float32 cost of each rollout (module docstring)."""
    collided = jnp.any(scored.hit, axis=1)
    effort = jnp.mean(jnp.sum(accelerations**2, axis=-1), axis=1) / jnp.maximum(bound**2, 1e-12)
    return (jnp.mean(scored.distance, axis=1)
            + collision_cost * (collided + jnp.mean(scored.hit, axis=1))
            + control_cost * effort)


def mppi_plan(
    arena: Arena,
    state: GlideState,
    params: GlideParams,
    capacity: int,
    samples: int,
    horizon: int,
    iterations: int,
    temperature: float,
    noise: float,
    collision_cost: float,
    control_cost: float,
) -> Plan:
    """f(s) for one Glide state (module docstring).

    Args:
        arena: the static geometry.
        state: the environment state at request time.
        params: the environment's params (dynamics, disk and goal speeds, ``plan_margin``).
        capacity: K, the plan's capacity (static, >= horizon + 1).
        samples, horizon, iterations: S, H, I (static).
        temperature, noise, collision_cost, control_cost: the MPPI settings (static).

    Returns:
        Plan: [K, 2] float32 waypoints in world units, the agent's position first.
    """
    bound = params.acceleration
    disks, goals = predicted(arena, state, params, horizon)
    toward = goals[0] - state.agent
    toward = toward / jnp.maximum(jnp.linalg.norm(toward), 1e-6)
    mean = jnp.broadcast_to(bound * toward, (horizon, 2))
    key = jax.random.fold_in(jax.random.key(state.seed), state.t)
    first = jnp.arange(samples) == 0

    def iteration(carry, key):
        mean, best_cost, best = carry
        eps = noise * bound * jax.random.normal(key, (samples, horizon, 2))
        accelerations = _project(mean[None] + jnp.where(first[:, None, None], 0.0, eps), bound)
        scored = score(arena, rollout(state, params, accelerations), disks, goals, params.plan_margin)
        cost = costs(scored, accelerations, bound, collision_cost, control_cost)
        weights = jax.nn.softmax(-(cost - jnp.min(cost)) / temperature)
        mean = _project(jnp.einsum("s,shd->hd", weights, accelerations), bound)
        i = jnp.argmin(cost)
        better = cost[i] < best_cost
        return (mean, jnp.where(better, cost[i], best_cost), jnp.where(better, accelerations[i], best)), None

    carry = (mean, jnp.float32(jnp.inf), mean)
    (_, _, best), _ = jax.lax.scan(iteration, carry, jax.random.split(key, iterations))

    positions = rollout(state, params, best[None])  # [1, H, 2]
    scored = score(arena, positions, disks, goals, params.plan_margin)
    arrive = scored.arrive[0]
    reached = jnp.any(arrive)
    count = jnp.where(reached, jnp.argmax(arrive) + 2, horizon + 1).astype(jnp.int32)  # step j is waypoint j
    waypoints = jnp.concatenate([state.agent[None], positions[0]], axis=0)  # [H + 1, 2]
    waypoints = jnp.where((jnp.arange(horizon + 1) < count)[:, None], waypoints, 0.0)
    waypoints = jnp.zeros((capacity, 2), jnp.float32).at[: horizon + 1].set(waypoints)
    return Plan(waypoints=waypoints, count=count, partial=jnp.any(scored.hit[0]) | ~reached)


class MPPI(Planner):
    """``mppi`` (module docstring). The settings are static: each value compiles its own program.

    Args:
        samples: S sampled acceleration sequences per iteration; None: the environment's
            ``plan_samples``.
        horizon: H steps each sequence looks ahead; None: the environment's ``plan_horizon``.
        iterations: I rounds of sampling and updating the mean; None: the environment's
            ``plan_iterations``.
        temperature: λ of the softmax weights, in the cost's units (distance, world units).
        noise: the samples' standard deviation per component, in units of ``acceleration``.
        collision_cost: the cost of a rollout that touches a predicted disk or a wall.
        control_cost: the weight of the mean squared acceleration (in units of ``acceleration``²).
    """

    name = "mppi"

    def __init__(self, samples: int | None = None, horizon: int | None = None, iterations: int | None = None,
                 temperature: float = 1.0, noise: float = 1.0, collision_cost: float = 1000.0,
                 control_cost: float = 0.1):
        for field, value in (("samples", samples), ("horizon", horizon), ("iterations", iterations)):
            if value is not None:
                check_int(field, value, 1)
        self.samples, self.horizon, self.iterations = samples, horizon, iterations
        self.temperature = check_number("temperature", temperature, 0.0, low_open=True)
        self.noise = check_number("noise", noise, 0.0)
        self.collision_cost = check_number("collision_cost", collision_cost, 0.0)
        self.control_cost = check_number("control_cost", control_cost, 0.0)

    def sizes(self, env: Any) -> tuple[int, int, int]:
        """(S, H, I) on ``env``: this planner's own, else the environment's."""
        return (self.samples or env.plan_samples, self.horizon or env.plan_horizon,
                self.iterations or env.plan_iterations)

    def check(self, env: Any) -> None:
        if not isinstance(getattr(env, "arena", None), Arena):
            raise ConfigError(f"planner={self.name!r} is not allowed on {env.name}: it plans Glide's point mass "
                              "among moving disks")
        _, horizon, _ = self.sizes(env)
        capacity = env.empty_plan().capacity
        if horizon + 1 > capacity:
            field = "horizon" if self.horizon is not None else "plan_horizon"
            raise ConfigError(f"{field}={horizon} is not allowed on {env.name}: a plan of {field} + 1 waypoints "
                              f"must fit the plan capacity ({capacity}), so {field} must be <= {capacity - 1}")

    def work(self, env: Any, state: Any, params: Any) -> jax.Array:
        """[] int32 S × H × I: the rollout steps a plan costs, the same for every state."""
        del state, params
        samples, horizon, iterations = self.sizes(env)
        return jnp.int32(samples * horizon * iterations)

    def plan(self, env: Any, state: Any, params: Any) -> Plan:
        samples, horizon, iterations = self.sizes(env)
        return mppi_plan(env.arena, state, params, env.empty_plan().capacity, samples, horizon, iterations,
                         self.temperature, self.noise, self.collision_cost, self.control_cost)
