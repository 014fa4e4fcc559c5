"""Simulator speed: headless, no controllers, the core class stepping.

* ``sim_real_time_factor``: simulated seconds per wall second of
  ``Simulation.step`` (0.05 s control period, 0.002 s physics, the straight
  robot swimming with constant surge thrust and moving joints in the
  ``straight_line`` scenario), best of three 10 s runs.
* ``physics_step_us``: median wall time of one physics step, i.e. of one
  control period divided by its 25 steps (our per-step Python work included).
* ``mj_step_us``: median of ``mujoco.mj_step`` alone on the same model, so
  the Python overhead can be read off.
* ``hydro_step_us``: median of one call of the per-step hydrodynamics
  (``HydroForces.apply``: strip-theory drag, buoyancy couple, axial added mass)
  on the swimming robot's state.
* ``ellipsoid_mj_step_us``, ``ellipsoid_physics_step_us``: the same with
  MuJoCo's ellipsoid drag model instead (the strip model leaves MuJoCo only
  its added-mass terms, so its ``mj_step`` is cheaper).
"""
from __future__ import annotations

import pathlib
import statistics
import sys
import time

import mujoco
import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from run import Figure  # noqa: E402

from usm_sim.hydrodynamics import HydroParams  # noqa: E402
from usm_sim.scenarios import open_scenario  # noqa: E402
from usm_sim.simulation import SimConfig, Simulation  # noqa: E402


def _swimming(sim: Simulation) -> None:
    sim.set_thrust(np.array([20.0, 20.0, 0.0, 0.0, 0.0, 0.0, 0.0]))
    sim.set_joint_reference(0.3 * np.sin(np.arange(8)), 0.1 * np.ones(8))


def measure() -> list[Figure]:
    scenario = open_scenario("straight_line")
    _, ellipsoid_per_step = _stepping(scenario, "ellipsoid")
    rtfs, per_step = _stepping(scenario, "strip")
    raw = {}
    for drag in ("strip", "ellipsoid"):
        sim = Simulation(scenario, SimConfig(hydro=HydroParams(drag=drag)))
        _swimming(sim)
        sim.run(1.0)
        raw[drag] = []
        for _ in range(2000):
            t0 = time.perf_counter()
            mujoco.mj_step(sim.model, sim.data)
            raw[drag].append(time.perf_counter() - t0)
    sim = Simulation(scenario)
    _swimming(sim)
    sim.run(1.0)
    bodies, velocity = sim.hydro_inputs()
    hydro = []
    for _ in range(2000):
        t0 = time.perf_counter()
        sim.hydro.apply(sim.data.xmat[bodies], sim.data.sensordata[velocity].reshape(-1, 6))
        hydro.append(time.perf_counter() - t0)
    return [Figure("sim_real_time_factor", max(rtfs), "x"),
            Figure("physics_step_us", statistics.median(per_step) * 1e6, "us"),
            Figure("mj_step_us", statistics.median(raw["strip"]) * 1e6, "us"),
            Figure("hydro_step_us", statistics.median(hydro) * 1e6, "us"),
            Figure("ellipsoid_mj_step_us", statistics.median(raw["ellipsoid"]) * 1e6, "us"),
            Figure("ellipsoid_physics_step_us", statistics.median(ellipsoid_per_step) * 1e6, "us")]


def _stepping(scenario, drag: str) -> tuple[list[float], list[float]]:
    """Real-time factors of three 10 s runs and the per-physics-step times."""
    rtfs, per_step = [], []
    for _ in range(3):
        sim = Simulation(scenario, SimConfig(hydro=HydroParams(drag=drag)))
        _swimming(sim)
        ticks = int(10.0 / sim.config.control_period)
        start = time.perf_counter()
        for _ in range(ticks):
            t0 = time.perf_counter()
            sim.step()
            per_step.append((time.perf_counter() - t0) / sim.config.substeps)
        rtfs.append(10.0 / (time.perf_counter() - start))
    return rtfs, per_step
