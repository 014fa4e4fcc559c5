"""Activation and deactivation of the CA tasks, eqs. 4.19-4.20, on hand-worked cases."""
from __future__ import annotations

import numpy as np
import pytest

from usm_guidance.ca_activation import CapObservation, next_active, obstacle_in_the_way, update_active_set

R_O = 1.0
CENTRE = np.array([0.0, 0.0, 0.0])     # upright cylinder of radius 1 seen from above (Fig. 4.12)
RADIUS = 1.0
GOAL = np.array([5.0, 0.5, 0.0])


def observe(p_cap) -> CapObservation:
    """Closest point on the circle and the distance to it, by hand."""
    p = np.array(p_cap, float)
    radial = p - CENTRE
    r = np.linalg.norm(radial)
    return CapObservation(sigma=r - RADIUS, p_cap=p, p_obstacle=CENTRE + RADIUS * radial / r, r_o=R_O)


def test_activate_when_closer_than_r_o():                                    # eq. 4.19
    assert next_active(False, 0.99, 1.0, [0, 0, 0], [1, 0, 0], [5, 0, 0])
    assert next_active(False, -0.2, 1.0, [0, 0, 0], [1, 0, 0], [5, 0, 0])      # inside
    assert not next_active(False, 1.0, 1.0, [0, 0, 0], [1, 0, 0], [5, 0, 0])   # at R_o: not yet


def test_obstacle_in_the_way_alone_does_not_activate():
    # far from the obstacle, heading straight at it: still inactive
    assert not next_active(False, 3.0, 1.0, [0, 0, 0], [3, 0, 0], [10, 0, 0])


def test_stays_active_while_obstacle_in_the_way():                            # not eq. 4.20
    # at R_o, obstacle point ahead (+x) and goal ahead: v_n = (-1,0,0), v_d = (10,0,0)
    assert obstacle_in_the_way([0, 0, 0], [1, 0, 0], [10, 0, 0])
    assert next_active(True, 1.0, 1.0, [0, 0, 0], [1, 0, 0], [10, 0, 0])
    assert next_active(True, 1.5, 1.0, [0, 0, 0], [1.5, 0, 0], [10, 0, 0])


def test_deactivates_when_distance_restored_and_obstacle_passed():          # eq. 4.20
    # obstacle behind (-x), goal ahead: v_n . v_d = 10 > 0
    assert not next_active(True, 1.0, 1.0, [0, 0, 0], [-1, 0, 0], [10, 0, 0])
    # obstacle beside (+y), goal ahead: v_n . v_d = 0 -> deactivated (>= 0)
    assert not obstacle_in_the_way([0, 0, 0], [0, 1, 0], [10, 0, 0])
    assert not next_active(True, 1.0, 1.0, [0, 0, 0], [0, 1, 0], [10, 0, 0])
    # passed but still too close: stays active
    assert next_active(True, 0.5, 1.0, [0, 0, 0], [-0.5, 0, 0], [10, 0, 0])


def test_per_cap_r_o():
    obs = {"cap_head": CapObservation(1.5, np.zeros(3), np.array([1.5, 0, 0]), r_o=2.0),
           "cap_tail": CapObservation(1.5, np.zeros(3), np.array([1.5, 0, 0]), r_o=1.0)}
    assert update_active_set({}, obs, np.array([10.0, 0, 0])) == {"cap_head": True, "cap_tail": False}


# Fig. 4.12: the USM (three CAPs, CAP 1 with the directional task) passes above an
# obstacle towards the red goal; positions are hand-placed to match the four instants.
FIG_4_12 = [
    # CAP 1 (head)     CAP 2 (base)      CAP 3 (tail)       expected active CA tasks
    ((-3.5, 0.5, 0), (-5.0, 0.5, 0), (-6.5, 0.5, 0), set()),                # t1: all far
    ((-1.8, 0.6, 0), (-3.3, 0.5, 0), (-4.8, 0.5, 0), {"cap_1"}),            # t2: CAP 1 too close
    ((0.0, 2.0, 0), (-1.5, 1.2, 0), (-3.0, 0.8, 0), {"cap_1", "cap_2"}),    # t3: CAP 1 at R_o, in the way
    ((1.6, 1.5, 0), (0.0, 1.9, 0), (-2.8, 1.0, 0), {"cap_2"}),              # t4: CAP 1 passed
]


def test_fig_4_12_hand_worked_distances():
    """The numbers behind the four instants, worked by hand."""
    t2 = observe(FIG_4_12[1][0])
    assert t2.sigma == pytest.approx(np.hypot(1.8, 0.6) - 1.0)             # 0.897 < R_o
    t3 = observe(FIG_4_12[2][0])
    assert t3.sigma == pytest.approx(1.0)                                   # at R_o ...
    np.testing.assert_allclose(t3.p_obstacle, (0.0, 1.0, 0.0))
    # ... v_n = (0, 1, 0), v_d = (5, -1.5, 0): v_n . v_d = -1.5 < 0, the obstacle is in the way
    assert obstacle_in_the_way(t3.p_cap, t3.p_obstacle, GOAL)
    t4 = observe(FIG_4_12[3][0])
    assert t4.sigma == pytest.approx(np.hypot(1.6, 1.5) - 1.0)             # 1.193 >= R_o
    # v_n along (1.6, 1.5), v_d = (3.4, -1.0): 1.6*3.4 - 1.5*1.0 > 0, passed
    assert not obstacle_in_the_way(t4.p_cap, t4.p_obstacle, GOAL)


def test_fig_4_12_active_sets_in_sequence():
    active: dict[str, bool] = {}
    for head, base, tail, expected in FIG_4_12:
        obs = {"cap_1": observe(head), "cap_2": observe(base), "cap_3": observe(tail)}
        active = update_active_set(active, obs, GOAL)
        assert {name for name, on in active.items() if on} == expected


def test_fig_4_12_t3_depends_on_history():
    """At t3 CAP 1 is at R_o: active only because it was activated at t2 (no activation from t1)."""
    head_t3 = observe(FIG_4_12[2][0])
    assert next_active(True, head_t3.sigma, R_O, head_t3.p_cap, head_t3.p_obstacle, GOAL)
    assert not next_active(False, head_t3.sigma, R_O, head_t3.p_cap, head_t3.p_obstacle, GOAL)
