"""The C twins of what reads a reference against their Python twins, bit for bit: the trajectories of every kind
(the CSV paths read, split at their stops and fitted: trajectories.c and bspline.c), the sample time, the
start-up lead and the read-ahead path (lead.c), and the planned join (join.c), on hypothesis-generated trajectories,
times, start poses and headings held at rest.
"""

import ctypes
import math
from pathlib import Path

import pytest
from hypothesis import HealthCheck, event, example, given, settings
from hypothesis import strategies as st

from twin_library import ANGLE_EDGES, MODEL_OK, WHY_SIZE, Problem, Reference, compares, same
from wmr_ismc.controller import join, lead, trajectories
from wmr_ismc.controller.nominal_model import NominalModel
from wmr_ismc.controller.parameters import resolve

SCENARIOS = Path(trajectories.__file__).resolve().parents[1] / "cosim" / "scenarios"
CSV_PATHS = (SCENARIOS / "own-path.csv", SCENARIOS / "rest-to-rest.csv")
SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
TRAJECTORY = ctypes.c_void_p
REFERENCE = ctypes.POINTER(Reference)
PROBLEM = ctypes.POINTER(Problem)

angles = st.floats(-7.0, 7.0) | st.sampled_from(ANGLE_EDGES)
positions = st.floats(-5.0, 5.0)


@st.composite
def trajectory_parameters(draw):
    """The trajectory.* parameters of a trajectory of any kind."""
    kind = draw(st.sampled_from(("circle", "figure-eight", "line", "csv")))
    p = {"trajectory.kind": kind, "trajectory.x0": draw(positions), "trajectory.y0": draw(positions),
         "trajectory.radius": draw(st.floats(0.1, 5.0)), "trajectory.rate": draw(st.floats(-1.0, 1.0)),
         "trajectory.phase": draw(angles), "trajectory.heading": draw(angles),
         "trajectory.speed": draw(st.floats(0.01, 1.0))}
    if kind == "csv":
        p["trajectory.file"] = str(draw(st.sampled_from(CSV_PATHS)))
        p["trajectory.fit_time_scale"] = draw(st.sampled_from((2.0, 1.0, 3.5)))
    return p


class Both:
    """One trajectory built by each runtime from the same parameters (``python`` None where both refuse them)."""

    def __init__(self, twins, p):
        self.twins = twins
        self.c, status, why = twins.trajectory(p)
        try:
            self.python = trajectories.from_parameters(resolve(p))
        except ValueError as refused:
            assert status != MODEL_OK, f"C builds what Python refuses: {refused}"
            self.python = None
        else:
            assert status == MODEL_OK, why

    def span(self):
        return getattr(self.python, "t_start", 0.0), getattr(self.python, "t_end", 60.0)

    def c_call(self, name, argtypes, *args):
        """(Reference, status, why) of a C function that samples the trajectory into a Reference."""
        ref, why = Reference(), ctypes.create_string_buffer(WHY_SIZE)
        problem = Problem(MODEL_OK, ctypes.cast(why, ctypes.c_char_p), WHY_SIZE)
        self.twins.call(name, None, [TRAJECTORY] + argtypes + [REFERENCE, PROBLEM], self.c, *args, ctypes.byref(ref),
                        ctypes.byref(problem))
        return tuple(getattr(ref, name) for name, _ in Reference._fields_), problem.status, why.value.decode()

    def free(self):
        self.twins.free_trajectory(self.c)


def within(both, fraction):
    first, last = both.span()
    return first + fraction * (last - first)


@compares("from_parameters", "trajectory_sample", "free_trajectory", "bspline_fit", "bspline_evaluate")
@SETTINGS
@given(trajectory_parameters(), st.floats(0.0, 1.0) | st.sampled_from((0.0, 1.0)), st.none() | angles)
def test_trajectory_sample(twins, p, fraction, heading):
    both = Both(twins, p)
    try:
        if both.python is None:
            return
        t = within(both, fraction)
        sample, status, why = both.c_call("trajectory_sample", [ctypes.c_double, ctypes.c_int, ctypes.c_double], t,
                                          heading is not None, 0.0 if heading is None else heading)
        if status != MODEL_OK:  # a reference slower than STOPPED_SPEED with no heading to hold: both refuse it
            with pytest.raises(ValueError):
                both.python.sample(t, heading)
            return
        assert same(sample, both.python.sample(t, heading))
    finally:
        both.free()


@compares("sample_time")
@SETTINGS
@given(trajectory_parameters(), st.floats(0.0, 1.0), st.floats(1e-6, 0.1), st.floats(0.0, 2e-3))
def test_sample_time(twins, p, fraction, h, past):
    """Steps just past a CSV path's last sample read that sample (within 1e-3 of the step), later ones do not."""
    both = Both(twins, p)
    try:
        if both.python is None:
            return
        t_end = both.span()[1]
        for t_prev in (None, within(both, fraction), t_end - h):
            t = t_end + past * h if t_prev == t_end - h else (t_prev or 0.0) + h
            c_time = twins.call("sample_time", ctypes.c_double, [TRAJECTORY, ctypes.c_double, ctypes.c_int,
                                                                 ctypes.c_double], both.c, t, t_prev is not None,
                                t_prev or 0.0)
            assert same(c_time, trajectories.sample_time(both.python, t, t_prev))
    finally:
        both.free()


