"""Faults stop the run with a record; the run never continues into NaN."""

import numpy as np
import pytest

from maglevctl.sim import Simulator, SimulatorHalted, simulate
from sim_helpers import hold


def _finite(res):
    for f in ("measured", "true", "control", "phase_currents", "power", "motor_power"):
        assert np.all(np.isfinite(getattr(res, f))), f


def test_x_to_70mm_stops_with_travel_fault_naming_x_and_time(stage):
    v = stage.limits.planar_speed_mps
    T = stage.sample_period_s
    n = int(0.070 / v / T) + 500
    ref = hold(stage, n)
    ref[:, 0] = np.minimum(np.arange(n) * T * v, 0.070)
    res = simulate(stage, ref)
    assert res.n_steps < n and len(res.faults) == 1
    f = res.fault
    assert (f.what, f.axis, f.motor) == ("travel", "x", None)
    assert f.limit == stage.sensors.x_range_m[1] and f.value > f.limit  # the hard range, not the soft limit
    # the reference crosses the hard edge at its x / v; the stage follows within a few um
    assert f.t_s == pytest.approx(f.limit / v, abs=0.01)
    assert f.t_s == pytest.approx(f.sample * T) and res.n_steps == f.sample
    assert len(res.t) == res.n_steps and res.true[-1, 0] <= f.limit
    _finite(res)
    assert "x" in f.message() and "travel" in f.message()


def test_absurd_reference_trips_overcurrent_on_the_first_sample(stage):
    ref = hold(stage, 100)
    ref[:, 2] += 1e-3  # 1 mm z step: the z controller asks for ~2000 N
    res = simulate(stage, ref)
    f = res.fault
    assert f.what == "overcurrent" and f.motor in ("A", "B", "C")
    assert abs(f.value) > stage.coils.trip_current_A == f.limit
    assert f.sample == 0 and res.n_steps == 0 and len(res.t) == 0


def test_saturation_held_too_long_is_an_overcurrent_fault(stage):
    # 5 m/s^2 in x with feedforward: motor C pushes ~30 N along x and A, B balance its
    # 2.5 N*m about z with ~24 N each, beyond 1.26 A phase amplitude but inside the 2.52 A
    # trip: clipped until trip_saturated_s runs out.
    n = 500
    T = stage.sample_period_s
    t = np.arange(n) * T
    ref = hold(stage, n)
    acc = np.zeros((n, 6))
    ref[:, 0] += 0.5 * 5.0 * t**2
    acc[:, 0] = 5.0
    res = simulate(stage, ref, ref_acc=acc, feedforward=True, ideal=True)
    f = res.fault
    assert f.what == "overcurrent" and f.motor in ("A", "B", "C") and f.limit == stage.coils.max_current_A
    held = stage.coils.trip_saturated_s
    assert held <= f.t_s < held + 0.005  # the first period past trip_saturated_s of clipping
    assert res.dac_saturations >= round(held / T)
    assert np.max(np.abs(res.phase_currents)) <= stage.coils.max_current_A
    _finite(res)


def test_vertical_sensor_range_fault(stage):
    n = 3000
    ref = hold(stage, n)
    ref[:, 2] = np.minimum(stage.home.pose[2] + np.arange(n) * 2e-8, 120e-6)  # 0.1 mm/s up
    res = simulate(stage, ref, ideal=True)
    f = res.fault
    assert f.what == "vertical_range" and f.axis == "z" and f.motor in ("A", "B", "C")
    assert f.value > stage.sensors.vertical_range_m[1] == f.limit
    _finite(res)


def test_halted_simulator_refuses_to_continue(stage):
    ref = hold(stage, 10)
    ref[:, 2] += 1e-3
    sim = Simulator(stage)
    assert sim.run(ref).fault is not None
    with pytest.raises(SimulatorHalted, match="overcurrent"):
        sim.run(ref)


@pytest.mark.parametrize("bad", [np.zeros((5, 5)), np.full((5, 6), np.nan)])
def test_bad_reference_is_a_clear_error(stage, bad):
    with pytest.raises(ValueError, match="ref_pos"):
        simulate(stage, bad)


def test_feedforward_needs_acceleration(stage):
    with pytest.raises(ValueError, match="ref_acc"):
        simulate(stage, hold(stage, 5), feedforward=True)
