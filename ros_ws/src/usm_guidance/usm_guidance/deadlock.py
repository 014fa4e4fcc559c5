"""Deadlock in collision avoidance: detect it, and plan a detour out of it (thesis section 6.2).

The directional task pulls the end-effector straight at the goal and the
clearance tasks stop it at the obstacles. In front of a concave obstacle (a
U open towards the robot) no motion in the null space of the clearance tasks
brings it closer: it "never reaches its goal" (thesis, section 6.2).

Detection (:class:`ProgressMonitor`): a deadlock is ``window`` seconds of
simulated time with clearance tasks active (frozen) at every tick and the
end-effector's distance to its current target shrinking by less than
``min_progress``.

Escape (:func:`plan_detour`): a probabilistic roadmap (PRM; L. Kavraki, P.
Svestka, J.-C. Latombe and M. Overmars, "Probabilistic roadmaps for path
planning in high-dimensional configuration spaces", IEEE T-RA 12(4), 1996)
for the end-effector over the free space, with the body's swept volume
approximated by a clearance radius: nodes are ``samples`` points (from a
seeded generator, so a run is reproducible) in the box around the start and
the goal, widened by ``margin``, whose distance to every obstacle is at
least ``clearance``; edges join each node to its ``neighbours`` nearest
nodes when the capsule of radius ``clearance`` around the segment is free
(for edges from the start, where the robot is stuck near an obstacle, and
to the goal: 0.9 of that end's own clearance, if smaller)
(:meth:`ObstacleSet.capsules_closest`, the closed-form distances). Dijkstra's
shortest path (scipy.sparse.csgraph) from the end-effector to the goal,
shortened greedily (each node jumps to the farthest later node in free
sight), gives the detour; its intermediate nodes become sub-goals of the
directional task.
Why a roadmap and not boundary following: it is complete in the resolution
of its samples for any arrangement of obstacles (a U, a maze of beams),
needs no choice of side, and its path is short; the clearance tasks still
guard the whole body while the end-effector follows it.

Pure numpy/scipy, no rclpy.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra
from scipy.spatial import cKDTree

from .obstacle_distance import ObstacleSet


@dataclass(frozen=True)
class DeadlockParams:
    window: float = 15.0            # s, how long without progress while constrained
    min_progress: float = 0.3       # m, progress towards the target that counts
    clearance: float = 0.6          # m, free radius around roadmap nodes and edges
    margin: float = 4.0             # m, the sampling box beyond the start and the goal
    samples: int = 400              # roadmap nodes
    neighbours: int = 10            # edges tried per node
    waypoint_tolerance: float = 0.4  # m, a sub-goal is reached this close
    seed: int = 0


class ProgressMonitor:
    """Deadlock detector: no progress over a window of simulated time while constrained."""

    def __init__(self, params: DeadlockParams) -> None:
        self.params = params
        self.history: deque[tuple[float, float]] = deque()

    def reset(self) -> None:
        self.history.clear()

    def update(self, t: float, distance: float, constrained: bool) -> bool:
        """Feed one tick (time s, distance to the current target m, clearance tasks
        active); True when a deadlock is detected (the monitor then starts over)."""
        if not constrained:
            self.history.clear()
            return False
        self.history.append((t, distance))
        while self.history and self.history[0][0] < t - self.params.window:
            self.history.popleft()
        t0, d0 = self.history[0]
        if t - t0 >= self.params.window - 1e-9 and d0 - distance < self.params.min_progress:
            self.history.clear()
            return True
        return False


def _free_segments(obstacles: ObstacleSet, a: np.ndarray, b: np.ndarray, radius: float) -> np.ndarray:
    if not len(a):
        return np.zeros(0, dtype=bool)
    return np.array([c.distance > 0.0 for c in obstacles.capsules_closest(a, b, radius)])


def plan_detour(obstacles: ObstacleSet, start: np.ndarray, goal: np.ndarray,
                params: DeadlockParams) -> list[np.ndarray] | None:
    """Sub-goals from ``start`` to ``goal`` (world) through the free space, goal last
    (module docstring); None when the roadmap does not connect them."""
    start, goal = np.asarray(start, float), np.asarray(goal, float)
    rng = np.random.default_rng(params.seed)
    lo = np.minimum(start, goal) - params.margin
    hi = np.maximum(start, goal) + params.margin
    points = rng.uniform(lo, hi, size=(params.samples, 3))
    clear = np.array([obstacles.closest(p).distance >= params.clearance for p in points])
    nodes = np.vstack([start, goal, points[clear]])
    k = min(params.neighbours + 1, len(nodes))
    _, near = cKDTree(nodes).query(nodes, k=k)
    i = np.repeat(np.arange(len(nodes)), k - 1)
    j = near[:, 1:].reshape(-1)
    keep = i < j                                   # each undirected edge once
    i, j = i[keep], j[keep]
    free = _free_segments(obstacles, nodes[i], nodes[j], params.clearance)
    # the start (where the robot is stuck) and the goal may sit closer than
    # ``clearance``: their edges need only clear the obstacles by 0.9 of their own clearance
    for end, point in ((0, start), (1, goal)):
        radius = min(params.clearance, 0.9 * obstacles.closest(point).distance)
        ends = ((i == end) | (j == end)) & ~free
        if radius > 0.0 and np.any(ends):
            free[ends] = _free_segments(obstacles, nodes[i[ends]], nodes[j[ends]], radius)
    i, j = i[free], j[free]
    length = np.linalg.norm(nodes[i] - nodes[j], axis=1)
    graph = csr_matrix((length, (i, j)), shape=(len(nodes), len(nodes)))
    dist, predecessors = dijkstra(graph, directed=False, indices=0, return_predecessors=True)
    if not np.isfinite(dist[1]):
        return None
    path, node = [], 1
    while node != 0:
        path.append(nodes[node])
        node = predecessors[node]
    return _shortcut(obstacles, [start, *path[::-1]], params.clearance)[1:]


def _shortcut(obstacles: ObstacleSet, path: list[np.ndarray], clearance: float) -> list[np.ndarray]:
    """Greedy shortcutting: from each kept node, jump to the farthest later node in free
    sight (the same capsule test as the roadmap's edges; the ends keep their edges)."""
    out, k = [path[0]], 0
    while k < len(path) - 1:
        later = np.array(path[k + 2:])
        reach = k + 1
        if len(later):
            free = _free_segments(obstacles, np.repeat(path[k][None], len(later), axis=0), later,
                                  clearance)
            seen = np.flatnonzero(free)
            if len(seen):
                reach = k + 2 + int(seen[-1])
        out.append(path[reach])
        k = reach
    return out
