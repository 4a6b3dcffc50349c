"""The planner f: plans, and a grid shortest-path search in JAX.

A plan p is a fixed-capacity array of waypoints plus a valid count; ``count == 0`` is the empty
plan p = ∅ that every episode starts with. A plan that could not reach the goal (the goal was
walled in at request time) ends at the reachable cell nearest the goal and says so in ``partial``.
``plan_ahead`` cuts a plan to its part ahead of the agent, for plan channels (``PLAN_VIEWS``).

``grid_shortest_path`` is a breadth-first search over a 4-connected occupancy grid, written as a
wavefront (one whole-grid dilation per BFS layer) so that it is jit- and vmap-safe and vectorises
well. It stops as soon as the goal is reached. The path is traced back from the target along
strictly decreasing BFS distance, so it is a shortest path. Paths longer than the capacity are
downsampled evenly, keeping both ends (``docs/realtime.md``).

Grid conventions: ``free[y, x]``, cells addressed as (x, y) pairs, y grows downwards.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from rtmr.core.batching import map_where_chunks
from rtmr.core.validation import is_int, require

# Neighbour offsets (dx, dy), in the order the back-trace prefers them.
_NEIGHBOURS = ((1, 0), (-1, 0), (0, 1), (0, -1))


@struct.dataclass
class Plan:
    """A plan p_t: waypoints from the agent towards the goal."""

    waypoints: jax.Array  # [K, 2] float32, (x, y) world units; rows >= count are padding
    count: jax.Array  # [] int32, number of valid waypoints; 0 is the empty plan p = ∅
    partial: jax.Array  # [] bool, the goal was unreachable and the path stops short of it

    @property
    def capacity(self) -> int:
        return self.waypoints.shape[-2]

    @property
    def is_empty(self) -> jax.Array:
        return self.count == 0


def empty_plan(capacity: int) -> Plan:
    """The empty plan p = ∅ with room for ``capacity`` waypoints."""
    check_capacity(capacity)
    return Plan(
        waypoints=jnp.zeros((capacity, 2), jnp.float32),
        count=jnp.zeros((), jnp.int32),
        partial=jnp.zeros((), bool),
    )


def check_capacity(capacity: int) -> None:
    require(
        is_int(capacity) and capacity >= 2,
        "plan_capacity",
        capacity,
        "an integer >= 2 (a plan holds at least its start and its end)",
    )


#: How an environment's plan channel may draw a plan (its ``plan_view``): ``"line"``, the whole
#: path; ``"ahead"``, the part from the waypoint nearest the agent on (``plan_ahead``).
PLAN_VIEWS = ("line", "ahead")


def plan_ahead(plan: Plan, agent: jax.Array) -> Plan:
    """``plan`` from its waypoint nearest ``agent`` on (ties: the later one), the waypoints behind
    dropped; an empty plan stays empty."""
    valid = jnp.arange(plan.waypoints.shape[0]) < plan.count
    d2 = jnp.sum((plan.waypoints - agent.astype(jnp.float32)) ** 2, axis=-1)
    # The last minimum: on a path that comes back near itself, the later point leads on.
    key = jnp.where(valid, d2, jnp.inf)
    start = plan.waypoints.shape[0] - 1 - jnp.argmin(key[::-1])
    start = jnp.where(plan.count > 0, start, 0)
    return plan.replace(waypoints=jnp.roll(plan.waypoints, -start, axis=0), count=plan.count - start)


@struct.dataclass
class GridPath:
    """The result of ``grid_shortest_path``."""

    cells: jax.Array  # [K, 2] int32 (x, y) cells from start to target; rows >= count are padding
    count: jax.Array  # [] int32 valid rows
    length: jax.Array  # [] int32 moves from start to target (before any downsampling)
    reached: jax.Array  # [] bool, the target is the goal itself


def _dilate(mask: jax.Array) -> jax.Array:
    """4-neighbour dilation of a [H, W] bool mask (cells do not wrap around the edges)."""
    padded = jnp.pad(mask, 1)
    return (
        padded[1:-1, :-2] | padded[1:-1, 2:] | padded[:-2, 1:-1] | padded[2:, 1:-1] | mask
    )


def bfs_distances(free: jax.Array, start: jax.Array, goal: jax.Array | None = None) -> jax.Array:
    """BFS distances (in moves) from ``start`` over free cells.

    Args:
        free: [H, W] bool, passable cells. The start cell counts as free whatever it says.
        start: [2] int32 (x, y).
        goal: [2] int32 (x, y) or None; the search stops once this cell has a distance.

    Returns:
        [H, W] int32 distances; unreachable cells (and, with a goal, cells beyond the goal's
        layer) hold ``H * W``.
    """
    h, w = free.shape
    unreached = h * w
    start_mask = jnp.zeros((h, w), bool).at[start[1], start[0]].set(True)
    free = free | start_mask
    dist = jnp.where(start_mask, 0, unreached).astype(jnp.int32)

    def going_on(new: jax.Array) -> jax.Array:
        """Whether another layer is needed after the layer ``new``: it is not empty and has not
        reached the goal."""
        going = jnp.any(new)
        if goal is not None:
            going &= ~new[goal[1], goal[0]]
        return going

    def layer(carry):
        dist, frontier, depth, _ = carry
        new = _dilate(frontier) & free & (dist == unreached)
        return jnp.where(new, depth + 1, dist), new, depth + 1, going_on(new)

    # The loop's condition reads a flag that the body computed with the layer (one pass over the
    # grid per layer, instead of a second one in the condition: about 1.2x faster per plan on
    # XLA:CPU, docs/performance.md).
    carry = (dist, start_mask, jnp.int32(0), going_on(start_mask))
    dist, _, _, _ = jax.lax.while_loop(lambda c: c[3], layer, carry)
    return dist


def grid_shortest_path(free: jax.Array, start: jax.Array, goal: jax.Array, capacity: int) -> GridPath:
    """Shortest 4-connected path from ``start`` to ``goal`` on an occupancy grid.

    If the goal cannot be reached, the path leads to the reachable cell nearest the goal
    (Euclidean distance; ties broken by the shorter path) and ``reached`` is False.

    Args:
        free: [H, W] bool, passable cells (walls and inflated obstacles are False).
        start: [2] int32 (x, y), the agent's cell; treated as free.
        goal: [2] int32 (x, y), clipped into the grid.
        capacity: K, the most waypoints returned (static, >= 2).

    Returns:
        GridPath with [K, 2] cells.
    """
    check_capacity(capacity)
    h, w = free.shape
    unreached = h * w
    start = jnp.clip(start.astype(jnp.int32), 0, jnp.array([w - 1, h - 1]))
    goal = jnp.clip(goal.astype(jnp.int32), 0, jnp.array([w - 1, h - 1]))
    dist = bfs_distances(free, start, goal)
    reached = dist[goal[1], goal[0]] < unreached

    ys, xs = jnp.mgrid[0:h, 0:w]
    d2 = (xs - goal[0]) ** 2 + (ys - goal[1]) ** 2
    # Nearest reachable cell to the goal, ties broken by path length. int32 is enough for the
    # grids used here: d2 < (H^2 + W^2) and the weight is H*W + 1.
    score = jnp.where(dist < unreached, d2 * (unreached + 1) + dist, jnp.iinfo(jnp.int32).max)
    flat = jnp.argmin(score)
    target = jnp.where(reached, goal, jnp.stack([flat % w, flat // w]).astype(jnp.int32))
    length = dist[target[1], target[0]]

    # Keep path index i if i % stride == 0, and always the last one (see the count argument in
    # the module docstring of docs/realtime.md: stride = ceil(L / (K - 1)) keeps <= K points).
    stride = jnp.maximum(1, (length + capacity - 2) // (capacity - 1))
    count = length // stride + 1 + (length % stride != 0)

    def slot(i):
        return jnp.where(i % stride == 0, i // stride, jnp.where(i == length, count - 1, capacity))

    padded = jnp.pad(dist, 1, constant_values=unreached)
    offsets = jnp.array(_NEIGHBOURS, jnp.int32)

    def back(carry):
        cells, cur, i = carry
        cells = cells.at[slot(i)].set(cur, mode="drop")
        nbrs = cur[None, :] + offsets  # [4, 2]
        nd = padded[nbrs[:, 1] + 1, nbrs[:, 0] + 1]
        nxt = nbrs[jnp.argmax(nd == i - 1)]
        return cells, nxt, i - 1

    cells0 = jnp.zeros((capacity, 2), jnp.int32)
    cells, cur, _ = jax.lax.while_loop(lambda c: c[2] > 0, back, (cells0, target, length))
    cells = cells.at[0].set(cur)  # index 0 is the start
    return GridPath(cells=cells, count=count.astype(jnp.int32), length=length, reached=reached)


# ------------------------------------------------------------------------------------ planners


class Planner:
    """A planner f apart from the environment: the environment state (and params) at request
    time -> a ``Plan`` of ``env.empty_plan()``'s capacity.

    ``plan(env, state, params)`` is pure JAX for one environment. A planner that computes outside
    JAX (``HostPlanner``) also gives ``plan_batch``, which the real-time wrapper calls once per
    batched step for every delivery of that step. ``check(env)`` refuses an environment the
    planner cannot serve (a one-line ``ConfigError``). ``name`` is how results name it.
    """

    name: str = "planner"
    plan_batch = None  # (env, states [B], params, deliver [B] bool, current plans [B]) -> plans [B]

    def check(self, env: Any) -> None:
        """Refuse ``env`` if this planner cannot serve it (default: any environment)."""

    def plan(self, env: Any, state: Any, params: Any) -> Plan:
        raise NotImplementedError

    # Optional: ``work(env, state, params) -> [] int`` (nodes expanded, iterations): what the plan
    # for ``state`` costs, machine-free, for ``rtmr latency --by work``.


class OwnPlanner(Planner):
    """The environment's own planner, ``env.plan(state, params)``: the default."""

    name = "own"

    def plan(self, env: Any, state: Any, params: Any) -> Plan:
        return env.plan(state, params)


