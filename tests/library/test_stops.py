"""References that stop: the held heading, stops found in the samples and held exactly, (25) and the
kinematic modes on the parts that move, tune, and the rest-to-rest example through both FMU runtimes."""

import math

import numpy as np
import pytest

from wmr_ismc.controller import check, gains, trajectories
from wmr_ismc.controller.kinematic import wrap_angle
from wmr_ismc.controller.parameters import DEFAULTS, LAW_GAINS, kinematic_gains, resolve
from wmr_ismc.cosim.config import scenario
from wmr_ismc.cosim.engine import inprocess, master
from wmr_ismc.cosim.linear import kinematic_modes
from wmr_ismc.cosim.tune import search

EXAMPLE = scenario.load("rest-to-rest")
STOP_POINT = (4.8, 0.4 * math.sin(0.6 * 4.8))  # where leg 1 of rest-to-rest.csv ends: x = u, y = 0.4 sin 0.6u
ARRIVAL = math.atan2(0.24 * math.cos(0.6 * 4.8), 1.0)  # its tangent there; leg 2, (u, 0.3 sin 0.5u) turned 90
DEPARTURE = ARRIVAL + math.pi / 2 + math.atan(0.15)  # degrees to the left, leaves along its own tangent


def wrapped(angles):
    """Angles wrapped to [-pi, pi) (numpy)."""
    return (np.asarray(angles) + np.pi) % (2.0 * np.pi) - np.pi


def write(path, ts, xs, ys):
    path.write_text("t,x,y\n" + "".join(f"{t!r},{x!r},{y!r}\n" for t, x, y in zip(ts, xs, ys)))
    return path


def test_a_sample_rounded_past_the_last_row_reads_it_and_one_further_is_refused(tmp_path):
    """A host at 1 ms reaches 30 s as 29999 * 0.001 + 0.001 = 30.000000000000004: that sample reads the
    path's last row (30 s); a sample 1 % of its period past the last row is outside the path."""
    h, ts = 0.001, [k / 10 for k in range(301)]
    path = write(tmp_path / "ends.csv", ts, [0.3 * t for t in ts], [math.sin(0.1 * t) for t in ts])
    last = 29999 * h
    assert last + h > 30.0  # the rounding this test is about
    reference = trajectories.Generator(resolve({"trajectory.kind": "csv", "trajectory.file": str(path)}))
    at_end = reference.trajectory.sample(30.0, 0.0)
    reference.sample(last)
    reference.sample(last + h)
    assert (reference.x_d, reference.y_d, reference.theta_d, reference.v_d) == at_end[:4]
    assert reference.x_d == pytest.approx(9.0, abs=1e-4)  # and it is the path's end: x = 0.3 t
    reference.sample(last)
    with pytest.raises(ValueError, match="outside the trajectory samples"):
        reference.sample(30.0 + 0.01 * h)
    with pytest.raises(ValueError, match="outside the trajectory samples"):  # a first sample has no period
        trajectories.Generator(reference.trajectory).sample(last + h)


