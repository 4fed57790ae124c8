"""MIMO models of the two-wheel velocity loop, built from named signals with control.interconnect."""

import control as ct
import numpy as np

from .loop import (
    CHANNELS,
    CONTROLLER_INPUTS,
    CONTROLLER_OUTPUTS,
    LOOP_INPUTS,
    LOOP_OUTPUTS,
    PLANT_INPUTS,
    PLANT_OUTPUTS,
    WHEELS,
    built_once,
)
from .sampled import SampledLoop


def plant_ss(lm):
    """Continuous linear plant (5): nu' = A nu + B (tau - tau_d)."""
    B = np.hstack([lm.b_plant, -lm.b_plant])
    return ct.ss(lm.a_plant, B, np.eye(2), np.zeros((2, 4)), inputs=list(PLANT_INPUTS), outputs=list(PLANT_OUTPUTS),
                 states=["v", "w"], name="plant")


def actuator_ss():
    """The plant input, unsaturated: tau = tau_c + inj, reported back as tau_applied.

    It stands for the plant FMU's input and its tau_applied output (saturation (34) is the
    identity at the operating point), with the test injection added on the wire.
    """
    D = np.vstack([np.hstack([np.eye(2), np.eye(2)])] * 2)
    return ct.ss([], np.zeros((0, 4)), np.zeros((4, 0)), D,
                 inputs=["tau_c_right", "tau_c_left", "inj_right", "inj_left"],
                 outputs=["tau_right", "tau_left", "tau_applied_right", "tau_applied_left"], name="actuator")


def _controller_blocks(lm):
    """The controller's states, two each (channels v, w): the integral z, the estimate tau_hat, the auxiliary eps."""
    return ["z"] + (["tauhat"] if lm.use_observer else []) + (["eps"] if lm.use_aux else [])


def controller_ss(lm):
    """Linearised continuous controller; :func:`controller_decays` and :func:`cosim.linear.sampled.sampled` give
    the sampled controller's update rules."""
    Mn, Vn = lm.m_nominal, lm.v_nominal
    Minv = np.linalg.inv(Mn)
    C = np.diag(lm.c)
    K = np.diag(lm.k_lin)
    L = np.diag(lm.gain)
    I2, Z2 = np.eye(2), np.zeros((2, 2))
    blocks = _controller_blocks(lm)
    col = {b: slice(2 * i, 2 * i + 2) for i, b in enumerate(blocks)}
    n = 2 * len(blocks)
    # tau_c = Cc x + Dc y,  y = (nu, r, rdot, tau_applied)
    Cc = np.zeros((2, n))
    Cc[:, col["z"]] = -Mn @ K @ C
    if "tauhat" in col:
        Cc[:, col["tauhat"]] = I2
    if "eps" in col:
        Cc[:, col["eps"]] = lm.k_s * Mn
    Dc = np.hstack([-Mn @ (C + K) + Vn, Mn @ (C + K), Mn, Z2])
    Sx = np.zeros((2, n))
    Sx[:, col["z"]] = C
    Sy = np.hstack([I2, -I2, Z2, Z2])  # s = Sx x + Sy y, and e = Sy y
    A = np.zeros((n, n))
    B = np.zeros((n, 8))
    B[col["z"]] = Sy  # z' = e
    if "tauhat" in col:
        A[col["tauhat"]] = -Mn @ L @ Sx  # tau_hat' = -Mbar L s
        B[col["tauhat"]] = -Mn @ L @ Sy
    if "eps" in col:
        # the auxiliary input Mbar^-1 (tau_applied - tau_c); zero where the controller models the
        # saturation itself (aux.applied_torque = 'model': tau_applied = tau_c below the limit)
        w_x = -Minv @ Cc if lm.aux_sees_applied else np.zeros((2, n))
        w_y = Minv @ (np.hstack([Z2, Z2, Z2, I2]) - Dc) if lm.aux_sees_applied else np.zeros((2, 8))
        A[col["eps"]] = w_x
        A[col["eps"], col["eps"]] += -lm.k_eps * I2
        B[col["eps"]] = w_y
    states = [f"{b}_{ch}" for b in blocks for ch in CHANNELS]
    return ct.ss(A, B, Cc, Dc, inputs=list(CONTROLLER_INPUTS),
                 outputs=list(CONTROLLER_OUTPUTS), states=states, name="controller")


def controller_decays(lm):
    """{state index: rate} of the controller states with an exact exponential update (the ZOH exponential of
    controller.dynamic.auxiliary_step): eps, at K_eps; z and tau_hat take forward-Euler steps (PaperLaw._advance)."""
    blocks = _controller_blocks(lm)
    if "eps" not in blocks:
        return {}
    first = 2 * blocks.index("eps")
    return {first: lm.k_eps, first + 1: lm.k_eps}


def _loop(lm, **wiring):
    """The continuous components wired by name, sampled at any step (:class:`SampledLoop`)."""
    return SampledLoop(actuator_ss(), plant_ss(lm), controller_ss(lm), controller_decays(lm), **wiring)


@built_once
def velocity_loop(lm):
    """The closed velocity loop from named signals (inputs LOOP_INPUTS, outputs LOOP_OUTPUTS), wired once:
    ``.continuous``, and the discrete loop at any sample time (``.system(h)``, ``.spectral_radius(h)``)."""
    return _loop(lm, inplist=list(LOOP_INPUTS), outlist=list(LOOP_OUTPUTS), inputs=list(LOOP_INPUTS),
                 outputs=list(LOOP_OUTPUTS), name="velocity_loop")


@built_once
def mimo_closed_loop(lm, dt=0):
    """Closed velocity loop from named signals: inputs LOOP_INPUTS, outputs LOOP_OUTPUTS (discrete at lm.h if dt)."""
    loop = velocity_loop(lm)
    return loop.system(lm.h) if dt else loop.continuous


@built_once
def mimo_loop_gain(lm, dt=0, aux_path=True, broken=WHEELS):
    """Loop gain broken at the plant input tau: L = -(tau -> tau_c) over the broken wheels.

    Parameters
    ----------
    broken : sequence of {'right', 'left'}
        Wheels whose input is cut (the cut wheel's tau is the input); the others stay closed.
    aux_path : bool
        See :func:`channel_loop_gain`.
    """
    connections = [[f"controller.{y}", f"plant.{y}"] for y in ("v", "w")]
    for wheel in WHEELS:
        connections.append([f"plant.tau_{wheel}", f"actuator.tau_{wheel}"])
        source = f"actuator.tau_applied_{wheel}" if aux_path else f"controller.tau_c_{wheel}"
        connections.append([f"controller.tau_applied_{wheel}", source])
        if wheel not in broken:
            connections.append([f"actuator.tau_c_{wheel}", f"controller.tau_c_{wheel}"])
    loop = _loop(lm, connections=connections, inplist=[f"actuator.inj_{w}" for w in broken],
                 outlist=[f"-controller.tau_c_{w}" for w in broken], inputs=[f"tau_{w}" for w in broken],
                 outputs=[f"-tau_c_{w}" for w in broken], check_unused=False, name="L_tau")
    return loop.system(lm.h) if dt else loop.continuous


def channel_transform(sys_2x2, lm):
    """Mbar_n^-1 G Mbar_n: a 2x2 system at the plant input in (v, w) acceleration coordinates."""
    Mn = lm.m_nominal
    return ct.ss([], [], [], np.linalg.inv(Mn), dt=sys_2x2.dt) * sys_2x2 * ct.ss([], [], [], Mn, dt=sys_2x2.dt)
