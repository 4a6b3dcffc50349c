"""The planner f of the gridworlds: a breadth-first search over the agent's configuration space.

Nodes are agent centres on a ``resolution``-unit lattice (node ``(i, j)`` at ``resolution * (i, j)``
units), one node per agent move at the default resolution of 2. A node is free when the agent's
square there overlaps no wall (a table built at construction) and no obstacle where it was in the
state planned for, grown by ``plan_margin`` units. The goal's node is always free, so a path may
end touching an obstacle that sits on the goal. Waypoints are agent centres in world units.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from rtmr.core.planner import Plan, grid_shortest_path
from rtmr.envs.gridworld.geometry import AGENT_HALF


class Lattice:
    """The planner's lattice for one layout, built in numpy at construction; its methods are pure."""

    def __init__(self, agent_free: np.ndarray, height: int, width: int, resolution: int, capacity: int,
                 obstacle_kind: str, obstacle_size: float):
        """
        Args:
            agent_free: [H + 1, W + 1] bool, agent centres clear of walls and inside the world.
            height, width: world size, units.
            resolution: lattice spacing, units (static).
            capacity: most waypoints a plan holds (static).
            obstacle_kind: ``"box"`` (squares of half side ``obstacle_size``) or ``"disk"``
                (radius ``obstacle_size``).
            obstacle_size: see ``obstacle_kind``, units.
        """
        r = resolution
        self.resolution = resolution
        self.capacity = capacity
        self.obstacle_kind = obstacle_kind
        self.obstacle_size = obstacle_size
        self.free_np = agent_free[:height:r, :width:r].copy()  # [Hn, Wn] nodes at r * (i, j)
        self.free = jnp.asarray(self.free_np)
        self.node_x = jnp.arange(self.free_np.shape[1], dtype=jnp.int32) * r  # [Wn] node centres
        self.node_y = jnp.arange(self.free_np.shape[0], dtype=jnp.int32) * r  # [Hn]

    def blocked_nodes(self, obstacles: jax.Array, margin: jax.Array) -> jax.Array:
        """[Hn, Wn] bool nodes where the agent would overlap an obstacle ([K, 2] int32 centres)
        grown by ``margin``."""
        dx = jnp.abs(self.node_x[None, :] - obstacles[:, 0:1]).astype(jnp.float32)  # [K, Wn]
        dy = jnp.abs(self.node_y[None, :] - obstacles[:, 1:2]).astype(jnp.float32)  # [K, Hn]
        margin = jnp.asarray(margin, jnp.float32)
        if self.obstacle_kind == "box":
            reach = AGENT_HALF + self.obstacle_size + margin
            near_x = (dx < reach).astype(jnp.float32)
            near_y = (dy < reach).astype(jnp.float32)
            return jnp.einsum("kr,kc->rc", near_y, near_x) > 0.5
        gx = jnp.maximum(dx - AGENT_HALF, 0.0) ** 2
        gy = jnp.maximum(dy - AGENT_HALF, 0.0) ** 2
        inside = gy[:, :, None] + gx[:, None, :] < (self.obstacle_size + margin) ** 2
        return jnp.any(inside, axis=0)

    def nearest_node(self, position: jax.Array) -> jax.Array:
        """The node nearest ``position`` whose agent square is clear of walls, [2] int32.

        Among the up to four nodes around ``position`` (all within ``resolution - 1`` units on
        each axis, so the agent there overlaps a 4 × 4 square at ``position``) it prefers a
        wall-free one; the goal's square is wall-free, so at resolution 2 one always is.
        """
        r = self.resolution
        lo = position // r
        hi = (position + r - 1) // r
        corners = jnp.stack([lo, jnp.stack([hi[0], lo[1]]), jnp.stack([lo[0], hi[1]]), hi])  # [4, 2]
        hn, wn = self.free_np.shape
        corners = jnp.clip(corners, 0, jnp.array([wn - 1, hn - 1]))
        clear = self.free[corners[:, 1], corners[:, 0]]
        d2 = jnp.sum((corners * r - position) ** 2, axis=-1)
        return corners[jnp.argmin(jnp.where(clear, d2, d2 + 4 * r * r))]

    def grid(self, agent: jax.Array, goal: jax.Array, obstacles: jax.Array, margin: jax.Array
             ) -> tuple[jax.Array, jax.Array, jax.Array]:
        """The search problem: free [Hn, Wn] bool nodes, start [2] int32 node (nearest ``agent``)
        and goal [2] int32 node (nearest ``goal``, forced free)."""
        start = self.nearest_node(agent)
        goal = self.nearest_node(goal)
        free = self.free & ~self.blocked_nodes(obstacles, margin)
        return free.at[goal[1], goal[0]].set(True), start, goal

    def plan(self, agent: jax.Array, goal: jax.Array, obstacles: jax.Array, margin: jax.Array) -> Plan:
        """The shortest agent path from ``agent`` to ``goal`` avoiding walls and ``obstacles``."""
        free, start, goal = self.grid(agent, goal, obstacles, margin)
        path = grid_shortest_path(free, start, goal, self.capacity)
        waypoints = (path.cells * self.resolution).astype(jnp.float32)
        return Plan(waypoints=waypoints, count=path.count, partial=~path.reached)
