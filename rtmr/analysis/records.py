"""Behaviour records: when, why and how often a trained agent plans (``rtmr analyze``).

The records come from the evaluation rollout itself (``rtmr.eval.evaluate.make_rollout``, same
keys, same ``make_act`` policy with the method applied), through its per-step ``trace`` hook. One
row per step an episode takes, read at the state s_t the agent chose from (before its action):

=====================  ============================================================================
field                  meaning
=====================  ============================================================================
``episode``, ``t``     evaluation episode index and step
``control``            the executed control a^c_t (0-4: Up, Down, Right, Left, Stay; after the method)
``request``            the executed plan bit a^p_t (after the method: fixed-N's schedule)
``policy_request``     the policy's own plan bit, before any method override: the plan bit of the
                       sampled joint action (sampled), or of the mode over the parts the policy
                       chooses with the plan bit counted as chosen (deterministic; for fixed-N the
                       joint mode, what ``full`` would execute). Differs from ``request`` only for
                       fixed-N
``p_request``          P(a^p = 1 | s_t) = Σ_c π(c, 1 | s_t), the policy's marginal, from its logits
``wait``               w_t (0: nothing in flight)
``plan_age``           the wrapper's plan age: steps since the current plan arrived (since reset
                       while there is none)
``has_plan``           p_t ≠ ∅
``discard``            the request discards a computation in progress (a^p_t = 1 and w_t > 0)
``deliver``            a plan arrives on this step (it is p_{t+1})
``plan_distance``      agent centre to the current plan's polyline, world units (NaN: no plan)
``goal_moved``         how far the goal has moved since the state the current plan was computed
                       from (the state at its request), world units (NaN: no plan)
``plan_blocked``       fraction of the plan's remaining waypoints (from the one nearest the agent
                       on) where the agent would now touch an obstacle (NaN: no plan): its square
                       overlapping one in a gridworld, its disk within contact of one in Glide
``obstacle_distance``  agent centre to the nearest obstacle centre, world units
``goal_in_view``       the goal shows in the observation's goal channel
``agent_x/y``,         positions at s_t, world units
``goal_x/y``
``outcome``            the episode's: success, collision or timeout
=====================  ============================================================================

The per-episode table holds the wrapper's own counters (``plans_requested``, ``plans_delivered``,
``plans_discarded``) and the outcome; ``check_counters`` verifies the step rows against them.
The gridworlds (Warehouse, Evade) and Glide are analysed (``waypoints_blocked`` and ``wall_grid``
say how each touches and where its walls are); any other world is refused.
"""

from __future__ import annotations

import dataclasses
import gzip
import io
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from rtmr.core.interface import STAY
from rtmr.core.validation import ConfigError
from rtmr.core.vector import in_chunks, plans_in_flight
from rtmr.envs.gridworld.env import GridWorld

OUTCOMES = ("success", "collision", "timeout")
#: Step fields written with integer format; the rest are floats (rounded to 4 significant digits).
#: (Positions are written as integers where they are integers, the gridworlds', and as floats in Glide.)
_INTEGER_FIELDS = ("episode", "t", "control", "request", "policy_request", "wait", "plan_age", "has_plan", "discard",
                   "deliver", "goal_in_view")


@dataclasses.dataclass(frozen=True)
class Behaviour:
    """The behaviour of one run at one δ and mode.

    Attributes:
        meta: run, env, method, preset, delay, deterministic, episodes, label.
        steps: name -> [N] array, one row per step taken (episodes concatenated in order).
        episodes: name -> [E] array, one row per episode (the wrapper's counters and the outcome).
    """

    meta: dict[str, Any]
    steps: dict[str, np.ndarray]
    episodes: dict[str, np.ndarray]


# --- the per-step trace (inside the jitted rollout) --------------------------------------------


