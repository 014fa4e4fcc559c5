"""Docking spiral properties (section 5.3.3, after [28]) and the shipped spiral scenarios."""
import numpy as np
import pytest
import yaml

from usm_guidance.spiral import BETA_MAX, DockingSpiral, spiral_a, spiral_b, spiral_scenarios, waypoints_3d
from usm_msgs_py.scenario import scenario_from_dict
from usm_sim.scenarios import scenarios_dir

SPIRALS = {
    "a": spiral_a(),
    "b": spiral_b(),
    "turns": DockingSpiral.through((-5.0, 12.0), station_xy=(1.0, 2.0), axis_heading=0.7,
                                   beta_max=np.radians(70), sense=-1, turns=1),
}


def _dense(s: DockingSpiral, n: int = 20001) -> np.ndarray:
    return s.points(np.linspace(s.phi0, 0.0, n))


def _curvature(p: np.ndarray) -> np.ndarray:
    d1 = np.gradient(p, axis=0)
    d2 = np.gradient(d1, axis=0)
    return np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / np.linalg.norm(d1, axis=1) ** 3


@pytest.mark.parametrize("key", SPIRALS)
def test_station_stays_within_the_field_of_view(key):
    s = SPIRALS[key]
    beta_max = np.radians(70) if key == "turns" else BETA_MAX
    p = _dense(s)
    heading = np.diff(p, axis=0)
    to_station = s.station - p[:-1]
    cos = np.sum(heading * to_station, axis=1) / (np.linalg.norm(heading, axis=1)
                                                   * np.linalg.norm(to_station, axis=1))
    assert np.degrees(np.arccos(np.clip(cos, -1, 1))).max() <= np.degrees(beta_max) + 0.05
    # the logarithmic part holds the bound exactly
    assert np.degrees(np.arccos(np.clip(cos[0], -1, 1))) == pytest.approx(
        np.degrees(beta_max), abs=0.1) or s.phi0 <= s.phi_s


@pytest.mark.parametrize("key", SPIRALS)
def test_ends_on_the_axis_with_zero_curvature(key):
    s = SPIRALS[key]
    p = _dense(s)
    axis = np.array([np.cos(s.axis_heading), np.sin(s.axis_heading)])
    final = p[-1] - p[-2]
    assert np.allclose(p[-1], s.station)
    # arriving along -axis (into the opening)
    assert final @ -axis / np.linalg.norm(final) > np.cos(np.radians(0.5))
    # Fermat near its centre: kappa ~ 6 rho / a^2 -> 0 (sampled smoothly in radius there)
    rho = np.geomspace(1e-4, 1e-2, 2001) * s.start_radius
    kappa = _curvature(s.points(s.angle_at_radius(rho)))[5:-5]
    assert np.all(kappa < 6.5 * rho[5:-5] / s.a ** 2)


@pytest.mark.parametrize("key", SPIRALS)
def test_waypoints_even_in_radius_from_start_to_station(key):
    s = SPIRALS[key]
    w = s.waypoints(25)
    rho = np.linalg.norm(w - s.station, axis=1)
    np.testing.assert_allclose(np.diff(rho), -rho[0] / 24, atol=1e-9)
    np.testing.assert_allclose(rho[-1], 0.0, atol=1e-9)
    np.testing.assert_allclose(s.angle_at_radius(s.radius(np.array([0.1, 0.4, 2.0, 9.0]))),
                               [0.1, 0.4, 2.0, 9.0])
    # the chords keep the station ahead as well
    for i in range(len(w) - 1):
        chord, to_station = w[i + 1] - w[i], s.station - w[i]
        cos = chord @ to_station / (np.linalg.norm(chord) * np.linalg.norm(to_station))
        assert cos > 0.0


def test_thesis_start_conditions():
    a, b = spiral_a().waypoints(30), spiral_b().waypoints(30)
    np.testing.assert_allclose(a[0], [20.0, -20.0], atol=1e-9)
    np.testing.assert_allclose(b[0], [-20.0, 20.0], atol=1e-9)
    # the path leaves each start along the body's initial heading (within 2 deg)
    da, db = a[1] - a[0], b[1] - b[0]
    assert np.degrees(np.arctan2(da[1], da[0])) == pytest.approx(90.0, abs=2.0)
    assert np.degrees(np.arctan2(db[1], db[0])) == pytest.approx(0.0, abs=2.0)


def test_3d_distributes_depth_uniformly():
    w = waypoints_3d(spiral_b().waypoints(11), -170.0, -180.0)
    np.testing.assert_allclose(w[:, 2], np.linspace(-170.0, -180.0, 11))
    np.testing.assert_allclose(w[-1], [0.0, 0.0, -180.0], atol=1e-9)


@pytest.mark.parametrize("name", ["spiral_docking_a", "spiral_docking_b", "spiral_docking_3d"])
def test_shipped_spiral_scenarios_match_the_generator(name):
    shipped = yaml.safe_load((scenarios_dir() / f"{name}.yaml").read_text())
    assert shipped == yaml.safe_load(yaml.safe_dump(spiral_scenarios()[name]))
    scenario = scenario_from_dict(shipped)
    assert scenario.path.waypoints[0] == tuple(scenario.initial.position)
