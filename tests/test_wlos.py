"""WLOS guidance maths (eqs. 4.1-4.6) on cases worked by hand."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from usm_guidance.wlos import (
    PathError,
    WlosGuidance,
    WlosParams,
    attitude_error,
    clean_waypoints,
    desired_attitude,
    los_vector,
    rate_references,
)
from usm_msgs_py.frames import base_rotation_from_thesis

UPRIGHT = Rotation.identity()


def test_los_vector_planar_offset():
    # segment along +x at y = 0; base 2 m to the left (y = 2), 5 m along.
    v, d, s = los_vector(np.array([5.0, 2.0, 0.0]), np.zeros(3), np.array([10.0, 0.0, 0.0]), 3.0)
    np.testing.assert_allclose(d, [0.0, -2.0, 0.0])
    np.testing.assert_allclose(v, [3.0, -2.0, 0.0])
    assert s == pytest.approx(5.0)


def test_los_vector_climbing_segment():
    # segment from the origin climbing at 45 deg in the xz plane: n = (1, 0, 1)/sqrt2.
    # base at (2, 0, 0): a - p = (-2, 0, 0); (a-p).n = -sqrt2; d = (-2,0,0) + sqrt2 n = (-1, 0, 1).
    v, d, s = los_vector(np.array([2.0, 0.0, 0.0]), np.zeros(3), np.array([10.0, 0.0, 10.0]),
                         np.sqrt(2.0))
    np.testing.assert_allclose(d, [-1.0, 0.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(v, [0.0, 0.0, 2.0], atol=1e-12)   # straight up onto the line
    assert s == pytest.approx(np.sqrt(2.0))


def test_los_vector_on_the_line_is_look_ahead_along_it():
    v, d, _ = los_vector(np.array([1.0, 1.0, -1.0]), np.zeros(3), np.array([2.0, 2.0, -2.0]), 3.0)
    np.testing.assert_allclose(d, 0.0, atol=1e-12)
    np.testing.assert_allclose(v, 3.0 * np.array([1.0, 1.0, -1.0]) / np.sqrt(3.0))


@pytest.mark.parametrize("v, psi, theta", [
    ([1.0, 0.0, 0.0], 0.0, 0.0),
    ([0.0, 2.0, 0.0], np.pi / 2, 0.0),
    ([1.0, 0.0, 1.0], 0.0, -np.pi / 4),        # climbing: FLU pitch is negative (nose up)
    ([1.0, 0.0, -1.0], 0.0, np.pi / 4),        # diving: nose down
    ([-1.0, -1.0, 0.0], -3 * np.pi / 4, 0.0),
])
def test_desired_frame_angles_and_x_axis(v, psi, theta):
    v = np.array(v)
    r_d = desired_attitude(v)
    np.testing.assert_allclose(r_d.as_matrix()[:, 0], v / np.linalg.norm(v), atol=1e-12)
    expected = Rotation.from_matrix(
        Rotation.from_euler("z", psi).as_matrix() @ Rotation.from_euler("y", theta).as_matrix())
    assert (r_d.inv() * expected).magnitude() < 1e-12


def test_desired_frame_has_zero_roll_and_level_y_axis():
    for v in ([1.0, 2.0, 3.0], [-2.0, 0.5, -1.0], [0.3, -4.0, 0.2]):
        m = desired_attitude(np.array(v)).as_matrix()
        assert m[2, 1] == pytest.approx(0.0, abs=1e-12)    # y_d stays horizontal
        assert m[2, 2] > 0.0                                # upright: z_d has an up component


def test_thesis_figure_4_5_maps_to_flu():
    # Fig. 4.5: phi = pi, psi' = -pi/4, theta' = pi/4 in the thesis's z-down body convention.
    thesis = (Rotation.from_euler("x", np.pi) * Rotation.from_euler("z", -np.pi / 4)
              * Rotation.from_euler("y", np.pi / 4))
    x_los = thesis.as_matrix()[:, 0]
    np.testing.assert_allclose(x_los, [0.5, 0.5, np.sqrt(0.5)], atol=1e-12)
    ours = desired_attitude(x_los)
    # same frame up to the body-axis flip R_x(pi) of usm_msgs_py.frames
    np.testing.assert_allclose(ours.as_matrix(), base_rotation_from_thesis(thesis.as_matrix()),
                               atol=1e-12)


def test_attitude_error_and_rates():
    # base yawed +30 deg, desired yaw +90 deg: error is +60 deg about base z (turn left).
    r_b = Rotation.from_euler("z", 30, degrees=True)
    r_d = desired_attitude(np.array([0.0, 1.0, 0.0]))
    err = attitude_error(r_b, r_d)
    np.testing.assert_allclose(err.as_rotvec(), [0.0, 0.0, np.pi / 3], atol=1e-12)
    np.testing.assert_allclose(rate_references(err, 1.0, 10.0), [0.0, 0.0, np.pi / 3], atol=1e-12)
    np.testing.assert_allclose(rate_references(err, 1.0, 0.5), [0.0, 0.0, 0.5])
    # a rolled base gets a roll-rate reference back to upright (desired roll is zero)
    err = attitude_error(Rotation.from_euler("x", 0.2), desired_attitude(np.array([1.0, 0.0, 0.0])))
    np.testing.assert_allclose(rate_references(err, 2.0, 1.0), [-0.4, 0.0, 0.0], atol=1e-12)


def test_climb_gives_negative_pitch_rate():
    # Path above the base: the LOS vector climbs, FLU pitch rate must be negative (nose up).
    g = WlosGuidance(WlosParams(look_ahead=3.0, surge_speed=0.4))
    g.set_path(np.array([[0.0, 0.0, 2.0], [20.0, 0.0, 2.0]]))
    out = g.update(np.array([1.0, 0.0, 0.0]), UPRIGHT)
    assert out.cmd_vel[4] < 0.0 and abs(out.cmd_vel[3]) < 1e-12 and abs(out.cmd_vel[5]) < 1e-12
    np.testing.assert_allclose(out.cmd_vel[:3], [0.4, 0.0, 0.0])
    np.testing.assert_allclose(out.los_world, [3.0, 0.0, 2.0])
    assert out.cross_track_error == pytest.approx(2.0)
    # diving segment
    g.set_path(np.array([[0.0, 0.0, 0.0], [10.0, 0.0, -10.0]]))
    out = g.update(np.array([0.0, 0.0, 0.0]), UPRIGHT)
    assert out.cmd_vel[4] > 0.0


def test_los_in_base_axes():
    g = WlosGuidance(WlosParams(look_ahead=3.0))
    g.set_path(np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0]]))
    r_b = Rotation.from_euler("z", 90, degrees=True)            # base looks along +y
    out = g.update(np.array([1.0, 0.0, 0.0]), r_b)
    np.testing.assert_allclose(out.los_base, [0.0, -3.0, 0.0], atol=1e-12)  # path is to its right
    assert out.cmd_vel[5] < 0.0                                  # so it turns right


def test_switching_at_segment_end_and_completion():
    wps = np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0], [10.0, 10.0, -5.0], [0.0, 10.0, -5.0]])
    g = WlosGuidance(WlosParams())
    g.set_path(wps)
    assert g.update(np.array([9.9, 0.5, 0.0]), UPRIGHT).active_segment == 0
    out = g.update(np.array([10.1, 0.5, 0.0]), UPRIGHT)         # passed the end's normal plane
    assert out.active_segment == 1 and not out.path_complete
    # several segments at once, then complete past the last waypoint
    out = g.update(np.array([-0.5, 10.5, -5.5]), UPRIGHT)
    assert out.active_segment == 2 and out.path_complete
    # never switches back
    assert g.update(np.array([0.0, 0.0, 0.0]), UPRIGHT).active_segment == 2


def test_acceptance_radius_switches_early():
    wps = np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0], [10.0, 10.0, 0.0]])
    g = WlosGuidance(WlosParams(acceptance_radius=2.0))
    g.set_path(wps)
    assert g.update(np.array([7.5, 0.0, 0.0]), UPRIGHT).active_segment == 0
    assert g.update(np.array([8.5, 3.0, 0.0]), UPRIGHT).active_segment == 1   # s >= L - R_acc



def test_segment_shorter_than_acceptance_radius_is_not_skipped_from_afar():
    """The switching plane L - R_acc is clamped to the segment's start plane."""
    wps = np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0], [11.0, 0.0, 0.0], [11.0, 10.0, 0.0]])
    g = WlosGuidance(WlosParams(acceptance_radius=2.0))
    g.set_path(wps)
    # past the first switching plane (s = 8.5 >= 8) but 6 m beside the short segment
    assert g.update(np.array([8.5, 6.0, 0.0]), UPRIGHT).active_segment == 1
    # behind the 1 m segment's start and 6 m from its end: still on it
    assert g.update(np.array([9.0, 6.0, 0.0]), UPRIGHT).active_segment == 1
    assert g.update(np.array([10.2, 6.0, 0.0]), UPRIGHT).active_segment == 2   # s >= 0