class HostPlanner(Planner):
    """Any Python function as a planner: ``search`` runs on the host, numpy in and out.

    A plan is made in three steps: ``prepare(env, state, params)`` (JAX, on the device: the
    search problem as arrays; default: the state itself), ``search(problem, capacity)`` (Python on
    the host: numpy arrays in, ``(waypoints [K, 2], count, partial)`` out, K = ``capacity``, the
    environment's plan capacity) and ``finish(env, plan, state, params)`` (JAX; default: the plan as it is). In a
    batched step one callback serves every delivery of the step, the searches spread over a pool
    of ``workers`` threads; an exception in ``search`` reaches the caller with its own traceback.
    A host planner must be a pure function of its problem, so a run's metrics are reproducible.

    Only the delivering environments are prepared and sent to the host: their indices are
    compacted into chunks of ``chunk`` by ``rtmr.core.batching.map_where_chunks`` (the loop
    ``map_where`` runs for a JAX planner), one callback a chunk, so a step with a few deliveries
    copies a few problems, not the whole batch's, and a step with none makes no callback.
    """

    def __init__(self, search: Callable[[Any, int], tuple[Any, Any, Any]], prepare: Callable | None = None,
                 finish: Callable | None = None, workers: int = 4, name: str = "host", chunk: int = 8):
        require(is_int(workers) and workers >= 1, "workers", workers, "an integer >= 1")
        require(is_int(chunk) and chunk >= 1, "chunk", chunk, "an integer >= 1")
        self.chunk = int(chunk)
        self.search = search
        self.prepare = prepare if prepare is not None else (lambda env, state, params: state)
        self.finish = finish if finish is not None else (lambda env, plan, state, params: plan)
        self.workers = workers
        self.name = name
        self._pool = None

    def _run(self, problems: Any, deliver: np.ndarray, capacity: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The host side: search every problem where ``deliver`` ([...] bool) is set."""
        deliver = np.asarray(deliver, bool)
        lead = deliver.shape
        flat = deliver.reshape(-1)
        leaves, treedef = jax.tree.flatten(problems)
        leaves = [np.asarray(x).reshape((flat.size, *np.shape(x)[len(lead):])) for x in leaves]
        waypoints = np.zeros((flat.size, capacity, 2), np.float32)
        count = np.zeros((flat.size,), np.int32)
        partial = np.zeros((flat.size,), bool)
        where = np.flatnonzero(flat)

        def one(i: int):
            return self.search(jax.tree.unflatten(treedef, [x[i] for x in leaves]), capacity)

        if len(where) > 1 and self.workers > 1:
            if self._pool is None:
                from concurrent.futures import ThreadPoolExecutor

                self._pool = ThreadPoolExecutor(self.workers, thread_name_prefix=f"rtmr-{self.name}")
            results = list(self._pool.map(one, where))
        else:
            results = [one(i) for i in where]
        for i, (w, c, p) in zip(where, results):
            waypoints[i], count[i], partial[i] = w, c, p
        return (waypoints.reshape((*lead, capacity, 2)), count.reshape(lead), partial.reshape(lead))

    def plan_batch(self, env: Any, states: Any, params: Any, deliver: jax.Array, current: Plan) -> Plan:
        """``current`` with a new plan wherever ``deliver`` ([B] bool) is set, from ``states`` [B]."""
        capacity = env.empty_plan().capacity
        chunk = min(self.chunk, deliver.shape[0])
        shapes = (jax.ShapeDtypeStruct((chunk, capacity, 2), jnp.float32), jax.ShapeDtypeStruct((chunk,), jnp.int32),
                  jax.ShapeDtypeStruct((chunk,), jnp.bool_))

        def search(taken: Any, valid: jax.Array) -> Plan:  # one chunk of delivering states; padding not searched
            problems = jax.vmap(self.prepare, in_axes=(None, 0, None))(env, taken, params)
            w, c, p = jax.pure_callback(lambda pr, d: self._run(pr, d, capacity), shapes, problems, valid,
                                        vmap_method="expand_dims")
            return jax.vmap(lambda plan, s: self.finish(env, plan, s, params))(Plan(waypoints=w, count=c, partial=p), taken)

        # A step that delivers nothing prepares nothing and makes no callback (most steps, once a
        # policy plans a few times an episode); a step with a few deliveries makes one.
        return map_where_chunks(search, deliver, states, current, chunk)

    def plan(self, env: Any, state: Any, params: Any) -> Plan:
        one = jax.tree.map(lambda x: x[None], state)
        plans = self.plan_batch(env, one, params, jnp.ones((1,), bool), jax.tree.map(lambda x: x[None], env.empty_plan()))
        return jax.tree.map(lambda x: x[0], plans)


def grid_shortest_path_host(free: np.ndarray, start: np.ndarray, goal: np.ndarray, capacity: int
                            ) -> tuple[np.ndarray, int, bool]:
    """``grid_shortest_path`` on the host (numpy and scipy's compiled BFS), the same path: the
    same target, the same back-trace order among equally short paths, the same downsampling.

    Returns:
        (cells [K, 2] int32 (x, y), count, reached).
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import shortest_path

    free = np.asarray(free, bool).copy()
    h, w = free.shape
    unreached = h * w
    sx, sy = int(np.clip(start[0], 0, w - 1)), int(np.clip(start[1], 0, h - 1))
    gx, gy = int(np.clip(goal[0], 0, w - 1)), int(np.clip(goal[1], 0, h - 1))
    free[sy, sx] = True
    index = np.arange(h * w).reshape(h, w)
    right = free[:, :-1] & free[:, 1:]
    down = free[:-1, :] & free[1:, :]
    a = np.concatenate([index[:, :-1][right], index[:-1, :][down]])
    b = np.concatenate([index[:, 1:][right], index[1:, :][down]])
    graph = coo_matrix((np.ones(a.size), (a, b)), shape=(h * w, h * w)).tocsr()
    found = shortest_path(graph, directed=False, unweighted=True, indices=sy * w + sx)
    dist = np.where(np.isfinite(found), found, unreached).astype(np.int64).reshape(h, w)
    reached = bool(dist[gy, gx] < unreached)
    if reached:
        tx, ty = gx, gy
    else:
        ys, xs = np.mgrid[0:h, 0:w]
        d2 = (xs - gx) ** 2 + (ys - gy) ** 2
        score = np.where(dist < unreached, d2 * (unreached + 1) + dist, np.iinfo(np.int64).max)
        flat = int(np.argmin(score))
        tx, ty = flat % w, flat // w
    length = int(dist[ty, tx])
    stride = max(1, (length + capacity - 2) // (capacity - 1))
    count = length // stride + 1 + (length % stride != 0)
    cells = np.zeros((capacity, 2), np.int32)
    padded = np.pad(dist, 1, constant_values=unreached)
    cur = (tx, ty)
    for i in range(length, 0, -1):
        slot = i // stride if i % stride == 0 else (count - 1 if i == length else None)
        if slot is not None:
            cells[slot] = cur
        for dx, dy in _NEIGHBOURS:
            nx, ny = cur[0] + dx, cur[1] + dy
            if padded[ny + 1, nx + 1] == i - 1:
                cur = (nx, ny)
                break
    cells[0] = cur
    return cells, int(count), reached
