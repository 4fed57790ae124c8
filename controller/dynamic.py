"""Dynamic law: integral sliding mode (26)-(28), disturbance observer (33), auxiliary
anti-saturation system (35)-(36), all in their corrected forms (docs/derivation.md): the pieces the
paper's law and the damped law share (controller/paper_law.py, controller/damped_law.py).

Per velocity channel j in (v, w), with e_v = nu - nu_r::

    s_j = e_j - e_j(0) + c_j int_0^t e_j dt                    (26): c multiplies the integral; s(0) = 0
    a_j = nu_r,j' - c_j e_j - lambda1 tanh(k s_j) - lambda2 s_j + K_s eps_j
    tau_c = Mbar a + Vbar nu + tau_hat                          (36)
    tau_hat' = -Mbar L s,   L = diag(L_v, L_w)             (33): L = eta (Mbar^T Mbar)^-1 is the paper's eta Mbar^-T
    eps' = -K_eps eps + Mbar^-1 (tau - tau_c)                   (35): eps in velocity units
    sat(tau) = max(-tau_max, min(tau_max, tau))                 (34): the controller's model of the actuators

so that, with tau = tau_c and tau_hat = tau_d, s_j' = -lambda1 tanh(k s_j) - lambda2 s_j.
eps collects the part of the commanded acceleration that the saturated actuator did not
deliver; fed back with K_s > 0 it pulls the command back to the limit (back-calculation).
Standard library only; ``fmu_src/native/controller/dynamic.c`` is its C twin.
"""

from math import tanh


def sliding_variable(e, e0, integral, c):
    """s of (26) for one channel, offset so that s(0) = 0 (no reaching phase)."""
    return e - e0 + c * integral


def reaching_acceleration(e, s, c, lambda1, lambda2, k_tanh):
    """-c e - lambda1 tanh(k s) - lambda2 s: the feedback part of the commanded acceleration."""
    return -c * e - lambda1 * tanh(k_tanh * s) - lambda2 * s


def commanded_torque(e_v, e_w, s_v, s_w, vr_dot, wr_dot, aux_v, aux_w, v, w, tauhat_r, tauhat_l,
                     c_v, c_w, lambda1, lambda2, k_tanh, model):
    """tau_c of (36) as (right, left): Mbar a + Vbar nu + tau_hat, with
    a_j = nu_r,j' - c_j e_j - lambda1 tanh(k s_j) - lambda2 s_j + aux_j (aux_j = K_s eps_j, or 0)."""
    a_v, a_w = commanded_acceleration(e_v, e_w, s_v, s_w, vr_dot, wr_dot, aux_v, aux_w, c_v, c_w, lambda1, lambda2,
                                      k_tanh)
    return torque_for_acceleration(a_v, a_w, v, w, tauhat_r, tauhat_l, model)


def commanded_acceleration(e_v, e_w, s_v, s_w, vr_dot, wr_dot, aux_v, aux_w, c_v, c_w, lambda1, lambda2, k_tanh):
    """(a_v, a_w) of (28)/(36): a_j = nu_r,j' - c_j e_j - lambda1 tanh(k s_j) - lambda2 s_j + aux_j."""
    a_v = vr_dot + reaching_acceleration(e_v, s_v, c_v, lambda1, lambda2, k_tanh) + aux_v
    a_w = wr_dot + reaching_acceleration(e_w, s_w, c_w, lambda1, lambda2, k_tanh) + aux_w
    return a_v, a_w


def torque_for_acceleration(a_v, a_w, v, w, tauhat_r, tauhat_l, model):
    """Mbar a + Vbar nu + tau_hat as (right, left)."""
    tau_r, tau_l = model.torque(a_v, a_w)
    f_r, f_l = model.friction(v, w)
    return tau_r + f_r + tauhat_r, tau_l + f_l + tauhat_l


def observer_rate(s_v, s_w, gain_v, gain_w, model):
    """tau_hat' = -Mbar L s of the disturbance observer (33)."""
    rate_r, rate_l = model.torque(gain_v * s_v, gain_w * s_w)
    return -rate_r, -rate_l


def saturate(tau, tau_max):
    """tau clipped to +-tau_max: the controller's model of the wheel-torque saturation (the plant's (34)), and the
    damped law's bound of the disturbance estimate."""
    return tau_max if tau > tau_max else (-tau_max if tau < -tau_max else tau)


def filter_step(state, target, decay):
    """Exact zero-order-hold step of x' = -(x - target)/T: x+ = decay x + (1 - decay) target, decay = exp(-dt/T)."""
    return decay * state + (1.0 - decay) * target


def auxiliary_step(eps_v, eps_w, tau_applied_r, tau_applied_l, tau_cmd_r, tau_cmd_l, k_eps, decay, model):
    """eps after a step of (35) with the torque deficit tau - tau_c held over it (exact);
    ``decay`` = exp(-k_eps dt)."""
    deficit_v, deficit_w = model.acceleration(tau_applied_r - tau_cmd_r, tau_applied_l - tau_cmd_l)
    return (_flush(filter_step(eps_v, deficit_v / k_eps, decay)),
            _flush(filter_step(eps_w, deficit_w / k_eps, decay)))


def _flush(x):
    # unsaturated, eps decays towards 0 for ever; stop it before it turns subnormal (below
    # 2.2e-308), where every operation on it becomes many times slower
    return x if abs(x) > 1e-300 else 0.0
