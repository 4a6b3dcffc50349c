"""The warehouse floor, built in numpy at construction: shelves, robot lanes, stations, routes.

Default floor (160 × 160 units): a one-cell boundary wall and 5 × 3 shelf blocks of 12 × 28
units, separated by 16-unit vertical aisles and 18-unit cross aisles. ``aisle_width`` A (even, 8
to 16) narrows the aisles to A and A + 2 units and widens the blocks to the largest even measures
that fit; the remainder (under 10 units) thickens the boundary wall, so A = 16 is the default. The robots drive on lanes
along the centre line of every aisle (a grid of 6 vertical and 4 horizontal lanes, joined at the
crossings); their *stations* (task locations) are the 24 lane crossings and the middle of every
lane segment between two crossings (62 in all). A lane leaves 6 or 7 units of floor on either
side of a robot, so the agent can pass a robot with a margin of 2 units.

For a custom layout (a test map) the robots may drive anywhere their square fits, and the
stations default to the free robot centres on an 8-unit lattice. ``open_floor`` is the default
floor's shelves with robots of that kind: they drive between stations all over the floor (every
free robot centre on the 8-unit lattice), not along the aisles' centre lines, so no part of the
floor is out of their way (``Warehouse(robot_routes="floor")``).

Routes: for every station, a breadth-first search over the lane graph gives each lane position
the set of moves that lead along a shortest route to that station (``route_moves``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse
import scipy.sparse.csgraph

from rtmr.core.validation import require
from rtmr.envs.gridworld import geometry
from rtmr.envs.gridworld.geometry import CELL

ROBOT_HALF = 2  # robots are agent-sized, 4 × 4 units (Table 4)

# Default floor, in world units.
_WORLD = 160
_BORDER = 2
_COLUMNS, _ROWS = 5, 3
#: The default vertical aisles' width (cross aisles are 2 units wider); the narrowest in which a
#: robot and the agent pass side by side.
AISLE_WIDTH, MIN_AISLE_WIDTH = 16, 8


@dataclass(frozen=True)
class Floor:
    """A warehouse floor: where the walls are and where the robots may drive."""

    walls: np.ndarray  # [H_cells, W_cells] bool shelves and boundary
    roads: np.ndarray  # [H + 1, W + 1] bool robot centres allowed (lanes), indexed [y, x]
    stations: np.ndarray  # [D, 2] int32 (x, y) robot destinations on the roads


def shelf_measures(aisle_width: int = AISLE_WIDTH) -> dict[str, int]:
    """The default floor's measures (world units) for vertical aisles of ``aisle_width``: aisles
    ``aisle_v``, ``aisle_h``, shelf blocks ``shelf_w`` × ``shelf_h``, and the boundary wall on each
    side (``left``, ``right``, ``top``, ``bottom``; the remainder of the largest even blocks that
    fit goes to the right and bottom first)."""
    require(isinstance(aisle_width, int) and aisle_width % CELL == 0 and MIN_AISLE_WIDTH <= aisle_width <= AISLE_WIDTH,
            "aisle_width", aisle_width, f"an even number of units from {MIN_AISLE_WIDTH} (a robot and the agent "
            f"pass side by side) to {AISLE_WIDTH} (the default floor)")
    inner = _WORLD - 2 * _BORDER
    out = {"aisle_v": aisle_width, "aisle_h": aisle_width + 2}
    for side, aisle, n, (a, b) in (("shelf_w", out["aisle_v"], _COLUMNS, ("left", "right")),
                                   ("shelf_h", out["aisle_h"], _ROWS, ("top", "bottom"))):
        shelf = (inner - (n + 1) * aisle) // n // CELL * CELL
        rest = inner - (n + 1) * aisle - n * shelf  # even, < n * CELL
        out[side] = shelf
        out[a] = _BORDER + rest // CELL // 2 * CELL
        out[b] = _WORLD - out[a] - (n + 1) * aisle - n * shelf
    return out


def default_floor(aisle_width: int = AISLE_WIDTH) -> Floor:
    """The paper-sized warehouse described in the module docstring."""
    m = shelf_measures(aisle_width)
    cells = _WORLD // CELL
    walls = np.zeros((cells, cells), bool)
    walls[: m["top"] // CELL, :] = walls[cells - m["bottom"] // CELL :, :] = True
    walls[:, : m["left"] // CELL] = walls[:, cells - m["right"] // CELL :] = True
    rows = np.zeros((cells, 1), bool)  # the y cells covered by the shelf rows
    y = m["top"] + m["aisle_h"]
    for _ in range(_ROWS):
        rows[y // CELL : (y + m["shelf_h"]) // CELL] = True
        y += m["shelf_h"] + m["aisle_h"]
    lane_x, lane_y = [], []
    x = m["left"]
    for c in range(_COLUMNS + 1):
        lane_x.append(x + m["aisle_v"] // 2)
        x += m["aisle_v"]
        if c < _COLUMNS:
            walls[:, x // CELL : (x + m["shelf_w"]) // CELL] |= rows
            x += m["shelf_w"]
    y = m["top"]
    for r in range(_ROWS + 1):
        lane_y.append(y + m["aisle_h"] // 2)
        y += m["aisle_h"] + (m["shelf_h"] if r < _ROWS else 0)
    assert x == _WORLD - m["right"] and y == _WORLD - m["bottom"], "the floor's measures must add up to the world"

    roads = np.zeros((_WORLD + 1, _WORLD + 1), bool)
    for lx in lane_x:
        roads[lane_y[0] : lane_y[-1] + 1, lx] = True
    for ly in lane_y:
        roads[ly, lane_x[0] : lane_x[-1] + 1] = True
    stations = [(lx, ly) for ly in lane_y for lx in lane_x]
    stations += [(lx, (a + b) // 2) for lx in lane_x for a, b in zip(lane_y, lane_y[1:])]
    stations += [((a + b) // 2, ly) for ly in lane_y for a, b in zip(lane_x, lane_x[1:])]
    return Floor(walls=walls, roads=roads, stations=np.array(stations, np.int32))


def open_floor(aisle_width: int = AISLE_WIDTH) -> Floor:
    """The default floor's shelves and boundary, with roads wherever a robot fits (the whole floor)."""
    return custom_floor(default_floor(aisle_width).walls, None)