def point_polyline_distance(point: jax.Array, waypoints: jax.Array, count: jax.Array) -> jax.Array:
    """Distance from ``point`` [2] to the polyline through the first ``count`` of ``waypoints``
    [K, 2]; [] float32, NaN when ``count == 0``."""
    p = point.astype(jnp.float32)
    a, b = waypoints[:-1], waypoints[1:]  # [K-1, 2] segments
    ab = b - a
    s = jnp.clip(jnp.sum((p - a) * ab, -1) / jnp.maximum(jnp.sum(ab * ab, -1), 1e-9), 0.0, 1.0)
    seg = jnp.linalg.norm(a + s[:, None] * ab - p, axis=-1)
    seg = jnp.where(jnp.arange(a.shape[0]) < count - 1, seg, jnp.inf)
    first = jnp.linalg.norm(waypoints[0] - p)  # a one-waypoint plan is a point
    d = jnp.minimum(jnp.min(seg), first)
    return jnp.where(count > 0, d, jnp.nan)


def analysable(world: Any) -> None:
    """Refuse (``ConfigError``) a world whose touching and walls ``waypoints_blocked`` and
    ``wall_grid`` do not know."""
    from rtmr.envs.glide import Glide

    if not isinstance(world, (GridWorld, Glide)):
        raise ConfigError(f"env={world.name!r} is not allowed: analysis needs a gridworld (Warehouse, Evade) or Glide")


def waypoints_blocked(world: Any, points: jax.Array, obstacles: jax.Array) -> jax.Array:
    """[K] bool: the agent at each of ``points`` [K, 2] would touch an obstacle at ``obstacles``
    [M, 2]: a gridworld's square overlap (``GridWorld.hits``, waypoints rounded to the lattice),
    Glide's disks within ``agent_radius + obstacle_radius``."""
    if isinstance(world, GridWorld):
        return jax.vmap(lambda c: jnp.any(world.hits(c, obstacles)))(jnp.round(points).astype(jnp.int32))
    contact = world.arena.agent_radius + world.arena.obstacle_radius
    gaps = jnp.linalg.norm(points[:, None, :] - obstacles[None].astype(jnp.float32), axis=-1)  # [K, M]
    return jnp.any(gaps < contact, axis=-1)


def wall_grid(world: Any) -> np.ndarray:
    """[H_cells, W_cells] bool, the world's walls on cells of ``CELL`` units (the time-out map's
    background): ``GridWorld.walls``; for Glide its border band."""
    from rtmr.envs.gridworld.geometry import CELL

    if isinstance(world, GridWorld):
        return np.asarray(world.walls)
    n, band = int(round(world.arena.size / CELL)), max(int(round(world.arena.wall / CELL)), 1)
    grid = np.zeros((n, n), bool)
    grid[:band], grid[-band:], grid[:, :band], grid[:, -band:] = True, True, True, True
    return grid


def plan_blocked_fraction(world: Any, agent: jax.Array, waypoints: jax.Array, count: jax.Array,
                          obstacles: jax.Array) -> jax.Array:
    """Fraction of the plan's remaining waypoints (index >= that of the waypoint nearest ``agent``)
    where the agent would touch an obstacle at ``obstacles`` [K, 2] (``waypoints_blocked``); NaN
    for no plan."""
    idx = jnp.arange(waypoints.shape[0])
    valid = idx < count
    d = jnp.where(valid, jnp.linalg.norm(waypoints - agent.astype(jnp.float32), axis=-1), jnp.inf)
    remaining = valid & (idx >= jnp.argmin(d))
    blocked = waypoints_blocked(world, waypoints, obstacles)
    n = jnp.sum(remaining)
    return jnp.where(n > 0, jnp.sum(blocked & remaining) / jnp.maximum(n, 1), jnp.nan)


