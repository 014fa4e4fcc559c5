"""usm_motion_control.rate_limit: a step becomes a ramp of the given rate; 0 is no limit."""
import numpy as np

from usm_motion_control.rate_limit import rate_limited


def test_a_step_becomes_a_ramp():
    previous = np.array([0.0, 1.0, -1.0])
    out = rate_limited(np.array([5.0, 1.0, -5.0]), previous, max_rate=2.0, dt=0.05)
    np.testing.assert_allclose(out, [0.1, 1.0, -1.1])


def test_within_the_rate_the_desired_value_passes():
    np.testing.assert_array_equal(rate_limited(np.array([0.05]), np.zeros(1), 2.0, 0.05), [0.05])


def test_no_limit_and_no_time():
    np.testing.assert_array_equal(rate_limited(np.array([5.0]), np.zeros(1), 0.0, 0.05), [5.0])
    np.testing.assert_array_equal(rate_limited(np.array([5.0]), np.zeros(1), 2.0, 0.0), [0.0])