def test_a_new_path_mid_run_starts_on_its_nearest_segment():
    g = WlosGuidance(WlosParams())
    g.set_path(np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0]]))
    assert g.update(np.array([2.0, 0.0, 0.0]), UPRIGHT).active_segment == 1
    # the base is beside the third segment of the new path
    g.set_path(np.array([[0.0, 0.0, 0.0], [0.0, 10.0, 0.0], [10.0, 10.0, 0.0],
                         [10.0, 0.0, 0.0]]))
    out = g.update(np.array([9.0, 3.0, 0.0]), UPRIGHT)
    assert out.active_segment == 2 and not out.path_complete
    # the first path of a run starts on its first segment, wherever the base is
    first = WlosGuidance(WlosParams())
    first.set_path(np.array([[0.0, 0.0, 0.0], [0.0, 10.0, 0.0], [10.0, 10.0, 0.0]]))
    assert first.update(np.array([9.0, 9.0, 0.0]), UPRIGHT).active_segment == 0


def test_end_of_path_holds_station_at_the_last_waypoint():
    g = WlosGuidance(WlosParams(surge_speed=0.5, hold_gain=0.3))
    g.set_path(np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0]]))
    assert not g.update(np.array([9.0, 0.0, 0.0]), UPRIGHT).holding
    out = g.update(np.array([10.5, 0.2, 0.0]), UPRIGHT)          # passed the last waypoint
    assert out.path_complete and out.holding
    np.testing.assert_allclose(out.cmd_vel[:3], 0.3 * np.array([-0.5, -0.2, 0.0]))
    np.testing.assert_allclose(out.cmd_vel[3:], 0.0, atol=1e-12)  # heading = the last segment's
    np.testing.assert_allclose(out.los_base, [3.0, 0.0, 0.0])     # a straight body
    far = g.update(np.array([20.0, 0.0, 0.0]), UPRIGHT)           # far off: capped at u_r
    assert np.linalg.norm(far.cmd_vel[:3]) == pytest.approx(0.5)
    yawed = g.update(np.array([10.0, 0.0, 0.0]), Rotation.from_euler("z", 0.3))
    assert yawed.cmd_vel[5] == pytest.approx(-0.3)                # turns back to the heading
    cont = WlosGuidance(WlosParams(end_behaviour="continue"))
    cont.set_path(np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0]]))
    out = cont.update(np.array([10.5, 0.0, 0.0]), UPRIGHT)
    assert out.path_complete and not out.holding and out.cmd_vel[0] == pytest.approx(0.5)
    with pytest.raises(ValueError, match="end_behaviour"):
        WlosParams(end_behaviour="stop")


