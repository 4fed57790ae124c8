"""The plant against physics: closed-form responses written beside each assertion."""

import math

import pytest

from wmr_ismc.controller.nominal_model import NominalModel
from wmr_ismc.plant import Robot, derivatives, disturbance
from wmr_ismc.plant.dynamics import Coefficients
from wmr_ismc.plant.parameters import DEFAULTS

QUIET = {"disturbance.torque_scale": 0.0, "disturbance.force_scale": 0.0}


def simulate(robot, t_end, h, tau_r, tau_l):
    steps = round(t_end / h)
    for k in range(steps):
        robot.step(k * h, h, tau_r, tau_l)
    return robot.state


def test_zero_torque_keeps_velocities_and_drives_the_analytic_arc():
    v0, w0, th0 = 0.4, 0.25, 0.3
    robot = Robot({**QUIET, "initial.x": 1.0, "initial.y": 2.0, "initial.theta": th0, "initial.v": v0,
                   "initial.w": w0})
    x, y, th, v, w = simulate(robot, 4.0, 0.01, 0.0, 0.0)
    assert (v, w) == (v0, w0)
    # x = x0 + (v/w)(sin(th0 + w t) - sin th0), y = y0 - (v/w)(cos(th0 + w t) - cos th0)
    assert x == pytest.approx(1.0 + v0 / w0 * (math.sin(th0 + w0 * 4.0) - math.sin(th0)), abs=1e-9)
    assert y == pytest.approx(2.0 - v0 / w0 * (math.cos(th0 + w0 * 4.0) - math.cos(th0)), abs=1e-9)
    assert th == pytest.approx(th0 + w0 * 4.0, abs=1e-12)


def test_equal_torques_drive_straight_with_constant_acceleration():
    tau, t = 0.3, 2.0
    robot = Robot({**QUIET, "initial.theta": 0.0, "initial.x": 0.0, "initial.y": 0.0})
    x, y, th, v, w = simulate(robot, t, 0.001, tau, tau)
    a = 2 * tau / (0.05 * 10.0)  # (tau_R + tau_L) / (r m) = 1.2 m/s2
    assert (y, th, w) == (0.0, 0.0, 0.0)
    assert v == pytest.approx(a * t, rel=1e-12)
    assert x == pytest.approx(0.5 * a * t * t, rel=1e-12)


def test_opposite_torques_turn_on_the_spot():
    tau, t = 0.2, 3.0
    robot = Robot({**QUIET, "initial.x": 0.0, "initial.y": 0.0, "initial.theta": 0.0})
    x, y, th, v, w = simulate(robot, t, 0.001, tau, -tau)
    alpha = 2 * 0.15 * tau / (0.05 * 7.884)  # 2 b tau / (r I) = 0.1522 rad/s2
    assert (x, y, v) == (0.0, 0.0, 0.0)
    assert w == pytest.approx(alpha * t, rel=1e-12)
    assert th == pytest.approx(0.5 * alpha * t * t, rel=1e-12)


def test_friction_gives_the_first_order_response():
    tau, f = 0.2, 0.01
    robot = Robot({**QUIET, "robot.wheel_friction": f, "initial.theta": 0.0, "initial.x": 0.0, "initial.y": 0.0})
    _, _, _, v, _ = simulate(robot, 5.0, 0.001, tau, tau)
    # m v' = 2 (tau - f v / r) / r: v -> tau r / f = 1 m/s with T = r^2 m / (2 f) = 1.25 s
    v_inf, time_constant = tau * 0.05 / f, 0.05 ** 2 * 10.0 / (2 * f)
    assert v == pytest.approx(v_inf * (1 - math.exp(-5.0 / time_constant)), abs=1e-10)


def test_result_does_not_depend_on_how_the_caller_chops_time():
    def run(chops):
        robot = Robot({"initial.v": 0.3, "initial.w": 0.2})
        t = 0.0
        for h in chops:
            robot.step(t, h, 0.35, -0.1)
            t += h
        return robot.state

    one_step = run([0.05])
    fine = run([0.001] * 50)
    odd = run([0.0007] * 50 + [0.015])
    assert max(abs(a - b) for a, b in zip(one_step, fine)) < 1e-14
    assert max(abs(a - b) for a, b in zip(one_step, odd)) < 1e-11  # RK4 truncation on another grid


def test_torque_saturates_and_the_applied_torque_is_an_output():
    robot = Robot()
    robot.step(0.0, 0.001, 5.0, -0.3)
    assert robot.tau_applied == (0.7, -0.3)
    assert robot.outputs()[5:7] == (0.7, -0.3)


def test_plant_dynamics_agree_with_the_controllers_mass_matrix():
    c = Coefficients({**DEFAULTS, **QUIET})
    model = NominalModel(10.0, 7.884, 0.05, 0.15)
    for tau_r, tau_l in [(0.3, 0.1), (-0.5, 0.7), (0.2, 0.2)]:
        _, _, _, dv, dw = derivatives(0.0, 0.4, 0.3, 0.1, tau_r, tau_l, c)
        assert model.torque(dv, dw) == pytest.approx((tau_r, tau_l), abs=1e-15)
        assert model.acceleration(tau_r, tau_l) == pytest.approx((dv, dw), abs=1e-15)


def test_disturbance_projection_by_hand():
    c = Coefficients(DEFAULTS)
    # t = 0, theta = 0: torque part (0.1, 0); F = 0.1, N = 0 -> (r/2) F = 0.0025 on both wheels
    assert disturbance(0.0, 0.0, c) == pytest.approx((0.1025, 0.0025), abs=1e-15)
    # t = pi/2, theta = pi/2: torque part (0, 0.1); F = 0.1 sin(theta) = 0.1, N/b = 0.1/0.15
    expected = (0.025 * (0.1 + 0.1 / 0.15), 0.1 + 0.025 * (0.1 - 0.1 / 0.15))
    assert disturbance(math.pi / 2, math.pi / 2, c) == pytest.approx(expected, abs=1e-15)


@pytest.mark.parametrize("name, value", [("robot.mass", -1.0), ("robot.inertia", 0.0), ("robot.mass", math.nan),
                                         ("limit.tau_max", math.inf), ("solver.max_step", 0.0)])
def test_bad_parameters_are_rejected_by_name(name, value):
    with pytest.raises(ValueError, match=name.replace(".", r"\.")):
        Robot({name: value})


def test_unknown_parameter_and_bad_step_are_errors():
    with pytest.raises(KeyError, match="robot.masss"):
        Robot({"robot.masss": 1.0})
    with pytest.raises(ValueError, match="positive"):
        Robot().step(0.0, 0.0, 0.1, 0.1)
    with pytest.raises(ValueError, match="finite"):
        Robot().step(0.0, 0.001, math.nan, 0.1)