def custom_floor(walls: np.ndarray, stations: tuple[tuple[int, int], ...] | None) -> Floor:
    """A floor for a hand-made map: robots drive wherever they fit."""
    roads = geometry.footprint_free(geometry.unit_walls(walls), geometry.box_footprint(ROBOT_HALF))
    if stations is None:
        points = geometry.positions(roads, step=4 * CELL)
    else:
        points = np.asarray(stations, np.int32).reshape(-1, 2)
    return Floor(walls=walls, roads=roads, stations=points)


def out_of_the_way(floor: Floor) -> np.ndarray:
    """[H + 1, W + 1] bool: the agent centres (clear of walls) that no robot can ever touch, being
    more than ``AGENT_HALF + ROBOT_HALF - 1`` units (Chebyshev) from every road; an agent waiting
    there for a plan is safe from the robots. About 45 % of the default floor, none of the open floor."""
    import scipy.ndimage

    reach = geometry.AGENT_HALF + ROBOT_HALF - 1  # overlap is strict: centres 4 apart only touch
    touched = scipy.ndimage.maximum_filter(floor.roads, size=2 * reach + 1, mode="constant", cval=False)
    agent = geometry.footprint_free(geometry.unit_walls(floor.walls), geometry.box_footprint(geometry.AGENT_HALF))
    return agent & ~touched


def check_floor(floor: Floor, num_robots: int) -> None:
    """Refuse a floor the robots cannot use."""
    if num_robots == 0:
        return
    h, w = floor.roads.shape
    require(len(floor.stations) >= 2, "stations", floor.stations.tolist(), "at least 2 robot stations")
    for x, y in floor.stations.tolist():
        ok = 0 <= x < w and 0 <= y < h and bool(floor.roads[y, x])
        require(ok, "stations", (x, y), "robot centres on the roads (where a 4 × 4 robot fits)")


def road_graph(roads: np.ndarray) -> tuple[np.ndarray, np.ndarray, scipy.sparse.csr_matrix]:
    """The 4-connected graph of road positions.

    Returns:
        index [H + 1, W + 1] int32 (node number, -1 off the roads), nodes [R, 2] int32 (x, y),
        and the [R, R] adjacency matrix.
    """
    ys, xs = np.nonzero(roads)
    nodes = np.stack([xs, ys], axis=-1).astype(np.int32)
    index = -np.ones(roads.shape, np.int32)
    index[ys, xs] = np.arange(len(nodes), dtype=np.int32)
    rows, cols = [], []
    for dx, dy in ((1, 0), (0, 1)):
        nx, ny = xs + dx, ys + dy
        inside = (nx < roads.shape[1]) & (ny < roads.shape[0])
        nbr = np.full(len(nodes), -1, np.int32)
        nbr[inside] = index[ny[inside], nx[inside]]
        ok = nbr >= 0
        rows += [np.arange(len(nodes))[ok], nbr[ok]]
        cols += [nbr[ok], np.arange(len(nodes))[ok]]
    r, c = np.concatenate(rows), np.concatenate(cols)
    graph = scipy.sparse.csr_matrix((np.ones(len(r), np.int8), (r, c)), shape=(len(nodes), len(nodes)))
    return index, nodes, graph


def route_moves(roads: np.ndarray, stations: np.ndarray, moves: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For every station and road position, the moves that start a shortest route there.

    Args:
        roads: [H + 1, W + 1] bool.
        stations: [D, 2] int32 (x, y) on the roads.
        moves: [4, 2] (dx, dy) of the moves, bit i of the result is move i.

    Returns:
        index [H + 1, W + 1] int32 road node of each position (-1 off the roads) and
        bits [D, R] uint8: bit i set when move i from node r is one step closer to station d.
        0 at the station itself and where it cannot be reached.
    """
    index, nodes, graph = road_graph(roads)
    targets = index[stations[:, 1], stations[:, 0]]
    dist = scipy.sparse.csgraph.shortest_path(graph, directed=False, unweighted=True, indices=targets)  # [D, R]
    bits = np.zeros(dist.shape, np.uint8)
    h, w = roads.shape
    for i, (dx, dy) in enumerate(moves[:4]):
        nx, ny = nodes[:, 0] + dx, nodes[:, 1] + dy
        inside = (nx >= 0) & (nx < w) & (ny >= 0) & (ny < h)
        nbr = np.full(len(nodes), -1, np.int64)
        nbr[inside] = index[ny[inside], nx[inside]]
        ok = nbr >= 0
        closer = np.zeros(dist.shape, bool)
        closer[:, ok] = dist[:, nbr[ok]] == dist[:, ok] - 1
        bits |= (closer & np.isfinite(dist)).astype(np.uint8) << i
    return index, bits
