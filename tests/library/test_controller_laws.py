"""Each law against hand-derived values, and the analytic derivatives against finite differences."""

import math

import numpy as np
import pytest

from wmr_ismc.controller.dynamic import auxiliary_step, observer_rate, reaching_acceleration, sliding_variable
from wmr_ismc.controller.kinematic import (error_rates, filter_sigmas, kinematic_law, kinematic_law_rates, lyapunov,
                                          sigmas, tracking_error, wrap_angle)
from wmr_ismc.controller.nominal_model import NominalModel
from wmr_ismc.controller.parameters import DEFAULTS, kinematic_gains
from wmr_ismc.plant import derivatives
from wmr_ismc.plant.dynamics import Coefficients, disturbance
from wmr_ismc.plant.parameters import DEFAULTS as PLANT_DEFAULTS

SIGMAS = sigmas(0.9, 5.0 / 3.0, 1.4)
MODEL = NominalModel(10.0, 7.884, 0.05, 0.15)


def test_sigmas_follow_conditions_19():
    s1, s2, s3 = SIGMAS
    assert (s1, s2, s3) == pytest.approx((0.3, 0.9 / 5.6, 4 / 0.9), rel=1e-15)
    assert 2 * (5 / 3) * s1 == pytest.approx(1)  # 2 k2 sigma1 = 1
    assert 2 * 1.4 * s2 == pytest.approx(0.9 / 2)  # 2 k3 sigma2 = k1/2
    assert 0.9 * s3 == pytest.approx(4)  # k1 sigma3 = 4


@pytest.mark.parametrize("angle, wrapped", [(math.pi, math.pi), (-math.pi, math.pi), (3 * math.pi, math.pi),
                                            (2 * math.pi + 0.1, 0.1), (-0.1, -0.1), (-3.0, -3.0)])
def test_wrap_angle(angle, wrapped):
    assert wrap_angle(angle) == pytest.approx(wrapped, abs=1e-12)


def test_tracking_error_by_hand():
    # heading 0: the robot frame is the world frame
    assert tracking_error(2.0, 1.0, 0.5, 1.5, -0.5, 0.0) == pytest.approx((0.5, 1.5, 0.5))
    # heading pi/2: x_e = y_d - y, y_e = -(x_d - x)
    assert tracking_error(2.0, 1.0, 2.0, 1.5, -0.5, math.pi / 2) == pytest.approx((1.5, -0.5, 2.0 - math.pi / 2))


def test_kinematic_law_at_the_paper_start():
    # paper start: e = (0.5, 0.5, pi/2); g = (0.5 cos(pi/4) - 0.5 sin(pi/4)) / Gamma = 0
    s1, s2, s3 = SIGMAS
    vr, wr, _, _, u1, u2 = kinematic_law(0.5, 0.5, math.pi / 2, 0.0, 0.0, 0.6, 0.3, 0.0, 0.0, 0.0, 0.0, *SIGMAS)
    assert (vr, wr) == pytest.approx((0.6, 0.3), abs=1e-15)
    assert u1 == pytest.approx(s1 * 0.5 / math.sqrt(1.5))
    assert u2 == pytest.approx(s2 * math.sin(math.pi / 4))


@pytest.mark.parametrize("beta1, beta2", [(1.0, 1.0), (2.0, 3.75)])
def test_virtual_velocity_derivatives_match_finite_differences(beta1, beta2):
    rng = np.random.default_rng(1)
    for _ in range(20):
        xe, ye, the, v, w, phi1, phi2 = rng.uniform(-1, 1, 7)
        vd, wd, vd_dot, wd_dot = 0.6, 0.3, 0.05, -0.02
        args = (vd, wd, vd_dot, wd_dot)
        vr, wr, vr_dot, wr_dot, u1, u2 = kinematic_law_rates(xe, ye, the, v, w, *args, phi1, phi2, *SIGMAS,
                                                             beta1, beta2)
        dxe, dye, dthe = error_rates(xe, ye, the, v, w, vd, wd)
        dt = 1e-6
        later = kinematic_law_rates(xe + dt * dxe, ye + dt * dye, the + dt * dthe, v, w, vd + dt * vd_dot,
                                    wd + dt * wd_dot, vd_dot, wd_dot, phi1 + dt * beta1 * (u1 - phi1),
                                    phi2 + dt * beta2 * (u2 - phi2), *SIGMAS, beta1, beta2)
        assert (later[0] - vr) / dt == pytest.approx(vr_dot, abs=1e-5)
        assert (later[1] - wr) / dt == pytest.approx(wr_dot, abs=1e-5)


