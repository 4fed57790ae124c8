"""The whole loop: kinematic law (13)-(14) closed through the error dynamics (12).

Along a reference of constant (v_d, w_d) (a circle or a line) the error dynamics in the robot
frame are time-invariant, so the loop linearised at x_e = y_e = theta_e = 0, phi = 0, nu = nu_d
is LTI. nu_r' of the law contains the measured (v, w) through (12): this is the path the
velocity-loop model treats as exogenous.

Both kinematic laws: the paper's (filters (14) of unit rate) and the damped law (rates beta1,
beta2). The damped law's other parts are inactive in this model's regime, and so absent from it:
the hysteresis heading error equals theta_e while |theta_e| < pi + delta (no jump, so the bumpless
offset stays 0: its two modes at -a are neither excited nor seen), the speed limiter while the
commanded linear acceleration lies in [-g (v_max + v), g (v_max - v)] (at v = v_d: -6.4 to 1.6 m/s2
on paper-circle), and the linear-first allocation while the command is within tau_max.
"""

import control as ct
import numpy as np

from wmr_ismc.controller import make_controller
from wmr_ismc.controller.dynamic import (
    observer_rate,
    sliding_variable,
)
from wmr_ismc.controller.kinematic import error_rates, filter_sigmas, kinematic_law_rates
from wmr_ismc.controller.parameters import kinematic_gains
from wmr_ismc.plant.dynamics import derivatives, saturate

from .loop import CHANNELS, CONTROLLER_OUTPUTS, PLANT_INPUTS, WHEELS, built_once
from .merit import stable_step
from .nonlinear import loop_torque, nominal_model_of, plant_coefficients
from .sampled import SampledLoop
from .two_wheel import actuator_ss, channel_transform

ERROR_STATES = ("xe", "ye", "the", "v", "w")
KINEMATIC_STATES = ("phi1", "phi2", "z_v", "z_w", "tauhat_r", "tauhat_l", "eps_v", "eps_w")
FULL_CONTROLLER_INPUTS = ERROR_STATES + ("tau_applied_right", "tau_applied_left")


def reference_rates(lm):
    """(v_d, w_d) of a constant-curvature reference.

    Raises
    ------
    ValueError
        If the reference's (v_d, w_d) change with time (figure-eight, CSV): no LTI error dynamics.
    """
    traj = make_controller(lm.controller_params).trajectory
    samples = np.array([traj.sample(t)[3:] for t in (0.0, 1.3, 4.7)])
    if np.ptp(samples, axis=0).max() > 1e-9 * max(1.0, np.abs(samples).max()):
        raise ValueError(f"the reference of {lm.scenario!r} does not have constant (v_d, w_d): the error dynamics "
                         "are time-varying and the kinematic loop has no LTI linearisation")
    return samples[0, 0], samples[0, 1]


def error_plant_nl(lm):
    """Plant (5) with its pose as the robot-frame error (12): states and outputs ERROR_STATES.

    Inputs tau_right, tau_left, dist_right, dist_left, as :func:`plant_ss`.
    """
    vd, wd = reference_rates(lm)
    coeff = plant_coefficients(lm)

    def update(t, x, u, params):
        xe, ye, the, v, w = x
        rates = derivatives(t, 0.0, v, w, u[0] - u[2], u[1] - u[3], coeff)
        return np.array([*error_rates(xe, ye, the, v, w, vd, wd), rates[3], rates[4]])

    return ct.nlsys(update, lambda t, x, u, params: np.array(x), inputs=list(PLANT_INPUTS),
                    outputs=list(ERROR_STATES), states=list(ERROR_STATES), name="plant")