def make_trace(env: Any, loaded: Any, deterministic: bool):
    """The ``trace`` for ``make_rollout``: the step fields of the module docstring (all but the
    goal's movement, which needs the request history and is added by ``derive``).

    Args:
        env: the real-time environment (a gridworld or Glide inside: ``analysable``).
        loaded: the policy and its method (``rtmr.train.checkpoint.LoadedPolicy``).
        deterministic: as the rollout's ``make_act``.
    """
    from rtmr.agents.standins import goal_in_view
    from rtmr.train.methods import learned_components

    policy_apply, method = loaded.policy_apply, loaded.method
    world = env.env
    analysable(world)
    n_control = env.n_control

    def one(state, observation):
        es = state.env_state
        plan = state.plan
        obstacles = es.obstacles.position
        return {
            "plan_distance": point_polyline_distance(es.agent, plan.waypoints, plan.count),
            "plan_blocked": plan_blocked_fraction(world, es.agent, plan.waypoints, plan.count, obstacles),
            "obstacle_distance": jnp.min(jnp.linalg.norm((obstacles - es.agent).astype(jnp.float32), axis=-1)),
            "goal_in_view": goal_in_view(observation),
        }

    def trace(keys, states, observations, actions, transition):
        logits = policy_apply.logits(policy_apply.params, observations)
        # the same draw (same key) or mode as make_act's, but with the plan bit left to the policy
        control_learned, _ = learned_components(method, states, observations)
        own = policy_apply(policy_apply.params, observations, keys, deterministic, control_learned, True)
        es = states.env_state
        return {
            "t": states.t,
            "control": actions % n_control,
            "request": actions >= n_control,
            "policy_request": own >= n_control,
            "p_request": jnp.sum(jax.nn.softmax(logits, axis=-1)[..., n_control:], axis=-1),
            "wait": states.wait,
            "plan_age": states.plan_age,
            "has_plan": states.plan.count > 0,
            "discard": (actions >= n_control) & (states.wait > 0),
            "deliver": transition.state.plans_delivered > states.plans_delivered,
            "agent_x": es.agent[:, 0],
            "agent_y": es.agent[:, 1],
            "goal_x": es.goal.position[:, 0],
            "goal_y": es.goal.position[:, 1],
            **jax.vmap(one)(states, observations),
        }

    return trace


# --- collecting and deriving (host side) ------------------------------------------------------


def collect(env: Any, params: Any, loaded: Any, episodes: int, deterministic: bool, batch: int = 256,
            meta: dict[str, Any] | None = None) -> Behaviour:
    """Run ``episodes`` evaluation episodes of ``loaded`` (``rtmr.train.policy.load_policy``)
    through the evaluation rollout and record every step.

    Args:
        env, params: the real-time environment and its params (δ as analysed).
        loaded: the trained policy with its method.
        episodes: E, the evaluation episodes 0 .. E-1 (the same start states as ``rtmr evaluate``).
        deterministic: take the mode instead of sampling.
        batch: episodes run together (static; the last chunk is padded).
        meta: extra fields for ``Behaviour.meta``.
    """
    from rtmr.eval.evaluate import horizon, make_rollout
    from rtmr.train.policy import make_act

    if episodes < 1:
        raise ConfigError(f"episodes={episodes} is not allowed: it must be >= 1")
    act = make_act(loaded, env, deterministic=deterministic)
    rollout = make_rollout(env, act, horizon(params), trace=make_trace(env, loaded, deterministic))
    batch = min(batch, episodes)
    def chunk(start: int, keep: int) -> dict[str, np.ndarray]:
        """One chunk's final outcomes [keep] and, under ``step/``, its rows of steps taken."""
        out = jax.device_get(rollout(params, jnp.arange(start, start + batch, dtype=jnp.int32)))
        trace = {k: np.asarray(v)[:, :keep] for k, v in out.pop("steps").items()}  # [T, keep]
        ids = np.broadcast_to(np.arange(start, start + keep), trace["active"].shape)
        # episode-major order: transpose to [keep, T] before selecting the steps taken
        active = trace.pop("active").T
        rows = {"episode": ids.T[active], **{k: v.T[active] for k, v in trace.items()}}
        return {**{k: np.asarray(v)[:keep] for k, v in out.items()}, **{f"step/{k}": v for k, v in rows.items()}}

    joined = in_chunks(episodes, batch, chunk)
    per_episode = {k: v for k, v in joined.items() if not k.startswith("step/")}
    if not per_episode["done"].all():
        raise RuntimeError("an analysed episode did not end within the horizon")
    step_rows = {k[len("step/"):]: v for k, v in joined.items() if k.startswith("step/")}
    return derive(step_rows, per_episode, dict(meta or {}, episodes=episodes, deterministic=deterministic))


def outcome_codes(per_episode: dict[str, np.ndarray]) -> np.ndarray:
    """[E] int index into ``OUTCOMES`` (success, collision, timeout)."""
    success = np.asarray(per_episode["success"]) > 0
    collision = np.asarray(per_episode["collision"]) > 0
    return np.where(collision, 1, np.where(success, 0, 2))