def test_an_empty_path_holds_the_base_where_it_is():
    g = WlosGuidance(WlosParams())
    g.set_path(np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0]]))
    g.update(np.array([3.0, 1.0, 0.0]), UPRIGHT)
    g.set_path(np.zeros((0, 3)))
    here = g.update(np.array([3.0, 1.0, 0.0]), Rotation.from_euler("z", 0.4))
    assert here.holding and not here.path_complete
    np.testing.assert_allclose(here.cmd_vel, 0.0, atol=1e-12)
    pushed = g.update(np.array([3.0, 2.0, 0.0]), Rotation.from_euler("z", 0.4))
    world = Rotation.from_euler("z", 0.4).apply(pushed.cmd_vel[:3])
    np.testing.assert_allclose(world, [0.0, -0.3, 0.0], atol=1e-12)
    g.set_path(np.array([[0.0, 5.0, 0.0], [10.0, 5.0, 0.0]]))   # a new path ends the stop
    assert not g.update(np.array([3.0, 2.0, 0.0]), UPRIGHT).holding


def test_integral_los_removes_the_cross_track_offset_of_a_current():
    """A base that drifts sideways at the current's speed unless it crabs: with
    ILOS the LOS vector turns into the current until the cross-track error is
    gone; plain LOS settles with an offset. A kinematic model: the base moves at
    u_r along its LOS direction plus the current."""
    current = np.array([0.0, 0.2, 0.0])
    results = {}
    for sigma in (0.0, 1.0):
        g = WlosGuidance(WlosParams(look_ahead=3.0, surge_speed=0.5, integral_gain=sigma))
        g.set_path(np.array([[0.0, 0.0, 0.0], [1000.0, 0.0, 0.0]]))
        p, dt = np.zeros(3), 0.1
        for k in range(4000):
            out = g.update(p, UPRIGHT, k * dt)
            p = p + dt * (0.5 * out.los_world / np.linalg.norm(out.los_world) + current)
        results[sigma] = p[1]
    assert results[0.0] > 1.0                     # plain LOS: pushed off to one side
    assert abs(results[1.0]) < 0.01               # ILOS: on the path
    integral = g.integral
    assert integral[1] > 0.0 and abs(integral[0]) < 1e-12