def kinematic_controller_nl(lm):
    """The controller with its kinematic law, from the library's functions: states KINEMATIC_STATES,
    inputs FULL_CONTROLLER_INPUTS, outputs CONTROLLER_OUTPUTS. The e(0) offset of s is dropped."""
    vd, wd = reference_rates(lm)
    model = nominal_model_of(lm)
    k1, k2, k3, beta1, beta2 = kinematic_gains(lm.controller_params)
    sig = filter_sigmas(k1, k2, k3, beta1, beta2)

    def law(x, u):
        phi1, phi2, zv, zw, thr, thl, eps_v, eps_w = x
        xe, ye, the, v, w = u[:5]
        vr, wr, vr_dot, wr_dot, u1, u2 = kinematic_law_rates(xe, ye, the, v, w, vd, wd, 0.0, 0.0, phi1, phi2, *sig,
                                                             beta1, beta2)
        ev, ew = v - vr, w - wr
        s_v, s_w = sliding_variable(ev, 0.0, zv, lm.c[0]), sliding_variable(ew, 0.0, zw, lm.c[1])
        tau_c = loop_torque(lm, model, ev, ew, s_v, s_w, vr_dot, wr_dot, eps_v, eps_w, v, w, thr, thl)
        return (u1, u2, ev, ew, s_v, s_w), tau_c

    def update(t, x, u, params):
        (u1, u2, ev, ew, s_v, s_w), tau_c = law(x, u)
        dth = observer_rate(s_v, s_w, lm.gain[0], lm.gain[1], model) if lm.use_observer else (0.0, 0.0)
        own = lm.controller_params["limit.tau_max"] if lm.controller_params else lm.tau_max
        seen = u[5:7] if lm.aux_sees_applied else (saturate(tau_c[0], own), saturate(tau_c[1], own))
        dv, dw = model.acceleration(seen[0] - tau_c[0], seen[1] - tau_c[1])
        deps = (-lm.k_eps * x[6] + dv, -lm.k_eps * x[7] + dw) if lm.use_aux else (0.0, 0.0)
        return np.array([beta1 * (u1 - x[0]), beta2 * (u2 - x[1]), ev, ew, dth[0], dth[1], deps[0], deps[1]])

    return ct.nlsys(update, lambda t, x, u, params: np.array(law(x, u)[1]), inputs=list(FULL_CONTROLLER_INPUTS),
                    outputs=list(CONTROLLER_OUTPUTS), states=list(KINEMATIC_STATES), name="controller")




def full_operating_point(lm):
    """(x0, u0) of :func:`kinematic_controller_nl` and the state of :func:`error_plant_nl` at the steady state."""
    nu = np.array(lm.nu_op)
    if any(s != 0.0 for s in lm.s_op):
        raise ValueError("the whole-loop model needs s = 0 at the operating point (observer on or no bias)")
    tau_hat = np.array(lm.tau_op) - lm.v_nominal @ nu if lm.use_observer else np.zeros(2)
    x_ctrl = np.concatenate([np.zeros(4), tau_hat, np.zeros(2)])
    x_plant = np.array([0.0, 0.0, 0.0, *nu])
    u_ctrl = np.concatenate([x_plant, lm.tau_op])
    return x_ctrl, u_ctrl, x_plant


@built_once
def full_components(lm):
    """(actuator, plant, controller) of the whole loop, linearised at :func:`full_operating_point` (continuous)."""
    x_ctrl, u_ctrl, x_plant = full_operating_point(lm)
    ctrl_nl, plant_nl = kinematic_controller_nl(lm), error_plant_nl(lm)
    for name, sys, x, u in (("controller", ctrl_nl, x_ctrl, u_ctrl),
                            ("plant", plant_nl, x_plant, np.concatenate([lm.tau_op, [0.0, 0.0]]))):
        rate = sys._rhs(0.0, x, u)
        if np.abs(rate).max() > 1e-9:
            raise ValueError(f"operating point is not an equilibrium of the {name}: rates {rate}")
    ctrl = ct.linearize(ctrl_nl, x_ctrl, u_ctrl, copy_names=True).copy(name="controller", use_prefix_suffix=False)
    plant = ct.linearize(plant_nl, x_plant, np.concatenate([lm.tau_op, [0.0, 0.0]]),
                         copy_names=True).copy(name="plant", use_prefix_suffix=False)
    return actuator_ss(), plant, ctrl


