"""The same velocity loop as a nonlinear python-control system over the project's own law and plant functions, linearised by control.linearize."""


import control as ct
import numpy as np

from wmr_ismc.controller.dynamic import (
    commanded_torque,
    observer_rate,
    sliding_variable,
)
from wmr_ismc.controller.nominal_model import NominalModel
from wmr_ismc.plant.dynamics import Coefficients, derivatives, saturate

from .loop import LOOP_INPUTS, LOOP_OUTPUTS


def nonlinear_loop(lm):
    """NonlinearIOSystem of the continuous velocity loop using the controller's and plant's own functions.

    States (v, w, int_v, int_w, tauhat_r, tauhat_l, eps_v, eps_w); inputs LOOP_INPUTS;
    outputs LOOP_OUTPUTS. tanh is not linearised here; saturation (34) is applied to the
    plant input.
    """
    model = nominal_model_of(lm)
    coeff = plant_coefficients(lm)

    def law(x, u):
        v, w, iv, iw, thr, thl, eps_v, eps_w = x
        rv, rw, rdv, rdw = u[:4]
        ev, ew = v - rv, w - rw
        s_v = sliding_variable(ev, 0.0, iv, lm.c[0])
        s_w = sliding_variable(ew, 0.0, iw, lm.c[1])
        return (ev, ew, s_v, s_w), loop_torque(lm, model, ev, ew, s_v, s_w, rdv, rdw, eps_v, eps_w, v, w, thr, thl)

    def applied(tau_c, u):
        return (saturate(tau_c[0] + u[6], lm.tau_max), saturate(tau_c[1] + u[7], lm.tau_max))

    def update(t, x, u, params):
        (ev, ew, s_v, s_w), tau_c = law(x, u)
        tau = applied(tau_c, u)
        rates = derivatives(t, 0.0, x[0], x[1], tau[0] - u[4], tau[1] - u[5], coeff)
        dth = observer_rate(s_v, s_w, lm.gain[0], lm.gain[1], model) if lm.use_observer else (0.0, 0.0)
        if lm.use_aux:
            own = lm.controller_params["limit.tau_max"] if lm.controller_params else lm.tau_max
            seen = tau if lm.aux_sees_applied else (saturate(tau_c[0], own), saturate(tau_c[1], own))
            dv, dw = model.acceleration(seen[0] - tau_c[0], seen[1] - tau_c[1])
            deps = (-lm.k_eps * x[6] + dv, -lm.k_eps * x[7] + dw)
        else:
            deps = (0.0, 0.0)
        return np.array([rates[3], rates[4], ev, ew, dth[0], dth[1], deps[0], deps[1]])

    def output(t, x, u, params):
        _, tau_c = law(x, u)
        tau = applied(tau_c, u)
        return np.array([x[0], x[1], tau_c[0], tau_c[1], tau[0], tau[1]])

    return ct.nlsys(update, output, inputs=list(LOOP_INPUTS), outputs=list(LOOP_OUTPUTS),
                    states=["v", "w", "int_v", "int_w", "tauhat_r", "tauhat_l", "eps_v", "eps_w"],
                    name="velocity_loop_nl")


def nominal_model_of(lm):
    """The controller's NominalModel of the scenario."""
    return NominalModel.from_parameters(lm.controller_params)


def plant_coefficients(lm):
    """The plant's Coefficients with the built-in disturbances off (they enter as the dist inputs)."""
    return Coefficients({**lm.plant_params, "disturbance.torque_scale": 0.0, "disturbance.force_scale": 0.0})


def operating_point(lm):
    """(x0, u0) of :func:`nonlinear_loop` at the steady state of lm."""
    nu = np.array(lm.nu_op)
    tau_hat = np.array(lm.tau_op) - lm.v_nominal @ nu
    s = np.array(lm.s_op)
    if not lm.use_observer:
        tau_hat = np.zeros(2)  # the law's s_op supplies the bias instead
    integ = s / np.array(lm.c)
    x0 = np.concatenate([nu, integ, tau_hat, np.zeros(2)])
    u0 = np.concatenate([nu, np.zeros(6)])
    return x0, u0


def linearized_loop(lm):
    """control.linearize of :func:`nonlinear_loop` at :func:`operating_point`."""
    x0, u0 = operating_point(lm)
    sys = nonlinear_loop(lm)
    rate = sys._rhs(0.0, x0, u0)
    if np.abs(rate).max() > 1e-9:
        raise ValueError(f"operating point is not an equilibrium of the nonlinear loop: rates {rate}")
    return ct.linearize(sys, x0, u0, name="velocity_loop_lin")

def loop_torque(lm, model, ev, ew, s_v, s_w, vr_dot, wr_dot, eps_v, eps_w, v, w, tauhat_r, tauhat_l):
    """The library's commanded torque (36) with the loop model's gains."""
    aux_v, aux_w = (lm.k_s * eps_v, lm.k_s * eps_w) if lm.use_aux else (0.0, 0.0)
    return commanded_torque(ev, ew, s_v, s_w, vr_dot, wr_dot, aux_v, aux_w, v, w, tauhat_r, tauhat_l,
                            lm.c[0], lm.c[1], lm.lambda1, lm.lambda2, lm.k_tanh, model)
