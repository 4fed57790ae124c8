"""The default (damped) law from far start poses under the 0.7 N m torque limit, the +-pi crossing,
the hysteresis heading error and its bumpless transfer, and the check of the physical limits.

The 200-start sweep itself is benchmarks/bench_start_poses.py; here a handful of the starts where the
paper's law fails, in CI time.
"""

import logging
import math

import numpy as np
import pytest

from wmr_ismc.controller import check
from wmr_ismc.controller.heading import continued_heading, hysteresis_jump, offset_step
from wmr_ismc.controller.parameters import DEFAULTS, LAW_GAINS
from wmr_ismc.controller import make_controller
from wmr_ismc.cosim.config import scenario
from wmr_ismc.cosim.engine import inprocess
from wmr_ismc.cosim.records.metrics import settle_time

#: the default law with its default gains (the paper-circle scenario file selects the paper's law)
DAMPED = {"law": "damped", **{name: DEFAULTS[name] for name in LAW_GAINS["damped"]}}
PAPER = {"law": "paper", "paper.k1": 0.9, "paper.k2": 5.0 / 3.0, "paper.k3": 1.4}


def simulate(controller, plant, stop_time):
    """Every communication point of a paper-circle run as a structured array."""
    sc = scenario.load("paper-circle").replace(stop_time=stop_time, record_interval=0.001,
                                               controller=controller, plant=plant)
    rows = []
    inprocess.run(sc, on_row=lambda t, values: rows.append((t, *values)))
    return np.rec.fromrecords(rows, names=("time",) + inprocess.RECORDED)


def test_hysteresis_jump_by_hand():
    delta = 0.5
    assert hysteresis_jump(math.pi + 0.4, delta) == math.pi + 0.4  # inside the band: no jump
    assert hysteresis_jump(math.pi + 0.6, delta) == pytest.approx(0.6 - math.pi)
    assert hysteresis_jump(-math.pi - 0.6, delta) == pytest.approx(math.pi - 0.6)
    # theta_e wrapped jumps from +pi to -pi; the continued error goes past pi instead
    assert continued_heading(-math.pi + 0.1, math.pi - 0.05) == pytest.approx(math.pi + 0.1)
    assert continued_heading(0.2, 0.1) == pytest.approx(0.2)


def test_offset_step_solves_the_critically_damped_ode():
    """o'' = -2 a o' - a^2 o, against a fine RK4 integration of the same ODE."""
    a, o, o_dot, dt = 2.0, 0.7, -0.3, 0.37
    exact = offset_step(o, o_dot, a, dt)
    state, n = np.array([o, o_dot]), 10000
    f = lambda s: np.array([s[1], -2 * a * s[1] - a * a * s[0]])
    for _ in range(n):
        h = dt / n
        k1 = f(state); k2 = f(state + h / 2 * k1); k3 = f(state + h / 2 * k2); k4 = f(state + h * k3)
        state = state + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    assert exact == pytest.approx(tuple(state), abs=1e-12)


def test_lyapunov_drops_at_a_hysteresis_jump():
    """V of (17) falls by 2 k1 sin(delta/2) when theta_h jumps from pi + delta to -(pi - delta)."""
    k1, delta = DEFAULTS["damped.k1"], DEFAULTS["heading.hysteresis"]
    before, after = 1 - math.cos((math.pi + delta) / 2), 1 - math.cos((delta - math.pi) / 2)
    assert k1 * (before - after) == pytest.approx(2 * k1 * math.sin(delta / 2))


def sampled_through_pi(law):
    """A controller sampled with the heading error driven through pi at 2 rad/s (a line reference along +x,
    the robot 1 m behind it; the inputs are prescribed, not a closed loop): the torque step of each sample
    and the bumpless offset of each sample."""
    ctrl = make_controller({"trajectory.kind": "line", "trajectory.speed": 0.5, "law": law,
                           "switch.aux": False})  # the applied torque is not fed back here
    v, w, dt, theta0 = 0.2, 2.0, 1e-3, math.pi - 0.3
    ctrl.sample(0.0, -1.0, 0.3, -theta0, v, w)
    torques, offsets = [], []
    for k in range(1, 600):  # theta_e = theta0 + w t passes pi at 0.15 s, pi + delta at 0.4 s
        t = k * dt
        ctrl.sample(t, -1.0 + v * t, 0.3, -theta0 - w * t, v, w)
        torques.append((ctrl.tau_r, ctrl.tau_l))
        offsets.append(ctrl.off_w)
    return np.abs(np.diff(np.array(torques), axis=0)).max(axis=1), np.diff(offsets)


def test_command_stays_continuous_across_a_jump():
    """The paper's law (theta_e wrapped at +-pi) steps the command by tens of N m at the crossing; the damped
    law's continued heading error jumps later (at pi + delta), the offset takes up the jump of w_r (about 1 rad/s here)
    and the torque steps around the jump are no larger than those of the smooth motion just before it."""
    paper_steps, _ = sampled_through_pi("paper")
    crossing = int(np.argmax(paper_steps))
    assert paper_steps[crossing] > 10.0 and paper_steps[crossing] > 20 * paper_steps[crossing - 50:crossing].max()
    steps, offset_changes = sampled_through_pi("damped")
    jump = int(np.argmax(np.abs(offset_changes)))
    assert abs(offset_changes[jump]) > 0.5, "the test must take the continued heading error through its jump"
    assert steps[jump - 1:jump + 3].max() <= 1.05 * steps[jump - 50:jump - 1].max()


