"""Scripted stand-ins for trained policies: what a world asks of meta-reasoning, measured in
seconds with no training (``rtmr screen``).

One base rule stands in for a learned policy's own choices (``timing_policy``):

* **when to ask**: at the start, and again when the plan is used up (the agent is within the
  body's ``reach`` of its last waypoint, or has none) while the goal is out of sight;
* **how to move**: towards the goal when it is in view, else along the plan; a dodge: where that
  control would bring the agent within ``dodge`` units of an obstacle's predicted position (each
  obstacle assumed to keep its last step's velocity), the safe control nearest to it is taken
  instead, and if no control is safe, the one that keeps farthest away. The dodge reads every
  obstacle from the state (``sight="state"``, the default) or, in the gridworlds, only those the
  egocentric image shows (``sight="view"``): at a small view the state's dodge sees robots a
  learner cannot.

How a control moves the agent is the world's, so the rule reads it from a ``Body``:

* ``GridBody`` (Warehouse, Evade): a control is a 2-unit move; the dodge looks one step ahead;
  walls are not looked at (the environment refuses such a move);
* ``GlideBody`` (Glide): a control is an acceleration and Stay brakes; "towards" is the control
  whose next velocity is nearest full speed at the target; the dodge holds each control for
  ``GLIDE_LOOKAHEAD`` steps (at the defaults, max_speed / acceleration: the time full braking takes
  to stop from top speed) and also keeps 1 unit from the walls, which end a Glide episode.

The paper's baselines are this rule with the method's fixed part applied exactly as a trained
policy's is (``rtmr.train.methods.apply_method``): Freeze stands while waiting, Avoid moves away
from the nearest obstacle while waiting, Fixed (N) asks on the clock. The learned-timing stand-in is
the rule itself (it moves while waiting). Two probes measure the world rather than a method:
``one plan`` never asks again after its first plan, and ``safe freeze`` (Freeze that asks only when
no obstacle is within the threat distance) is the danger of waiting that no timing can avoid.
``with_reasks`` adds the rule's requests to a trained policy: what it would do if it asked again.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp

from rtmr.agents.control import follow_plan_control, nearest_waypoint, toward
from rtmr.core.interface import MOVES, STAY, observation_parts
from rtmr.core.validation import ConfigError
from rtmr.envs.gridworld.observation import GOAL

#: policy(key, state, observation, params) -> [] int32 joint action, for one unbatched environment
#: (``params`` the environment's traced settings: a point mass's acceleration is one).
Policy = Callable[[jax.Array, Any, Any, Any], jax.Array]
#: Steps a Glide dodge holds each control when it looks ahead (``GlideBody.margins``).
GLIDE_LOOKAHEAD = 4


def goal_in_view(observation: Any) -> jax.Array:
    """[] bool: the goal channel of the egocentric image shows the goal."""
    image, _ = observation_parts(observation.base, ())
    return jnp.any(image[..., GOAL] > 0)


def nearest_obstacle(state: Any) -> tuple[jax.Array, jax.Array]:
    """(distance [] float32 between centres, position [2]) of the obstacle nearest the agent
    (infinitely far when the world has none)."""
    es = state.env_state
    positions = es.obstacles.position
    if positions.shape[0] == 0:
        return jnp.float32(jnp.inf), es.agent
    d = jnp.linalg.norm((positions - es.agent).astype(jnp.float32), axis=-1)
    i = jnp.argmin(d)
    return d[i], positions[i]


def plan_used_up(state: Any, reach: float = 0.5) -> jax.Array:
    """[] bool: no plan, or the agent is within ``reach`` units of its last waypoint."""
    plan = state.plan
    position = state.env_state.agent.astype(jnp.float32)
    last = plan.waypoints[jnp.maximum(plan.count - 1, 0)]
    return plan.is_empty | (jnp.sum((last - position) ** 2) <= reach**2)


@dataclasses.dataclass(frozen=True)
class GridBody:
    """A gridworld's agent (Warehouse, Evade): a control moves it 2 units, walls refuse a move."""

    contact: float  # centre distance at which an obstacle side-on touches the agent, units
    corner_contact: float  # the largest centre distance at which the shapes still touch, units
    reach: float = 0.5  # a waypoint closer than this is reached, units
    #: the dodge looks only at obstacles whose centre is nearer the agent than this on both axes,
    #: units: infinite reads every obstacle from the state; ``of(world, sight="view")`` sets the
    #: view's half side plus the obstacle's half side (a disk's radius: the square around it),
    #: what the egocentric image shows.
    sight: float = float("inf")

    @classmethod
    def of(cls, world: Any, sight: str = "state") -> GridBody:
        from rtmr.envs.gridworld.geometry import AGENT_HALF, CELL

        box = getattr(world, "obstacle_kind", "box") == "box"
        corner = (2.0**0.5 * (AGENT_HALF + world.obstacle_size) if box
                  else 2.0**0.5 * AGENT_HALF + world.obstacle_size)
        seen = world.view_size * CELL / 2 + world.obstacle_size if sight == "view" else float("inf")
        return cls(contact=float(AGENT_HALF + world.obstacle_size), corner_contact=float(corner), sight=float(seen))

    def obstacle_speed(self, params: Any) -> float:
        """Units per step an obstacle moves at most: 1 in both gridworlds (robots and blobs)."""
        del params
        return 1.0

    def toward(self, state: Any, target: jax.Array, params: Any) -> jax.Array:
        del params
        return toward(state.env_state.agent, target)

    def follow(self, state: Any, params: Any) -> jax.Array:
        del params
        return follow_plan_control(state.plan, state.env_state.agent, self.reach)

    def margins(self, state: Any, params: Any, dodge: float) -> jax.Array:
        """[5] float32: per control, the clearance of its next position from every obstacle's
        predicted next position, less ``dodge`` (>= 0: safe)."""
        from rtmr.envs.gridworld.env import AGENT_SPEED

        del params
        es = state.env_state
        predicted = (2 * es.obstacles.position - es.previous_obstacles).astype(jnp.float32)  # [K, 2]
        nxt = (es.agent + AGENT_SPEED * MOVES).astype(jnp.float32)  # [5, 2]
        seen = jnp.all(jnp.abs(es.obstacles.position - es.agent) < self.sight, axis=-1)  # [K]
        distance = jnp.where(seen[None], jnp.linalg.norm(nxt[:, None, :] - predicted[None], axis=-1), jnp.inf)
        return jnp.min(distance, axis=-1) - dodge  # [5]