def plan_sources(request: np.ndarray, deliver: np.ndarray) -> np.ndarray:
    """For one episode's steps [L]: the step whose state the current plan p_t was computed from
    (its request step), or -1 while there is no plan.

    A plan delivered on step d (it is p_{d+1}) was requested on the latest request step before d;
    p_t is the plan of the latest delivery before t.
    """
    idx = np.arange(len(request))
    last_request = np.maximum.accumulate(np.where(request, idx, -1))
    last_delivery = np.maximum.accumulate(np.where(deliver, idx, -1))
    before = np.concatenate([[-1], last_delivery[:-1]])  # latest delivery strictly before t
    return np.where(before >= 0, last_request[np.maximum(before, 0)], -1)


def derive(steps: dict[str, np.ndarray], per_episode: dict[str, np.ndarray], meta: dict[str, Any]) -> Behaviour:
    """Add the fields that need an episode's history (``goal_moved``) and the outcomes."""
    steps = {k: np.asarray(v) for k, v in steps.items()}
    episode = steps["episode"]
    goal = np.stack([steps["goal_x"], steps["goal_y"]], -1).astype(np.float32)
    moved = np.full(len(episode), np.nan, np.float32)
    bounds = np.flatnonzero(np.diff(episode)) + 1
    for lo, hi in zip(np.r_[0, bounds], np.r_[bounds, len(episode)]):
        source = plan_sources(steps["request"][lo:hi], steps["deliver"][lo:hi])
        has = source >= 0
        if not np.array_equal(has, steps["has_plan"][lo:hi]):
            raise RuntimeError(f"episode {episode[lo]}: the request history does not explain the plans seen")
        g = goal[lo:hi]
        moved[lo:hi][has] = np.linalg.norm(g[has] - g[source[has]], axis=-1)
    steps["goal_moved"] = moved
    codes = outcome_codes(per_episode)
    steps["outcome"] = np.asarray(OUTCOMES)[codes[episode]]
    episodes = {
        "episode": np.arange(len(codes)),
        "outcome": np.asarray(OUTCOMES)[codes],
        **{k: np.asarray(per_episode[k]).astype(np.int64)
           for k in ("length", "plans_requested", "plans_delivered", "plans_discarded")},
        "return": np.asarray(per_episode["return"], np.float32),
    }
    episodes["plans_in_flight"] = plans_in_flight(episodes)
    return Behaviour(meta=meta, steps=steps, episodes=episodes)


def check_counters(records: Behaviour) -> dict[str, bool]:
    """Whether the step rows add up to the wrapper's own per-episode counters (and lengths)."""
    steps, ep = records.steps, records.episodes
    n = len(ep["episode"])
    def count(field):
        return np.bincount(steps["episode"], weights=steps[field].astype(np.float64), minlength=n)

    return {
        "plans_requested": bool(np.array_equal(count("request"), ep["plans_requested"])),
        "plans_delivered": bool(np.array_equal(count("deliver"), ep["plans_delivered"])),
        "plans_discarded": bool(np.array_equal(count("discard"), ep["plans_discarded"])),
        "length": bool(np.array_equal(np.bincount(steps["episode"], minlength=n), ep["length"])),
        "in_flight_is_0_or_1": bool(np.isin(ep["plans_in_flight"], (0, 1)).all()),
    }


# --- tables on disk ---------------------------------------------------------------------------


def _format(name: str, values: np.ndarray) -> np.ndarray:
    values = np.asarray(values)
    if values.dtype.kind in "US":
        return values.astype(str)
    if values.dtype == bool or name in _INTEGER_FIELDS or values.dtype.kind in "iu":
        return values.astype(np.int64).astype(str)
    out = np.char.mod("%.4g", values.astype(np.float64))
    return np.where(np.isnan(values), "", out)


def write_table(path: str | Path, table: dict[str, np.ndarray]) -> None:
    """A gzip CSV with one column per field (empty cells are NaN)."""
    names = list(table)
    columns = [_format(k, table[k]) for k in names]
    text = io.StringIO()
    text.write(",".join(names) + "\n")
    for row in zip(*columns):
        text.write(",".join(row) + "\n")
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    with gzip.open(path, "wt", compresslevel=6) as f:
        f.write(text.getvalue())