def test_pi_crossing_on_the_paper_circle_has_no_torque_spike():
    """theta_e(0) = pi - 0.05 at the reference's position: the rotating reference pushes it past pi at once.
    With the paper's law the command spikes by tens of N m where the wrapped error crosses +-pi; with the
    default law every sample-to-sample change after the first samples stays below 1 N m (its planned join off,
    which would turn the robot round at rest first)."""
    plant = {"initial.x": 2.0, "initial.y": 0.0, "initial.theta": math.pi / 2 - (math.pi - 0.05)}
    damped = simulate({**DAMPED, "start.join_max": 0.0}, plant, 20.0)
    paper = simulate(PAPER, plant, 20.0)

    def largest_step(data):
        tau = np.stack([data["tau.right"], data["tau.left"]])
        return np.abs(np.diff(tau[:, 2:], axis=1)).max()

    def crossings(data):
        return np.count_nonzero(np.abs(np.diff(data["error.theta"])) > math.pi)

    assert crossings(paper) >= 1 and largest_step(paper) > 10.0  # the failure this guards against
    assert crossings(damped) >= 1, "the default law must cross +-pi here for the test to mean anything"
    assert largest_step(damped) < 1.0


@pytest.mark.parametrize("start", [(0.0, 0.0, math.pi / 2), (-1.0, 1.0, math.pi), (-3.0, -3.0, -math.pi / 2),
                                   (3.0, 3.0, -3 * math.pi / 4)])
def test_far_starts_converge_within_30_s_under_the_torque_limit(start):
    """Starts of the 200-pose grid where the paper's law is metres away at 60 s: within 1 cm for t >= 30 s, the
    law's commanded torque within 0.7 N m throughout (the planned join asks 70 % of what the limit gives; measured
    0.575-0.593 N m), |v| <= 1 m/s."""
    x, y, theta = start
    data = simulate(DAMPED, {"initial.x": x, "initial.y": y, "initial.theta": theta}, 33.0)
    late = data["time"] >= 30.0
    assert np.hypot(data["error.x"], data["error.y"])[late].max() < 0.01
    assert np.abs(np.stack([data["tau.right"], data["tau.left"]])).max() <= 0.7
    assert np.abs(data["velocity.v"]).max() <= 1.0


def test_check_names_the_physical_acceleration_limits(caplog):
    """A_v = 2 tau_max/(r m) = 2.8 m/s2 and A_w = 2 b tau_max/(r I) = 0.533 rad/s2 (by hand), shared."""
    a_v_max, a_w_max = 2 * 0.7 / (0.05 * 10.0), 2 * 0.15 * 0.7 / (0.05 * 7.884)
    assert check.physical_accelerations({}) == pytest.approx((2.8, 0.53272450532))
    with caplog.at_level(logging.WARNING):
        rows = check.enforce({"limit.a_v": 1.0, "limit.a_w": 0.2}, t_end=40.0, override=True)
    by_label = {r.label: r for r in rows}
    assert by_label["drive v"].bound == pytest.approx(a_v_max)
    assert by_label["drive w"].bound == pytest.approx(a_w_max)
    assert by_label["drive shared"].value == pytest.approx(1.0 / a_v_max + 0.2 / a_w_max)
    assert check.margin(by_label["drive w"]) > 0 and check.margin(by_label["drive shared"]) > 0
    assert "drive" not in caplog.text  # within the physics: nothing to say
    # the default a_w = 30 rad/s2 exceeds A_w: information, said once (tests/cosim/test_refusals.py), not a warning
    by_label = {r.label: r for r in check.conditions({}, t_end=40.0)}
    assert check.margin(by_label["drive w"]) < 0 and by_label["drive w"].bound == pytest.approx(a_w_max)


def test_the_start_up_lead_turns_a_start_against_the_path_into_one_behind_it():
    """(3, 3, -pi/2) faces against the paper circle's reference, which comes towards it: with the lead (2.65 s,
    tests/library/test_trajectories.py; the planned join off, which would take this start) the law tracks the path read
    ahead, which starts at rest at the circle's point of t = 2.65 s, merges with the path by 3 lead and is the
    path after; the robot settles within 1 cm more than 5 s sooner than with the lead off (docs/derivation.md
    section 11: 14.0 s against 25.1 s)."""
    plant = {"initial.x": 3.0, "initial.y": 3.0, "initial.theta": -math.pi / 2}
    no_join = {**DAMPED, "start.join_max": 0.0}
    led = simulate(no_join, plant, 32.0)
    assert led["reference.x"][0] == pytest.approx(2 * math.cos(0.3 * 2.65)) and led["reference.v"][0] == 0.0
    merged = led["time"] >= 3 * 2.65
    assert led["reference.x"][merged] == pytest.approx(2 * np.cos(0.3 * led["time"][merged]), abs=1e-12)
    off = simulate({**no_join, "start.lead_max": 0.0}, plant, 32.0)
    assert off["reference.x"][0] == 2.0
    settle = {name: settle_time(run["time"], np.hypot(run["error.x"], run["error.y"]))
              for name, run in (("lead", led), ("off", off))}
    assert settle["lead"] < settle["off"] - 5.0, settle