@dataclasses.dataclass(frozen=True)
class GlideBody:
    """Glide's point mass: a control is an acceleration (Stay brakes), walls end the episode."""

    arena: Any  # rtmr.envs.glide.types.Arena
    lookahead: int = GLIDE_LOOKAHEAD

    @property
    def contact(self) -> float:
        return float(self.arena.agent_radius + self.arena.obstacle_radius)

    @property
    def corner_contact(self) -> float:  # disks touch at one distance, whatever the bearing
        return self.contact

    @property
    def reach(self) -> float:  # within its own radius of a waypoint
        return float(self.arena.agent_radius)

    def obstacle_speed(self, params: Any) -> jax.Array:
        return params.obstacle_speed

    def _velocities(self, state: Any, params: Any) -> jax.Array:
        """[5, 2] the agent's velocity after one step of each control."""
        from rtmr.envs.glide import dynamics

        v = state.env_state.velocity
        deltas = jax.vmap(lambda a: dynamics.control_delta(a, v, params.acceleration))(jnp.arange(5))
        return dynamics.limit_speed(v + deltas, params.max_speed)

    def toward(self, state: Any, target: jax.Array, params: Any) -> jax.Array:
        """The control whose next velocity is nearest full speed straight at ``target`` (Stay,
        braking, when the agent is within ``reach`` of it)."""
        offset = target - state.env_state.agent
        distance = jnp.linalg.norm(offset)
        want = params.max_speed * offset / jnp.maximum(distance, 1e-6)
        want = jnp.where(distance <= self.reach, jnp.zeros(2), want)
        return jnp.argmin(jnp.sum((self._velocities(state, params) - want) ** 2, axis=-1)).astype(jnp.int32)

    def follow(self, state: Any, params: Any) -> jax.Array:
        """``toward`` the first waypoint after the one nearest the agent that lies beyond
        ``reach`` (a carrot: MPPI's waypoints are one step apart, closer than ``reach`` at low
        speed), else the last; Stay, braking, without a plan."""
        plan = state.plan
        index = jnp.arange(plan.capacity)
        d, nearest = nearest_waypoint(plan, state.env_state.agent)
        ahead = (index < plan.count) & (index > nearest) & (d > self.reach**2)
        target = plan.waypoints[jnp.where(jnp.any(ahead), jnp.argmax(ahead), jnp.maximum(plan.count - 1, 0))]
        return jnp.where(plan.count == 0, STAY, self.toward(state, target, params)).astype(jnp.int32)

    def margins(self, state: Any, params: Any, dodge: float) -> jax.Array:
        """[5] float32: per control held ``lookahead`` steps, the least over those steps of the
        agent's clearance from every disk's predicted centre less ``dodge``, and of its clearance
        from the walls less 1 unit (>= 0: safe)."""
        from rtmr.envs.glide import dynamics

        es = state.env_state
        low, high = self.arena.free_box(self.arena.agent_radius)
        disk_velocity = es.obstacles.position - es.previous_obstacles  # [K, 2]

        def hold(action):
            def step(carry, k):
                x, v = carry
                x, v = dynamics.glide(x, v, dynamics.control_delta(action, v, params.acceleration), params.max_speed)
                disks = es.obstacles.position + k * disk_velocity
                gap = jnp.min(jnp.linalg.norm(disks - x, axis=-1), initial=jnp.inf) - dodge
                wall = jnp.min(jnp.concatenate([x - low, high - x])) - 1.0
                return (x, v), jnp.minimum(gap, wall)

            steps = jnp.arange(1, self.lookahead + 1, dtype=jnp.float32)
            _, margins = jax.lax.scan(step, (es.agent, es.velocity), steps)
            return jnp.min(margins)

        return jax.vmap(hold)(jnp.arange(5))