def test_bad_paths():
    with pytest.raises(PathError, match="single waypoint"):
        clean_waypoints(np.array([[1.0, 2.0, 3.0]]))
    with pytest.raises(PathError, match="all 3 waypoints are equal"):
        clean_waypoints(np.array([[1.0, 2.0, 3.0], [1.0, 2.0, 3.0], [1.0, 2.0, 3.0]]))
    with pytest.raises(PathError, match=r"\[1\] are not finite"):
        clean_waypoints(np.array([[0.0, 0.0, 0.0], [np.nan, 0.0, 0.0]]))
    with pytest.raises(PathError, match="no waypoints"):
        clean_waypoints(np.zeros((0, 3)))
    with pytest.raises(PathError, match="segment 1 .* shorter than 1 mm"):
        clean_waypoints(np.array([[0.0, 0, 0], [1.0, 0, 0], [1.0005, 0, 0], [2.0, 0, 0]]))
    assert clean_waypoints(np.array([[0.0, 0, 0], [0.0011, 0, 0]])).shape == (2, 3)
    g = WlosGuidance(WlosParams())
    assert g.update(np.zeros(3), UPRIGHT) is None              # no path yet
    g.set_path(np.array([[0.0, 0.0, 0.0], [5.0, 0.0, 0.0]]))
    with pytest.raises(PathError):
        g.set_path(np.array([[0.0, 0.0, 0.0]]))
    assert g.waypoints.shape == (2, 3)                          # old path kept


def test_the_hold_is_level_even_after_a_climb():
    g = WlosGuidance(WlosParams())
    g.set_path(np.array([[0.0, 0.0, -10.0], [10.0, 0.0, -5.0]]))        # climbing last segment
    out = g.update(np.array([10.5, 0.0, -4.7]), UPRIGHT)
    assert out.holding
    np.testing.assert_allclose(out.los_world, [3.0, 0.0, 0.0])            # level, along +x
    np.testing.assert_allclose(out.cmd_vel[3:], 0.0, atol=1e-12)          # already level
    up = WlosGuidance(WlosParams())
    up.set_path(np.array([[0.0, 0.0, -10.0], [0.0, 0.0, -5.0]]))          # straight up
    yawed = Rotation.from_euler("z", 0.7)
    out = up.update(np.array([0.0, 0.0, -4.9]), yawed)
    assert out.holding
    np.testing.assert_allclose(out.cmd_vel[3:], 0.0, atol=1e-12)          # keeps its heading


def test_angular_acceleration_limit_ramps_the_rate_references():
    """A waypoint switch steps the attitude error; with max_angular_acceleration the yaw-rate
    reference ramps at that rate instead, and it is the plain law once caught up."""
    wps = np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0], [10.0, 10.0, 0.0]])
    plain, limited = (WlosGuidance(WlosParams(max_angular_acceleration=a)) for a in (0.0, 0.2))
    for g in (plain, limited):
        g.set_path(wps)
    yaw_plain, yaw_limited = [], []
    for k in range(60):                                  # 20 Hz, crossing the switch at x = 10
        p = np.array([9.0 + 0.05 * k, 0.0, 0.0])
        yaw_plain.append(plain.update(p, UPRIGHT, 0.05 * k).cmd_vel[5])
        yaw_limited.append(limited.update(p, UPRIGHT, 0.05 * k).cmd_vel[5])
    assert max(np.abs(np.diff(yaw_plain))) == pytest.approx(0.5)          # the step to max_rate
    assert max(np.abs(np.diff(yaw_limited))) <= 0.2 * 0.05 + 1e-12         # a ramp
    expected, last = [], 0.0                 # the plain references, rate-limited from rest
    for k, y in enumerate(yaw_plain):
        step = 0.0 if k == 0 else 0.2 * 0.05
        last = float(np.clip(y, last - step, last + step))
        expected.append(last)
    np.testing.assert_allclose(yaw_limited, expected, atol=1e-12)