@compares("start_lead", "read_ahead")
@SETTINGS
@given(trajectory_parameters(), st.floats(-2.0, 4.0), st.floats(-2.0, 2.0), angles | st.floats(2.5, 3.8),
       st.sampled_from((4.0, 2.0, 0.0, 0.05)), st.floats(0.0, 15.0), st.none() | angles)
@example({"trajectory.kind": "circle", "trajectory.radius": 2.0, "trajectory.rate": 0.3}, None, None, None, 4.0, 1.0,
         None)  # by hand (tests/test_trajectories.py): from (3, 3) facing -pi/2, a lead of 2.65 s
def test_the_lead(twins, p, along, across, turn, lead_max, since_start, heading):
    """The robot placed ``along`` ahead of the path's first point (``across`` beside it), turned by ``turn`` from
    the path's heading: turns near pi face against it, where a lead is chosen."""
    both = Both(twins, p)
    try:
        if both.python is None:
            return
        t = both.span()[0]
        try:
            xd, yd, thd = both.python.sample(t)[:3]
        except ValueError:  # the path stands still where it starts: the lead's reads refuse it alike (below)
            xd = yd = thd = 0.0
        if along is None:
            x, y, theta = 3.0, 3.0, -math.pi / 2
        else:
            x = xd + along * math.cos(thd) - across * math.sin(thd)
            y = yd + along * math.sin(thd) + across * math.cos(thd)
            theta = thd + turn
        why = ctypes.create_string_buffer(WHY_SIZE)
        problem = Problem(MODEL_OK, ctypes.cast(why, ctypes.c_char_p), WHY_SIZE)
        c_lead = twins.call("start_lead", ctypes.c_double, [TRAJECTORY] + [ctypes.c_double] * 5 + [PROBLEM], both.c, t,
                            x, y, theta, lead_max, ctypes.byref(problem))
        if problem.status != MODEL_OK:
            with pytest.raises(ValueError):
                lead.start_lead(both.python, t, x, y, theta, lead_max)
            return
        python_lead = lead.start_lead(both.python, t, x, y, theta, lead_max)
        assert same(c_lead, python_lead)
        event("a lead" if python_lead else "no lead")
        if not python_lead or t + since_start + python_lead > both.span()[1]:
            return  # the read-ahead path is read within the path only
        sample, status, why_text = both.c_call("read_ahead", [ctypes.c_double] * 3 + [ctypes.c_int, ctypes.c_double],
                                               t + since_start, since_start, python_lead, heading is not None,
                                               0.0 if heading is None else heading)
        assert status == MODEL_OK, why_text
        assert same(sample, lead.read_ahead(both.python, t + since_start, since_start, python_lead, heading))
        event("read ahead" if since_start < lead.lead_merge_time(python_lead) else "merged with the path")
    finally:
        both.free()


def c_plan(twins, both, start, join_max, model, tau_max, v_max):
    plan = (ctypes.c_double * len(join.FIELDS))()
    why = ctypes.create_string_buffer(WHY_SIZE)
    problem = Problem(MODEL_OK, ctypes.cast(why, ctypes.c_char_p), WHY_SIZE)
    twins.call("join_plan", None, [TRAJECTORY] + [ctypes.c_double] * 11 + [ctypes.c_double * len(join.FIELDS), PROBLEM],
               both.c, 0.0, *start, join_max, model.m_half_r, model.ib_half_r, tau_max, v_max, plan,
               ctypes.byref(problem))
    assert problem.status == MODEL_OK, why.value
    return plan


@pytest.fixture(scope="module")
def plans(twins):
    """The paper circle's joins from three starts, planned by each runtime (the Python plans take a second each)."""
    both = Both(twins, {"trajectory.kind": "circle"})
    model = NominalModel(10.0, 7.884, 0.05, 0.15)
    made = []
    for start in ((1.5, -0.5, 0.0, 0.0, 0.0), (-1.5, 0.0, 0.0, 0.3, -0.2), (3.0, 3.0, -math.pi / 2, 0.0, 0.0)):
        python = join.plan(both.python, 0.0, *start, 20.0, model, 0.7, 1.0)
        made.append((python, c_plan(twins, both, start, 20.0, model, 0.7, 1.0)))
    both.free()
    return made


@compares("join_plan")
def test_the_join_plans_are_the_same(plans):
    for python, c in plans:
        assert python, "each of these starts has a join"
        assert same(tuple(c), python)


@compares("join_sample")
@settings(max_examples=300, deadline=None)
@given(st.integers(0, 2), st.floats(0.0, 1.0) | st.sampled_from((0.0, 0.1, 0.5, math.nextafter(1.0, 0.0))))
def test_the_join_samples_are_the_same(twins, plans, which, fraction):
    python, c = plans[which]
    tau = fraction * join.duration(python)
    ref = Reference()
    twins.call("join_sample", None, [ctypes.c_double * len(join.FIELDS), ctypes.c_double, REFERENCE], c, tau,
               ctypes.byref(ref))
    assert same(tuple(getattr(ref, name) for name, _ in Reference._fields_), join.sample(python, tau))