#: What the stand-ins' dodge reads (``body_for``): every obstacle from the state, or only those the
#: egocentric image shows.
SIGHTS = ("state", "view")


def body_for(env: Any, sight: str = "state") -> GridBody | GlideBody:
    """The ``Body`` of the real-time ``env``'s world, its dodge reading ``sight`` (``SIGHTS``); a
    ``ConfigError`` for a world the stand-ins cannot move (they read its state: the agent, the
    obstacles, the plan)."""
    from rtmr.envs.glide import Glide
    from rtmr.envs.gridworld.env import GridWorld

    if sight not in SIGHTS:
        raise ConfigError(f"sight={sight!r} is not allowed: the dodge reads {' or '.join(SIGHTS)}")
    world = env.env
    if isinstance(world, GridWorld):
        return GridBody.of(world, sight)
    if isinstance(world, Glide):
        if sight != "state":
            raise ConfigError(f"sight={sight!r} is not allowed for Glide: its dodge reads the state only "
                              "(a view-limited dodge is built for the gridworlds)")
        return GlideBody(world.arena)
    raise ConfigError(f"{type(world).__name__} has no stand-in: the stand-ins read the state of a gridworld "
                      "(Warehouse, Evade) or of Glide")


def dodged(state: Any, preferred: jax.Array, dodge: float, body: Any, params: Any) -> jax.Array:
    """[] int32: ``preferred`` if it keeps ``dodge`` units from every obstacle's predicted
    position (``body.margins``), else the safe control that strays least from it, else the control
    that keeps farthest from the obstacles."""
    if state.env_state.obstacles.position.shape[0] == 0:
        return preferred
    margins = body.margins(state, params, dodge)
    safe = margins >= 0
    want = MOVES[preferred].astype(jnp.float32)
    agreement = jnp.sum(MOVES.astype(jnp.float32) * want, axis=-1) - 0.5 * (jnp.arange(5) == STAY)
    choice = jnp.argmax(jnp.where(safe, agreement, -jnp.inf))
    return jnp.where(safe[preferred], preferred,
                     jnp.where(jnp.any(safe), choice, jnp.argmax(margins))).astype(jnp.int32)


def reask_due(state: Any, observation: Any, body: Any) -> jax.Array:
    """[] bool: the base rule asks now: nothing is in flight, the plan is used up
    (``plan_used_up`` within ``body.reach``) and the goal is out of view."""
    return (state.wait == 0) & plan_used_up(state, body.reach) & ~goal_in_view(observation)


