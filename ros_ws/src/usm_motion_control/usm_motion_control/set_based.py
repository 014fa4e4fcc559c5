"""Set-based (inequality) tasks on top of SRMTP (eq. 3.5): Moe et al. 2016.

A set-based task is a scalar task variable sigma (eq. 3.1) with Jacobian J
(sigma_dot = J zeta, eq. 3.2) that must stay in a set [sigma_min, sigma_max]
(either bound may be infinite): a minimum distance to an obstacle, a joint
limit. Thesis section 6.2 names this as the remedy for the CAP method's
blind spots; the formulation is S. Moe, G. Antonelli, A. R. Teel, K. Y.
Pettersen and J. Schrimpf, "Set-based tasks within the singularity-robust
multiple task-priority inverse kinematics framework: general formulation,
stability analysis, and experimental results", Frontiers in Robotics and AI
3:16, 2016 (thesis ref. [2] is its precursor).

Allowed rate
------------
A task is satisfied by a velocity zeta when its rate keeps it in the set
with the CLIK gain K (the velocity-damper form of the tangent-cone condition
of Moe et al.):

    K (sigma_min - sigma) <= J zeta <= K (sigma_max - sigma).

Inside the set the bound lets the task approach its boundary no faster than
exponentially; on the boundary it may not leave; outside it must return at
rate K times its violation.

Modes
-----
A mode A is the subset of set-based tasks that are *frozen*: each i in A
becomes an equality task on its violated boundary b_i, with the CLIK rate
r_i = K (b_i - sigma_i) (eq. 3.4), and all of A is stacked as one task above
the equality hierarchy; the others are left out. The solution of mode A is

    zeta_A = SRMTP([frozen tasks of A], tasks 1..k)       (eq. 3.5).

A mode is *valid* when every task outside A is satisfied by zeta_A and every
task in A is needed: the solution of A without it would take it out of its
set across the bound it is frozen on (Moe et al. freeze a task only then). Of the valid modes this module
takes one with the fewest frozen tasks and, among those, the one whose zeta
is closest to the plain SRMTP solution zeta_{} (the least intervention). It
searches in two steps:

1. active set: from A = {} (the plain solution), freeze every task the
   current solution violates, on the bound it violates, and solve again,
   until no unfrozen task is violated (at most m + 1 solves). Call U the
   tasks frozen on the way;
2. exact choice: every subset of U, smallest first, with U's bounds; the
   first size with a valid mode gives the answer. A task that one of these
   solutions drives out of its set joins U and the search starts again.
   When U has more than ``MAX_ENUMERATED`` tasks the subsets are not
   enumerated (2^m solves); then the frozen tasks of step 1 are released
   one by one, last frozen first, while the mode stays valid.

``tests/test_set_based.py`` checks the result against a brute-force search
over all modes with the same rule. The result satisfies every task whenever
the frozen tasks are feasible together; when they conflict (a robot pinched
between two obstacles) the damped inverse gives their least-squares
compromise, and :attr:`SetBasedSolution.violations` says by how much each
task's rate is outside its allowed interval (0 when satisfied).

The lower tasks of the hierarchy act in the null space of the frozen ones,
exactly as in eq. 3.5: a frozen task is never disturbed by them.

Pure numpy, no rclpy.
"""
from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .srmtp import EPSILON, LAMBDA_MAX, solve
from .tasks import TaskTerms

MAX_ENUMERATED = 5           # at most 2^5 = 32 modes are enumerated
RATE_TOLERANCE = 1e-9        # rate units: a rate this far outside its interval still counts as inside


@dataclass(frozen=True)
class SetTask:
    """One set-based task at one state: sigma, its Jacobian row, the set and the gain K."""
    jacobian: np.ndarray          # (c,) or (1, c): d sigma / d zeta over the problem's columns
    value: float                  # sigma
    lower: float = -math.inf      # sigma_min
    upper: float = math.inf       # sigma_max
    gain: float = 1.0             # K, 1/s
    name: str = ""

    def allowed_rates(self) -> tuple[float, float]:
        """[K (sigma_min - sigma), K (sigma_max - sigma)]: the rates that keep it in its set."""
        lo = self.gain * (self.lower - self.value) if math.isfinite(self.lower) else -math.inf
        hi = self.gain * (self.upper - self.value) if math.isfinite(self.upper) else math.inf
        return lo, hi


@dataclass(frozen=True)
class SetBasedSolution:
    zeta: np.ndarray                      # (c,) reference velocity
    frozen: tuple[tuple[int, str], ...]   # (index into the set tasks, "lower" | "upper"), in freezing order
    violations: np.ndarray                # (m,) how far each task's rate is outside its interval, >= 0
    solves: int                           # SRMTP solves spent (distinct modes)


def _frozen_terms(rows: np.ndarray, rates: np.ndarray) -> TaskTerms:
    """The frozen tasks as one stacked equality task whose CLIK rate is ``rates``."""
    m = len(rates)
    return TaskTerms(rows, rates.copy(), np.zeros(m), np.eye(m))