def full_controller_decays(lm):
    """The controller states with an exact exponential update (:func:`cosim.linear.sampled.sampled`): the
    filters phi at their rates (14) beta1, beta2 (paper: 1) and eps at K_eps, as PaperLaw._advance."""
    _, _, _, beta1, beta2 = kinematic_gains(lm.controller_params)
    decays = {KINEMATIC_STATES.index("phi1"): beta1, KINEMATIC_STATES.index("phi2"): beta2}
    if lm.use_aux:
        decays.update({KINEMATIC_STATES.index("eps_v"): lm.k_eps, KINEMATIC_STATES.index("eps_w"): lm.k_eps})
    return decays


def _loop(lm, **wiring):
    """The whole loop's components linearised once and wired by name, sampled at any step: the plant by
    zero-order hold (exact: the linearised error dynamics are linear with tau held), the controller by
    its own update rules (:class:`cosim.linear.sampled.SampledLoop`)."""
    return SampledLoop(*full_components(lm), full_controller_decays(lm), **wiring)


@built_once
def full_loop(lm):
    """The whole loop wired once: ``.continuous`` and the discrete loop at any step (``.system(h)``);
    inputs inj_right, inj_left, dist_right, dist_left; outputs ERROR_STATES, tau_c_*, tau_*."""
    inputs = ["inj_right", "inj_left", "dist_right", "dist_left"]
    outputs = list(ERROR_STATES) + ["tau_c_right", "tau_c_left", "tau_right", "tau_left"]
    return _loop(lm, inplist=inputs, outlist=outputs, inputs=inputs, outputs=outputs, name="whole_loop")


@built_once
def full_closed_loop(lm, dt=0):
    """The whole loop (discrete at lm.h if ``dt``): see :func:`full_loop`."""
    loop = full_loop(lm)
    return loop.system(lm.h) if dt else loop.continuous


@built_once
def full_loop_gain(lm, j, dt=0, aux_path=True):
    """Loop gain of channel j at the plant input with the kinematic loop and the other channel closed.

    In nominal acceleration units: the plant input q_j = (Mbar_n^-1 tau)_j is the input, -q_c,j the
    output, q_k = q_c,k for the other channel. That is what an injection on channel j measures
    as -Q_c,j / Q_j. ``aux_path`` as for :func:`channel_loop_gain`.
    """
    connections = [[f"controller.{y}", f"plant.{y}"] for y in ERROR_STATES]
    for wheel in WHEELS:
        connections.append([f"plant.tau_{wheel}", f"actuator.tau_{wheel}"])
        source = f"actuator.tau_applied_{wheel}" if aux_path else f"controller.tau_c_{wheel}"
        connections.append([f"controller.tau_applied_{wheel}", source])
    loop = _loop(lm, connections=connections, inplist=[f"actuator.inj_{w}" for w in WHEELS],
                 outlist=[f"-controller.tau_c_{w}" for w in WHEELS], inputs=[f"tau_{w}" for w in WHEELS],
                 outputs=[f"-tau_c_{w}" for w in WHEELS], check_unused=False, name="L_tau")
    sys = channel_transform(loop.system(lm.h) if dt else loop.continuous, lm)  # q -> -q_c, both channels cut
    A, B, C, D = (np.array(m, dtype=float) for m in (sys.A, sys.B, sys.C, sys.D))
    k = 1 - j
    # close channel k: q_k = q_c,k = -y_k = -(C_k x + D_kj q_j + D_kk q_k)
    g = 1.0 / (1.0 + D[k, k])
    Ck, Dkj = -g * C[k], -g * D[k, j]
    A2 = A + np.outer(B[:, k], Ck)
    B2 = (B[:, j] + B[:, k] * Dkj).reshape(-1, 1)
    C2 = (C[j] + D[j, k] * Ck).reshape(1, -1)
    D2 = np.array([[D[j, j] + D[j, k] * Dkj]])
    return ct.ss(A2, B2, C2, D2, dt=sys.dt, inputs=["q"], outputs=["-q_c"], name=f"L_full_{CHANNELS[j]}")


@built_once
def full_largest_stable_step(lm, h_lo=1e-4, h_hi=1.0):
    """Largest sample time at which the whole discrete loop is stable, by a log scan and bisection."""
    return stable_step(full_loop(lm), h_lo, h_hi, n=30, xtol=1e-9)