@pytest.mark.parametrize("k1, k2, k3, beta1, beta2", [(0.9, 5.0 / 3.0, 1.4, 1.0, 1.0),  # the paper's
                                                       (3.0, 2.0 / 3.0, 0.1, 2.0, 3.75),  # the damped law's
                                                       (2.0, 1.0, 0.5, 0.5, 7.0)])
def test_lyapunov_rate_is_exactly_the_negative_quadratic_under_ideal_tracking(k1, k2, k3, beta1, beta2):
    """Note 2 of the paper notes, with filter rates: with (19) as sigma1 = 1/(2 k2 beta1),
    sigma2 = k1/(4 k3 beta2) and v = v_r, w = w_r, V' = -2 k2 beta1 phi1^2 - 2 k3 beta2 phi2^2."""
    sig = filter_sigmas(k1, k2, k3, beta1, beta2)
    rng = np.random.default_rng(2)
    for _ in range(50):
        xe, ye = rng.uniform(-2, 2, 2)
        the = rng.uniform(-3, 3)
        phi1, phi2 = rng.uniform(-0.3, 0.3), rng.uniform(-0.16, 0.16)
        vd, wd = 0.6, 0.3
        vr, wr, _, _, u1, u2 = kinematic_law_rates(xe, ye, the, 0, 0, vd, wd, 0, 0, phi1, phi2, *sig, beta1, beta2)
        dxe, dye, dthe = error_rates(xe, ye, the, vr, wr, vd, wd)
        dt = 1e-7
        v_now = lyapunov(xe, ye, the, phi1, phi2, k1, k2, k3)
        v_next = lyapunov(xe + dt * dxe, ye + dt * dye, the + dt * dthe, phi1 + dt * beta1 * (u1 - phi1),
                          phi2 + dt * beta2 * (u2 - phi2), k1, k2, k3)
        expected = -2 * k2 * beta1 * phi1 ** 2 - 2 * k3 * beta2 * phi2 ** 2
        assert (v_next - v_now) / dt == pytest.approx(expected, abs=1e-5)


def test_far_from_the_reference_the_pursuit_term_steers_to_the_mirrored_heading():
    """docs/derivation.md section 11: with phi2 = 0 the sigma3 term of (13) vanishes where the robot heads
    2 psi - theta_d (psi: world bearing of the reference), and where the reference moves away from the robot
    that heading is stable: turned further left the law turns it right, and the other way round."""
    sig = filter_sigmas(2.238, 0.5443, 0.1087, 2.625, 2.636)
    vd, wd = 0.6, 0.3
    rng = np.random.default_rng(7)
    for _ in range(100):
        x, y, xd, yd = rng.uniform(-3, 3, 4)
        if math.hypot(xd - x, yd - y) < 1.0:
            continue
        psi = math.atan2(yd - y, xd - x)
        thd = psi + rng.uniform(-1.4, 1.4)  # moving away: within 90 degrees of the line of sight
        mirrored = 2 * psi - thd
        commands = []
        for turned in (0.0, 0.05, -0.05):
            xe, ye, the = tracking_error(xd, yd, wrap_angle(thd), x, y, wrap_angle(mirrored + turned))
            commands.append(kinematic_law_rates(xe, ye, the, 0, 0, vd, wd, 0, 0, 0.0, 0.0, *sig, 1.0, 1.0)[1])
        assert commands[0] == pytest.approx(wd, abs=1e-12)
        assert commands[1] < wd < commands[2]


def test_ismc_law_gives_the_designed_sliding_dynamics_on_the_plant():
    """tau_c from the law, applied to the plant's own equations, gives s' = -lambda1 tanh(k s) - lambda2 s."""
    c, lam1, lam2, k = 7.0, 0.5, 20.0, 20.0
    plant = Coefficients({**PLANT_DEFAULTS, "robot.wheel_friction": 0.02})
    model = NominalModel(10.0, 7.884, 0.05, 0.15, 0.02)
    t, theta, v, w = 0.7, 0.4, 0.5, 0.2
    e, s, vr_dot, wr_dot = (0.05, -0.02), (0.01, 0.03), 0.1, -0.2
    a_v = vr_dot + reaching_acceleration(e[0], s[0], c, lam1, lam2, k)
    a_w = wr_dot + reaching_acceleration(e[1], s[1], c, lam1, lam2, k)
    tauhat = disturbance(t, theta, plant)  # a perfect observer
    torque = model.torque(a_v, a_w)
    friction = model.friction(v, w)
    tau_r, tau_l = (torque[0] + friction[0] + tauhat[0], torque[1] + friction[1] + tauhat[1])
    _, _, _, dv, dw = derivatives(t, theta, v, w, tau_r, tau_l, plant)
    s_dot = (dv - vr_dot + c * e[0], dw - wr_dot + c * e[1])  # s' = e' + c e, e' = nu' - nu_r'
    assert s_dot[0] == pytest.approx(-lam1 * math.tanh(k * s[0]) - lam2 * s[0], abs=1e-12)
    assert s_dot[1] == pytest.approx(-lam1 * math.tanh(k * s[1]) - lam2 * s[1], abs=1e-12)