def read_table(path: str | Path) -> dict[str, np.ndarray]:
    """The inverse of ``write_table``: a column of whole numbers without empty cells as int64 (so
    ``episode`` indexes the episode table again, as ``last_steps`` does), other numeric columns as
    float64 (NaN for empty), text as str."""
    with gzip.open(path, "rt") as f:
        header = f.readline().rstrip("\n").split(",")
        cells = [line.rstrip("\n").split(",") for line in f]
    table = {}
    for i, name in enumerate(header):
        column = [row[i] for row in cells]
        try:
            values = np.array([float(c) if c else np.nan for c in column])
        except ValueError:
            table[name] = np.array(column)
            continue
        whole = all(c.lstrip("-").isdigit() for c in column)
        table[name] = values.astype(np.int64) if whole and column else values
    return table


# --- summary ----------------------------------------------------------------------------------

#: Summary fields in table order: (key, column title, format).
SUMMARY_COLUMNS = (
    ("requests", "requests / ep", "{:.2f}"),
    ("delivered", "delivered / ep", "{:.2f}"),
    ("discarded", "discarded / ep", "{:.2f}"),
    ("in_flight", "in flight at end / ep", "{:.2f}"),
    ("share_while_waiting", "requests while waiting", "{:.0%}"),
    ("requests_before_first_plan", "requests before the first plan / ep", "{:.2f}"),
    ("no_request_share", "episodes without a request", "{:.0%}"),
    ("first_request_t", "first request at t (median)", "{:.0f}"),
    ("plan_age_at_request", "plan age at request", "{:.1f}"),
    ("goal_moved_at_request", "goal moved at request", "{:.1f}"),
    ("blocked_at_request", "plan blocked at request", "{:.0%}"),
    ("steps_between_requests", "steps between requests", "{:.1f}"),
    ("mean_p_request", "mean P(request)", "{:.3f}"),
    ("max_p_request", "max P(request)", "{:.3f}"),
    ("policy_request_rate", "policy's own request rate", "{:.3f}"),
    ("success_rate", "success", "{:.1%}"),
    ("collision_rate", "collision", "{:.1%}"),
    ("collision_while_waiting_rate", "collision while a plan is in progress", "{:.1%}"),
    ("timeout_rate", "time-out", "{:.1%}"),
    ("timeout_still_share", "time-outs: last 50 steps standing still", "{:.0%}"),
    ("timeout_stay_share", "time-outs: last 50 steps choosing Stay", "{:.0%}"),
    ("timeout_goal_seen_share", "time-outs: goal ever in view", "{:.0%}"),
    ("timeout_last_request_t", "time-outs: last request at t (median)", "{:.0f}"),
    ("timeout_no_request_share", "time-outs: without a request", "{:.0%}"),
    ("timeout_span", "time-outs: last 50 steps' span, units (median)", "{:.0f}"),
    ("timeout_plan_age", "time-outs: plan age at the end (median)", "{:.0f}"),
    ("timeout_goal_moved", "time-outs: goal moved since the plan's request, at the end (median)", "{:.0f}"),
    ("timeout_p_request", "time-outs: last 50 steps' mean P(request)", "{:.3f}"),
)


def request_intervals(records: Behaviour) -> np.ndarray:
    """Steps between consecutive requests within an episode, [M] int."""
    s = records.steps
    idx = np.flatnonzero(s["request"])
    if idx.size < 2:
        return np.zeros(0, np.int64)
    same = s["episode"][idx[1:]] == s["episode"][idx[:-1]]
    return (s["t"][idx[1:]] - s["t"][idx[:-1]])[same].astype(np.int64)


def last_steps(records: Behaviour, outcome: str = "timeout", n: int = 50) -> np.ndarray:
    """[N] bool: the step rows among the last ``n`` of episodes that ended with ``outcome``."""
    s = records.steps
    length = records.episodes["length"][s["episode"]]
    return (s["outcome"] == outcome) & (s["t"] >= length - n)


