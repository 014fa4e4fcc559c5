"""Set-based tasks above SRMTP (usm_motion_control.set_based, Moe et al. 2016).

* Each mode by construction (none frozen, one, the other, both) and a
  two-sided task on its upper bound, each checked against a brute-force search
  over every mode with the module's rule (valid, every frozen task needed,
  fewest frozen, closest to the plain solution).
* 400 random problems against the same brute force (hypothesis, derandomized).
* The hierarchy: frozen tasks get exactly their boundary rate, lower tasks act
  in their null space, and the plain SRMTP solution is returned unchanged when
  no set is threatened.
"""
from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import examples
from usm_motion_control.set_based import SetTask, solve_set_based
from usm_motion_control.srmtp import solve
from usm_motion_control.tasks import TaskTerms

TOL = 1e-9


def _terms(J: np.ndarray, rate: np.ndarray) -> TaskTerms:
    J = np.atleast_2d(J)
    return TaskTerms(J, np.asarray(rate, float), np.zeros(len(J)), np.eye(len(J)))


def _mode_solution(sets, terms, c, mode):
    if not mode:
        return solve(terms, c)
    rows = np.array([np.ravel(sets[i].jacobian) for i, _ in mode])
    rates = np.array([sets[i].allowed_rates()[0 if side == "lower" else 1] for i, side in mode])
    return solve([_terms(rows, rates), *terms], c)


def _inside(task: SetTask, rate: float) -> bool:
    lo, hi = task.allowed_rates()
    return lo - TOL <= rate <= hi + TOL


def _side_left(task: SetTask, rate: float) -> str | None:
    lo, hi = task.allowed_rates()
    return "lower" if rate < lo - TOL else "upper" if rate > hi + TOL else None


def brute_force(sets, terms, c):
    """The mode the module's rule picks, by trying every subset and every finite bound."""
    plain = solve(terms, c)
    for size in range(len(sets) + 1):
        found = []
        for subset in itertools.combinations(range(len(sets)), size):
            sides = [[s for s, v in (("lower", sets[i].lower), ("upper", sets[i].upper))
                      if math.isfinite(v)] for i in subset]
            for choice in itertools.product(*sides):
                mode = tuple(zip(subset, choice))
                z = _mode_solution(sets, terms, c, mode)
                frozen = dict(mode)
                if not all(_inside(sets[i], float(np.ravel(sets[i].jacobian) @ z))
                           for i in range(len(sets)) if i not in frozen):
                    continue
                needed = all(_side_left(sets[i], float(np.ravel(sets[i].jacobian) @ _mode_solution(
                    sets, terms, c, tuple(e for e in mode if e[0] != i)))) == side
                    for i, side in frozen.items())
                if needed:
                    found.append((float(np.linalg.norm(z - plain)), mode, z))
        if found:
            _, mode, z = min(found, key=lambda e: e[0])
            return dict(mode), z
    return None, None


def _check_against_brute_force(sets, terms, c):
    solution = solve_set_based(sets, terms, c)
    mode, z = brute_force(sets, terms, c)
    assert mode is not None
    assert dict(solution.frozen) == mode
    np.testing.assert_allclose(solution.zeta, z, atol=1e-12)
    assert np.all(solution.violations <= 1e-9)
    return solution


# A point robot in the plane, zeta = (vx, vy); the goal task drives it at (1, 0).
GOAL = [_terms(np.eye(2), [1.0, 0.0])]


def test_no_task_threatened_gives_the_plain_solution():
    wall = SetTask(np.array([1.0, 0.0]), 2.0, lower=0.0, gain=1.0)     # x-clearance 2 m, K 1
    solution = _check_against_brute_force([wall], GOAL, 2)
    assert solution.frozen == ()
    np.testing.assert_array_equal(solution.zeta, solve(GOAL, 2))