def solve_set_based(set_tasks: Sequence[SetTask], terms: Sequence[TaskTerms], n_columns: int,
                    epsilon: float = EPSILON, lambda_max: float = LAMBDA_MAX) -> SetBasedSolution:
    """zeta from set-based tasks above the equality hierarchy ``terms`` (module docstring)."""
    m = len(set_tasks)
    J = np.zeros((m, n_columns))
    bounds = np.zeros((m, 2))
    for i, t in enumerate(set_tasks):
        row = np.asarray(t.jacobian, dtype=float).reshape(-1)
        if row.shape != (n_columns,):
            raise ValueError(f"set task {i} ({t.name}): jacobian has {row.size} columns, "
                             f"expected {n_columns}")
        if not (math.isfinite(t.value) and math.isfinite(t.gain) and t.gain >= 0.0):
            raise ValueError(f"set task {i} ({t.name}): value and gain must be finite, gain >= 0")
        if not t.lower <= t.upper:
            raise ValueError(f"set task {i} ({t.name}): lower {t.lower} > upper {t.upper}")
        J[i] = row
        bounds[i] = t.allowed_rates()
    lo, hi = bounds[:, 0], bounds[:, 1]
    solved: dict[tuple[tuple[int, str], ...], np.ndarray] = {}

    def solve_mode(frozen: dict[int, str]) -> np.ndarray:
        key = tuple(sorted(frozen.items()))
        if key not in solved:
            if not frozen:
                solved[key] = solve(terms, n_columns, epsilon, lambda_max)
            else:
                idx = np.fromiter(frozen, dtype=int)
                rates = np.where([frozen[i] == "lower" for i in idx], lo[idx], hi[idx])
                solved[key] = solve([_frozen_terms(J[idx], rates), *terms], n_columns,
                                    epsilon, lambda_max)
        return solved[key]

    def outside(zeta: np.ndarray) -> np.ndarray:
        rate = J @ zeta
        return np.maximum(lo - rate, 0.0) + np.maximum(rate - hi, 0.0)

    def violated(zeta: np.ndarray, frozen: dict[int, str]) -> dict[int, str]:
        rate = J @ zeta
        return {i: ("lower" if rate[i] < lo[i] else "upper") for i in range(m)
                if i not in frozen and not lo[i] - RATE_TOLERANCE <= rate[i] <= hi[i] + RATE_TOLERANCE}

    plain = solve_mode({})
    frozen, zeta = {}, plain
    for _ in range(m):                                   # 1. active set
        new = violated(zeta, frozen)
        if not new:
            break
        frozen |= new
        zeta = solve_mode(frozen)
    if frozen and len(frozen) <= MAX_ENUMERATED:          # 2. the least intervention
        found = _least_intervention(frozen, solve_mode, violated, plain)
        if found is not None:
            frozen, zeta = found
    if len(frozen) > MAX_ENUMERATED:
        for i in reversed(list(frozen)):
            trial = _without(frozen, i)
            z = solve_mode(trial)
            if not violated(z, trial):
                frozen, zeta = trial, z
    return SetBasedSolution(zeta, tuple(frozen.items()), outside(zeta), len(solved))


def _least_intervention(candidates: dict[int, str], solve_mode, violated, plain: np.ndarray
                        ) -> tuple[dict[int, str], np.ndarray] | None:
    """The valid mode over subsets of ``candidates`` (each on every bound it was found to
    violate) with the fewest frozen tasks, closest to ``plain``. A task that some subset's
    solution drives out of its set joins the candidates (up to MAX_ENUMERATED of them) and
    the search starts again."""
    sides = {i: {side} for i, side in candidates.items()}
    while True:
        valid: dict[tuple[tuple[int, str], ...], np.ndarray] = {}
        joined: dict[int, set[str]] = {}
        for size in range(1, len(sides) + 1):
            for subset in itertools.combinations(sides, size):
                for choice in itertools.product(*(sorted(sides[i]) for i in subset)):
                    mode = dict(zip(subset, choice))
                    # needed first: it reuses the smaller modes' solutions, and a mode
                    # with a task that is not needed is not solved at all
                    if not all(violated(solve_mode(_without(mode, i)), _without(mode, i)).get(i)
                               == side for i, side in mode.items()):
                        continue
                    z = solve_mode(mode)
                    out = violated(z, mode)
                    if not out:
                        valid[tuple(mode.items())] = z
                    for i, side in out.items():
                        if side not in sides.get(i, set()):
                            joined.setdefault(i, set()).add(side)
            if valid:
                break
        if not joined or len(sides.keys() | joined.keys()) > MAX_ENUMERATED:
            break
        for i, new in joined.items():
            sides.setdefault(i, set()).update(new)
    if not valid:
        return None
    best = min(valid, key=lambda k: float(np.linalg.norm(valid[k] - plain)))
    return dict(best), valid[best]


def _without(mode: dict[int, str], i: int) -> dict[int, str]:
    return {k: side for k, side in mode.items() if k != i}