def _request_steps(records: Behaviour, reduce: np.ufunc) -> np.ndarray:
    """[E] float: ``reduce`` (np.minimum or np.maximum) of each episode's request steps t, NaN for
    an episode without a request."""
    s = records.steps
    req = s["request"].astype(bool)
    out = np.full(len(records.episodes["episode"]), np.inf if reduce is np.minimum else -np.inf)
    reduce.at(out, s["episode"][req].astype(np.int64), s["t"][req].astype(float))
    out[np.isinf(out)] = np.nan
    return out


def first_request_steps(records: Behaviour) -> np.ndarray:
    """[E] float: t of each episode's first request, NaN for an episode without one."""
    return _request_steps(records, np.minimum)


def last_request_steps(records: Behaviour) -> np.ndarray:
    """[E] float: t of each episode's last request, NaN for an episode without one."""
    return _request_steps(records, np.maximum)


def _last_rows(records: Behaviour) -> np.ndarray:
    """[E] the step row of each episode's last step (rows hold the episodes in order)."""
    return np.cumsum(records.episodes["length"]) - 1


def _last_wait(records: Behaviour) -> np.ndarray:
    """[E] w_t on each episode's last step (> 0: it ended while a plan was in progress; for
    Freeze, while standing still by the method's rule)."""
    return records.steps["wait"][_last_rows(records)]


def _timeout_search(records: Behaviour) -> tuple[float, float, float]:
    """Of the episodes that timed out: the share in which the goal was ever in view, the median t of
    their last request (episodes without one left out) and the share without any request; NaN where
    nothing counts. A time-out that never saw its goal and last asked early was lost, not stuck."""
    s, ep = records.steps, records.episodes
    timed_out = ep["outcome"] == "timeout"
    if not timed_out.any():
        return float("nan"), float("nan"), float("nan")
    seen = np.zeros(len(timed_out), bool)
    seen[s["episode"][s["goal_in_view"] > 0].astype(np.int64)] = True
    last = last_request_steps(records)[timed_out]
    asked = last[~np.isnan(last)]
    median = float(np.median(asked)) if asked.size else float("nan")
    return float(seen[timed_out].mean()), median, float(np.mean(np.isnan(last)))


def _timeout_pacing(records: Behaviour) -> tuple[float, float, float, float]:
    """Of the episodes that timed out: the median span of the agent's positions over its last 50
    steps (the larger of the x and y ranges, world units), the median plan age and the median
    distance the goal has moved since the plan's request (units; over those with a plan) on its last
    step, and the mean P(request) over those steps; NaN where nothing timed out. An agent that moves
    on most of those steps yet spans a few units paces; with an old plan and a small P(request), at
    the end of a used-up plan that a deterministic policy never asks to replace."""
    s, ep = records.steps, records.episodes
    rows = last_steps(records)
    timed_out = ep["outcome"] == "timeout"
    if not (rows.any() and timed_out.any()):
        return float("nan"), float("nan"), float("nan"), float("nan")
    episode = s["episode"][rows].astype(np.int64)
    spans = []
    for axis in ("agent_x", "agent_y"):
        hi = np.full(len(ep["episode"]), -np.inf)
        lo = np.full(len(ep["episode"]), np.inf)
        np.maximum.at(hi, episode, s[axis][rows].astype(float))
        np.minimum.at(lo, episode, s[axis][rows].astype(float))
        spans.append(hi - lo)
    span = np.maximum(*spans)[timed_out]
    end = _last_rows(records)
    age = s["plan_age"][end][timed_out].astype(float)
    moved = s["goal_moved"][end][timed_out].astype(float)
    moved = float(np.nanmedian(moved)) if not np.all(np.isnan(moved)) else float("nan")
    return float(np.median(span)), float(np.median(age)), moved, float(np.mean(s["p_request"][rows]))