def test_one_task_frozen_on_its_boundary_rate():
    # clearance 0.5 m shrinking at 1 m/s, allowed -0.5 m/s: frozen at exactly -0.5 m/s
    wall = SetTask(np.array([-1.0, 0.0]), 0.5, lower=0.0, gain=1.0)
    other = SetTask(np.array([0.0, 1.0]), 3.0, lower=0.0, gain=1.0)
    solution = _check_against_brute_force([other, wall], GOAL, 2)
    assert solution.frozen == ((1, "lower"),)
    np.testing.assert_allclose(solution.zeta, [0.5, 0.0], atol=1e-12)


def test_both_tasks_frozen_in_a_corner():
    a = SetTask(np.array([-1.0, 0.0]), 0.2, lower=0.0, gain=1.0)
    b = SetTask(np.array([0.0, -1.0]), 0.1, lower=0.0, gain=1.0)
    goal = [_terms(np.eye(2), [1.0, 1.0])]
    solution = _check_against_brute_force([a, b], goal, 2)
    assert sorted(dict(solution.frozen)) == [0, 1]
    assert float(a.jacobian @ solution.zeta) == pytest.approx(-0.2)
    assert float(b.jacobian @ solution.zeta) == pytest.approx(-0.1)


def test_a_task_outside_its_set_is_driven_back():
    inside = SetTask(np.array([-1.0, 0.0]), -0.3, lower=0.0, gain=2.0)   # 0.3 m in: back at 0.6 m/s
    solution = _check_against_brute_force([inside], GOAL, 2)
    assert float(inside.jacobian @ solution.zeta) == pytest.approx(0.6)


def test_upper_bound_of_a_two_sided_task():
    joint = SetTask(np.array([1.0, 0.0]), 0.9, lower=-1.0, upper=1.0, gain=1.0)
    solution = _check_against_brute_force([joint], GOAL, 2)
    assert solution.frozen == ((0, "upper"),)
    assert solution.zeta[0] == pytest.approx(0.1)


def test_lower_tasks_stay_in_the_null_space_of_frozen_ones():
    rng = np.random.default_rng(3)
    c = 7
    terms = [_terms(rng.normal(size=(2, c)), [1.0, -2.0]), _terms(rng.normal(size=(3, c)), [1, 1, 1])]
    plain = solve(terms, c)
    wall = SetTask(-plain / np.linalg.norm(plain), 0.05, lower=0.0, gain=1.0)   # in the way
    solution = solve_set_based([wall], terms, c)
    assert solution.frozen == ((0, "lower"),)
    assert float(wall.jacobian @ solution.zeta) == pytest.approx(-0.05, abs=1e-12)
    # the first equality task gets exactly what the frozen task leaves it: compare with a
    # plain SRMTP stack [frozen, task 1, task 2]
    frozen = _terms(wall.jacobian, [-0.05])
    np.testing.assert_allclose(solution.zeta, solve([frozen, *terms], c), atol=1e-12)


def test_bad_input_is_named():
    with pytest.raises(ValueError, match="set task 0 .*columns"):
        solve_set_based([SetTask(np.ones(3), 1.0, lower=0.0)], GOAL, 2)
    with pytest.raises(ValueError, match="lower .* > upper"):
        solve_set_based([SetTask(np.ones(2), 1.0, lower=1.0, upper=0.0)], GOAL, 2)
    with pytest.raises(ValueError, match="finite"):
        solve_set_based([SetTask(np.ones(2), math.nan, lower=0.0)], GOAL, 2)


@settings(max_examples=examples(400), deadline=None, derandomize=True)
@given(seed=st.integers(0, 2**32 - 1), m=st.integers(1, 4), c=st.integers(3, 7))
def test_random_problems_agree_with_brute_force(seed, m, c):
    rng = np.random.default_rng(seed)
    sets = [SetTask(rng.normal(size=c), float(rng.uniform(-0.5, 1.0)), lower=0.0,
                    upper=(float(rng.uniform(1.0, 2.0)) if rng.random() < 0.3 else math.inf),
                    gain=float(rng.uniform(0.5, 2.0))) for _ in range(m)]
    terms = [_terms(rng.normal(size=(2, c)), rng.normal(size=2) * 3.0)]
    if brute_force(sets, terms, c)[0] is None:         # no valid mode: nothing to compare
        return
    _check_against_brute_force(sets, terms, c)