def test_sliding_variable_starts_at_zero():
    assert sliding_variable(0.4, 0.4, 0.0, 7.0) == 0.0
    assert sliding_variable(0.1, 0.4, 0.02, 7.0) == pytest.approx(0.1 - 0.4 + 0.14)


def test_observer_rate_by_hand():
    # -Mbar L s with s = (1, 0), L = 1000: -(r/2) m 1000 on both wheels = -250
    assert observer_rate(1.0, 0.0, 1000.0, 1000.0, MODEL) == pytest.approx((-250.0, -250.0))
    # s = (0, 1): -(r/2)(I/b) 1000 = -1314 on the right, +1314 on the left
    assert observer_rate(0.0, 1.0, 1000.0, 1000.0, MODEL) == pytest.approx((-1314.0, 1314.0))


def test_observer_estimate_error_has_no_lyapunov_increase():
    """With tau_hat' = -Mbar L s and s' = ... + Mbar^-1 tau_tilde, V = s^T s / 2 + d^T L^-1 d / 2 is constant
    for d = Mbar^-1 tau_tilde (cross terms cancel): check the cancellation at random points."""
    rng = np.random.default_rng(3)
    gains = (1000.0, 250.0)
    for _ in range(20):
        s = rng.uniform(-1, 1, 2)
        tilde = rng.uniform(-1, 1, 2)
        d = MODEL.acceleration(*tilde)
        rate = observer_rate(*s, *gains, MODEL)
        d_dot = MODEL.acceleration(*rate)
        v_dot = s @ np.array(d) + sum(d[j] * d_dot[j] / gains[j] for j in range(2))
        assert v_dot == pytest.approx(0.0, abs=1e-9)


def test_auxiliary_state_solves_its_linear_ode_exactly():
    # eps' = -K eps + Mbar^-1 dtau with constant dtau: eps(t) = (1 - exp(-K t)) Mbar^-1 dtau / K
    k_eps, dtau = 5.0, (-0.3, 0.1)
    deficit = MODEL.acceleration(*dtau)
    eps = (0.0, 0.0)
    for _ in range(100):
        eps = auxiliary_step(*eps, 0.7 + dtau[0], 0.2 + dtau[1], 0.7, 0.2, k_eps, math.exp(-k_eps * 0.01), MODEL)
    expected = [(1 - math.exp(-k_eps * 1.0)) * d / k_eps for d in deficit]
    assert eps == pytest.approx(expected, rel=1e-12)


def test_defaults_satisfy_the_constraints_of_the_paper_circle():
    sigma1 = filter_sigmas(*kinematic_gains(DEFAULTS))[0]
    assert sigma1 <= 0.4  # v_d + sigma1 <= v_max with v_d = 0.6 m/s (paper notes, 6)


def test_lyapunov_does_not_increase_along_an_ideally_tracked_run():
    """Kinematic loop alone (nu = nu_r exactly) from the paper's start error: V of (17) never increases
    and |phi1| < sigma1, |phi2| < sigma2 (15)."""
    k1, k2, k3 = 0.9, 5.0 / 3.0, 1.4
    s1, s2, _ = SIGMAS

    def rates(state):
        xe, ye, the, phi1, phi2 = state
        vr, wr, _, _, u1, u2 = kinematic_law(xe, ye, the, 0, 0, 0.6, 0.3, 0, 0, phi1, phi2, *SIGMAS)
        return np.array(error_rates(xe, ye, the, vr, wr, 0.6, 0.3) + (u1 - phi1, u2 - phi2))

    state, dt, previous = np.array([0.5, 0.5, math.pi / 2, 0.0, 0.0]), 1e-2, math.inf
    for _ in range(3000):  # RK4, so that the integrator adds no increase of its own
        value = lyapunov(*state, k1, k2, k3)
        assert value <= previous + 1e-12
        previous = value
        k_1 = rates(state)
        k_2 = rates(state + 0.5 * dt * k_1)
        k_3 = rates(state + 0.5 * dt * k_2)
        k_4 = rates(state + dt * k_3)
        state = state + dt / 6 * (k_1 + 2 * k_2 + 2 * k_3 + k_4)
        assert abs(state[3]) < s1 and abs(state[4]) < s2
    assert previous < 1e-3  # and it converges