def timing_policy(n_control: int, dodge: float, body: Any) -> Policy:
    """The base rule (module docstring): asks when the plan is used up and the goal unseen,
    chases a seen goal, follows the plan, dodges obstacles (``dodged``, ``dodge`` units), each
    move as ``body`` makes it."""

    def act(key: jax.Array, state: Any, observation: Any, params: Any) -> jax.Array:
        del key
        seen = goal_in_view(observation)
        request = reask_due(state, observation, body)
        control = jnp.where(seen, body.toward(state, state.env_state.goal.position, params), body.follow(state, params))
        return (dodged(state, control, dodge, body, params) + n_control * request).astype(jnp.int32)

    return act


def base_rule(env: Any, sight: str = "state") -> Policy:
    """The base rule for the real-time ``env`` (``timing_policy`` with its world's ``body_for``,
    whose dodge reads ``sight``), dodging at one unit beyond the largest centre distance at which
    the shapes still touch."""
    body = body_for(env, sight)
    return timing_policy(env.n_control, dodge=body.corner_contact + 1.0, body=body)


def with_method(base: Policy, method: str, env: Any) -> Policy:
    """``base`` with ``method``'s fixed part applied on the real-time ``env`` as a trained policy's is."""
    from rtmr.train.methods import apply_method, check_method

    check_method(method, env)
    return lambda key, state, observation, params: apply_method(method, env, state, observation,
                                                                base(key, state, observation, params))


def with_reasks(act: Callable[[jax.Array, Any, Any], jax.Array], env: Any,
                only_at: Any = None) -> Callable[[jax.Array, Any, Any], jax.Array]:
    """A batched policy (``act(keys [E], states [E], observations [E]) -> joint actions [E]``, a
    trained one's ``rtmr.train.policy.make_act`` say, its method applied) that also asks whenever
    the base rule would (``reask_due``): its own control and its own requests are kept, and a
    request is added where it asked for none. What a learned policy would do if it asked again as
    the stand-ins do; since nothing is then in flight, an added request discards nothing.

    ``only_at`` ([H + 1, W + 1] bool over a gridworld's integer agent centres, indexed [y, x]; e.g.
    ``rtmr.envs.warehouse.layout.out_of_the_way``): add a request only where the agent stands on a
    True position, such as where no robot can reach a Freeze that waits."""
    body = body_for(env)
    n_control = env.n_control
    where = None if only_at is None else jnp.asarray(only_at, bool)

    def wrapped(keys: jax.Array, states: Any, observations: Any) -> jax.Array:
        action = act(keys, states, observations)
        due = jax.vmap(lambda s, o: reask_due(s, o, body))(states, observations)
        if where is not None:
            agent = states.env_state.agent  # [E, 2] int (x, y) world units
            due = due & where[agent[:, 1], agent[:, 0]]
        return jnp.where(due & (action < n_control), action + n_control, action).astype(jnp.int32)

    return wrapped


def one_plan(base: Policy, n_control: int) -> Policy:
    """``base`` that never asks again once a plan has been asked for."""

    def act(key: jax.Array, state: Any, observation: Any, params: Any) -> jax.Array:
        action = base(key, state, observation, params)
        asked = (state.wait > 0) | ~state.plan.is_empty
        return jnp.where(asked, action % n_control, action).astype(jnp.int32)

    return act


def threat_distance(body: Any, delay: int, params: Any) -> Any:
    """The distance within which an obstacle can reach the agent while a plan of δ = ``delay``
    steps is computed: δ × the obstacles' top speed + side-on contact, units."""
    return delay * body.obstacle_speed(params) + body.contact


def safe_freeze(base: Policy, env: Any, body: Any, delay: int) -> Policy:
    """Freeze that asks only while no obstacle is within the threat distance
    (``threat_distance``; and stands while waiting): how often waiting is hit when it is done as
    safely as a timing rule can."""
    freeze = with_method(base, "freeze", env)
    n_control = env.n_control

    def act(key: jax.Array, state: Any, observation: Any, params: Any) -> jax.Array:
        action = freeze(key, state, observation, params)
        distance, _ = nearest_obstacle(state)
        threat = threat_distance(body, delay, params)
        asks = action >= n_control
        return jnp.where(asks & (distance < threat), action % n_control, action).astype(jnp.int32)

    return act