def test_a_stopped_reference_keeps_its_heading_and_moves_only_along_it():
    moving = trajectories.unicycle_reference(1.0, 2.0, 0.3, 0.4, 0.1, 0.0, 0.0, 0.0, heading=3.0)
    assert moving[2:4] == pytest.approx((math.atan2(0.4, 0.3), 0.5))  # the heading is the tangent where it moves
    x, y, th, vd, wd, vd_dot, wd_dot = trajectories.unicycle_reference(1.0, 2.0, 0.006, -0.002, 0.2, 0.1, 5.0, 5.0,
                                                                       heading=0.5)
    assert (x, y, th, wd, wd_dot) == (1.0, 2.0, 0.5, 0.0, 0.0)
    assert vd == pytest.approx(0.006 * math.cos(0.5) - 0.002 * math.sin(0.5))  # the motion along the held heading
    assert vd_dot == pytest.approx(0.2 * math.cos(0.5) + 0.1 * math.sin(0.5))
    # creeping backwards below 1 cm/s, it stands (the law, and the reference inputs, take v_d >= 0)
    assert trajectories.unicycle_reference(1.0, 2.0, -0.006, 0.0, 0.2, 0.0, 0.0, 0.0, heading=0.0)[3:] == (
        0.0, 0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="stands still at its first sample"):
        trajectories.unicycle_reference(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


def test_cruising_leaves_out_the_stops_and_the_ramps_next_to_them():
    speeds = [0.0, 0.0, 0.1, 0.3, 0.5, 0.4, 0.45, 0.3, 0.1, 0.0, 0.2, 0.3, 0.2, 0.005]
    assert trajectories.cruising(speeds) == [False, False, False, False, True, True, True, False, False, False,
                                             False, True, False, False]
    assert all(trajectories.cruising([0.3, 0.2, 0.5, 0.1]))  # a path that never stops: every sample, slow or not


def test_the_example_rests_exactly_at_its_stops_and_turns_there():
    path = trajectories.from_parameters(EXAMPLE.controller)
    rows = trajectories.sample_run(path, 0.0, 36.0, 3601)
    t = np.linspace(0.0, 36.0, 3601)
    ref = np.array(rows)
    during = (t >= 15.2) & (t <= 19.8)  # the samples of the stop repeat one point
    assert np.ptp(ref[during, 0]) == 0.0 and np.ptp(ref[during, 1]) == 0.0
    # the mean of the samples near the stop (the trajectory.stop_radius * STOP_TRIM around it)
    assert ref[during][0, 0:2] == pytest.approx(STOP_POINT, abs=EXAMPLE.controller["trajectory.stop_radius"] / 4)
    stop = np.flatnonzero((ref[:, 0] == ref[during][0, 0]) & (ref[:, 1] == ref[during][0, 1]))
    assert np.abs(ref[stop, 3]).max() < 1e-12 and np.abs(ref[stop, 5]).max() < 1e-12  # at rest: v_d = v_d' = 0
    first, last = stop[0], stop[-1]
    assert wrap_angle(ref[first, 2] - ARRIVAL) == pytest.approx(0.0, abs=0.01)
    assert wrap_angle(ref[last, 2] - DEPARTURE) == pytest.approx(0.0, abs=0.01)
    # the turn is the integral of w_d, and theta_d is continuous across the whole run (no jump anywhere)
    w = ref[first:last + 1, 4]  # the trapezoidal rule
    turned = 0.5 * ((w[1:] + w[:-1]) * np.diff(t[first:last + 1])).sum()
    assert turned == pytest.approx(wrap_angle(ref[last, 2] - ref[first, 2]), abs=2e-3)
    assert np.abs(wrapped(np.diff(ref[:, 2]))).max() < 0.01
    for boundary in path._starts[1:]:  # where a stop begins or ends the reference is continuous to v_d' and w_d
        before, after = path.sample(boundary - 1e-9, 0.0), path.sample(boundary + 1e-9, 0.0)
        assert np.abs(np.array(before)[[0, 1, 3, 4, 5]] - np.array(after)[[0, 1, 3, 4, 5]]).max() < 1e-6, boundary
    assert np.all(ref[t <= 0.9, 3] == 0.0) and np.all(ref[t >= 32.5, 3] == 0.0)  # at rest at both ends


def test_a_fit_next_to_a_stop_does_not_ring():
    # an S-curve from rest to rest with the 2 s speed ramps of the example: the fits of the parts between
    # stops follow the exact speed and never run backwards, where one fit through the stops rang at 2 cm/s
    path = trajectories.from_parameters(EXAMPLE.controller)
    t = np.linspace(1.0, 15.0, 1401)
    ref = np.array([path.sample(s) for s in t])
    u = np.array([_along(s) for s in t])
    exact_speed = u[:, 1] * np.hypot(1.0, 0.24 * np.cos(0.6 * u[:, 0]))
    assert np.abs(ref[:, 3] - exact_speed).max() < 0.01
    exact_heading = np.arctan(0.24 * np.cos(0.6 * u[:, 0]))
    moving = exact_speed > trajectories.STOPPED_SPEED
    assert np.abs(wrapped(ref[moving, 2] - exact_heading[moving])).max() < 0.02


def _along(t, t0=1.0, ramp=2.0, cruise=10.0, speed=0.4):
    """(u, u') of leg 1 of the example: its speed rises as a quintic smoothstep over the ramp, cruises, falls."""
    def up(s):
        v = min(max(s / ramp, 0.0), 1.0)
        return (0.0 if s <= 0 else ramp * v ** 4 * (2.5 - 3 * v + v * v) if s < ramp else s - 0.5 * ramp,
                v ** 3 * (10 - 15 * v + 6 * v * v))
    a, b = up(t - t0), up(t - t0 - ramp - cruise)
    return speed * (a[0] - b[0]), speed * (a[1] - b[1])


def test_a_path_that_halts_rests_where_it_halted(tmp_path):
    ts = [k / 10 for k in range(101)]
    halting = trajectories.read_csv(write(tmp_path / "halt.csv", ts, [min(t, 5.0) for t in ts], [0.0] * 101), 1.0)
    assert halting.sample(8.0) == (5.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    standing = write(tmp_path / "still.csv", ts, [1.0] * 101, [2.0] * 101)
    with pytest.raises(ValueError, match="never moves"):
        trajectories.read_csv(standing, 1.0)


def test_noisy_rest_samples_are_a_stop_within_the_stop_radius():
    rng = np.random.default_rng(4)
    ts = list(np.arange(60) / 10.0)
    xs = list(np.concatenate([np.linspace(0.0, 1.0, 20), np.ones(40)]) + 1e-3 * rng.standard_normal(60))
    ys = list(1e-3 * rng.standard_normal(60))
    (first, last), = trajectories.rest_spans(ts, xs, ys, 0.005)  # one stop, from where the ramp ends to the end
    assert abs(first - 19) <= 2 and last >= 57
    # noise breaks the run at the default radius; runs less than 0.5 s apart are one stop, not a move
    spans = trajectories.rest_spans(ts, xs, ys, 0.001)
    assert all(ts[b[0]] - ts[a[1]] >= trajectories.STOP_DURATION for a, b in zip(spans, spans[1:]))


def test_condition_25_and_the_kinematic_modes_take_the_parts_that_move():
    path = trajectories.from_parameters(EXAMPLE.controller)
    bounds = check.trajectory_bounds(path, 0.0, EXAMPLE.stop_time)
    assert bounds.stops and bounds.v_d_min == pytest.approx(0.4, rel=0.02)  # the cruise, not the ramps or the stops
    rows = check.conditions(EXAMPLE.controller, EXAMPLE.stop_time)
    assert "cruises" in rows[1].expression and all(check.margin(c) >= 0 for c in rows if c.enforced)
    points = kinematic_modes.reference_points(path, 0.0, EXAMPLE.stop_time)
    assert points and min(v for v, _ in points) > 0.35
    k1, k2, k3, *rates = kinematic_gains(EXAMPLE.controller)
    assert kinematic_modes.slowest_mode(k1, k2, k3, points, rates).real < 0


def test_a_path_that_stops_gets_closed_form_gains_for_its_cruise_and_tune_chooses_gains_for_it(tmp_path):
    # rest 1 s, 2.4 m along x in 8 s (2 s ramps, 0.4 m/s), rest; the table's damped gains break (25.2) on its
    # cruise (sigma1 = 0.379 m/s), the closed-form choice for it takes v_d_min where it cruises and meets (25)
    ts = [k / 10 for k in range(121)]
    xs = [_along(t, 1.0, 2.0, 4.0, 0.4)[0] for t in ts]
    sc = scenario.make("halt", "", 12.0, 0.001, 0.01,
                       {"trajectory.kind": "csv", "trajectory.file": str(write(tmp_path / "p.csv", ts, xs, [0.0] * 121)),
                        "trajectory.fit_time_scale": 1.0}, {"initial.x": 0.0, "initial.y": 0.03, "initial.theta": 0.0})
    table = {name: DEFAULTS[name] for name in LAW_GAINS["damped"]}
    with pytest.raises(check.ConstraintError, match=r"\(25.2\)"):
        check.enforce({**sc.controller, **table}, sc.stop_time)
    assert any(sc.controller[name] != table[name] for name in table)  # the scenario sets none: closed-form gains
    rows = check.enforce(sc.controller, sc.stop_time)  # no refusal
    assert min(check.margin(c) / c.bound for c in rows if c.label.startswith("(25")) >= gains.MARGIN - 1e-9
    choice, evaluated = search.tune(sc, refine_rounds=0)
    assert choice.smallest_margin >= 0.05 - 1e-9 and math.isfinite(choice.settle_time)
    check.enforce({**sc.controller, **choice.gains}, sc.stop_time)


def _must_show(rows):
    """The issue's measures of the example: late in each moving part, at rest, at the end."""
    names = ("time",) + inprocess.RECORDED
    d = {n: rows[:, i] for i, n in enumerate(names)}
    t, error = d["time"], np.hypot(d["error.x"], d["error.y"])
    late = lambda a, b: error[(t >= a) & (t <= b)].max()  # noqa: E731
    rest = (t >= 17.0) & (t <= 20.0)
    return {"late leg 1": late(8.0, 15.0), "late leg 2": late(26.0, 32.0),  # the second half of each
            "at rest from the stop point": np.hypot(d["pose.x"][rest] - STOP_POINT[0],
                                                    d["pose.y"][rest] - STOP_POINT[1]).max(),
            "speed at rest": np.abs(d["velocity.v"][rest]).max(), "final position": error[-1],
            "final heading": abs(d["error.theta"][-1])}


@pytest.mark.fmu
def test_the_rest_to_rest_example_through_both_runtimes(native_fmu_paths, fmu_paths):
    """The issue's must-show: a 5 s stop in the middle (with a 90 degree turn on the spot), no refusal and no
    override, through the native and the pythonfmu FMUs, bit-identical."""
    check.enforce(EXAMPLE.controller, EXAMPLE.stop_time)
    runs = {}
    for runtime, fmus in (("native", native_fmu_paths), ("python", fmu_paths)):
        rows = []
        master.run(EXAMPLE, fmus={k: fmus[k] for k in ("controller", "plant")},
                   on_row=lambda t, values: rows.append((t, *values)))
        runs[runtime] = np.array(rows)
    assert np.array_equal(runs["native"], runs["python"])
    # WMRReference.fmu keeps its own previous heading as the controller does: three FMUs equal two, stops too
    # (the two without the planned join, which a reference read from the inputs does not get)
    no_join = EXAMPLE.replace(controller={"start.join_max": 0.0})
    two, three = [], []
    for rows, models in ((two, ("controller", "plant")), (three, ("controller", "plant", "reference"))):
        master.run(no_join, fmus={k: native_fmu_paths[k] for k in models},
                   on_row=lambda t, values, rows=rows: rows.append((t, *values)))
    assert np.array_equal(np.array(three), np.array(two))
    measured = _must_show(runs["native"])
    print({k: f"{v:.3g}" for k, v in measured.items()})
    assert measured["late leg 1"] < 0.01 and measured["late leg 2"] < 0.01
    assert measured["at rest from the stop point"] < 0.01 and measured["speed at rest"] < 1e-3
    assert measured["final position"] < 0.01 and measured["final heading"] < 0.05