def summarise_behaviour(records: Behaviour) -> dict[str, Any]:
    """The summary of one run's records: means per episode, shares over requests, outcome rates.

    Means "at request" (plan age, goal moved, plan blocked) are over the requests made with a
    plan; ``requests_before_first_plan`` counts the others. NaN where nothing counts.
    """
    s, ep = records.steps, records.episodes
    req = s["request"].astype(bool)
    n_req = int(req.sum())
    with_plan = req & s["has_plan"].astype(bool)
    nanmean = lambda v: float(np.nanmean(v)) if np.size(v) and not np.all(np.isnan(v)) else float("nan")  # noqa: E731
    intervals = request_intervals(records)
    first = first_request_steps(records)
    still = stay = np.zeros(0, bool)
    timeouts = last_steps(records)
    if timeouts.any():
        # standing still: the step's control left the agent where it was (Stay, or a move blocked
        # by a wall); the position at t+1 is the next row's, except at an episode's last step
        pos = np.stack([s["agent_x"], s["agent_y"]], -1)
        same_episode = s["episode"][1:] == s["episode"][:-1]
        unmoved = np.r_[np.all(pos[1:] == pos[:-1], -1) & same_episode, False]
        last = np.r_[~same_episode, True]
        keep = timeouts & ~last
        still = unmoved[keep]
        stay = s["control"][keep] == STAY
    goal_seen, last_request, no_request = _timeout_search(records)
    span, age, goal_moved, p_request = _timeout_pacing(records)
    out = {
        **{k: records.meta.get(k)
           for k in ("label", "run", "env", "method", "preset", "delay", "deterministic", "episodes")},
        "steps": int(len(req)),
        "requests": float(ep["plans_requested"].mean()),
        "delivered": float(ep["plans_delivered"].mean()),
        "discarded": float(ep["plans_discarded"].mean()),
        "in_flight": float(ep["plans_in_flight"].mean()),
        "share_while_waiting": float((req & (s["wait"] > 0)).sum() / n_req) if n_req else float("nan"),
        "requests_before_first_plan": float((req & ~s["has_plan"].astype(bool)).sum() / max(len(ep["episode"]), 1)),
        "no_request_share": float(np.mean(np.isnan(first))) if first.size else float("nan"),
        "first_request_t": float(np.nanmedian(first)) if not np.all(np.isnan(first)) else float("nan"),
        "plan_age_at_request": nanmean(s["plan_age"][with_plan].astype(float)),
        "goal_moved_at_request": nanmean(s["goal_moved"][with_plan]),
        "blocked_at_request": nanmean(s["plan_blocked"][with_plan]),
        "steps_between_requests": nanmean(intervals.astype(float)),
        "mean_p_request": float(np.mean(s["p_request"])) if len(req) else float("nan"),
        "max_p_request": float(np.max(s["p_request"])) if len(req) else float("nan"),
        "policy_request_rate": float(np.mean(s["policy_request"])) if len(req) else float("nan"),
        "executed_request_rate": float(np.mean(req)) if len(req) else float("nan"),
        "success_rate": float(np.mean(ep["outcome"] == "success")),
        "collision_rate": float(np.mean(ep["outcome"] == "collision")),
        "collision_while_waiting_rate": float(np.mean((ep["outcome"] == "collision") & (_last_wait(records) > 0))),
        "timeout_rate": float(np.mean(ep["outcome"] == "timeout")),
        "mean_length": float(ep["length"].mean()),
        "timeout_still_share": float(still.mean()) if still.size else float("nan"),
        "timeout_stay_share": float(stay.mean()) if stay.size else float("nan"),
        "timeout_goal_seen_share": goal_seen,
        "timeout_last_request_t": last_request,
        "timeout_no_request_share": no_request,
        "timeout_span": span,
        "timeout_plan_age": age,
        "timeout_goal_moved": goal_moved,
        "timeout_p_request": p_request,
        "counters_agree": check_counters(records),
    }
    return out


def markdown_table(summaries: list[dict[str, Any]]) -> str:
    """One row per analysed run."""
    from rtmr.results.report import markdown

    head = ["method", "mode", *[title for _, title, _ in SUMMARY_COLUMNS], "run"]
    rows = []
    for s in summaries:
        mode = "deterministic" if s["deterministic"] else "sampled"
        cells = [str(s["method"]), mode]
        for key, _, fmt in SUMMARY_COLUMNS:
            v = s[key]
            cells.append("–" if v is None or (isinstance(v, float) and np.isnan(v)) else fmt.format(v))
        cells.append(f"`{s['run']}`")
        rows.append(cells)
    return markdown(head, rows)
