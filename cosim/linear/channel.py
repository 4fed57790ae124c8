"""Hand-built state-space models of one velocity channel (v or w): closed loop and loop gain, continuous or sampled."""

import math

import control as ct
import numpy as np

from .loop import CHANNEL_INPUTS, CHANNEL_OUTPUTS, CHANNELS, built_once


def channel_coefficients(lm, j):
    """(g, f, fn): plant gain, true and nominal friction of channel j in nominal acceleration units.

    Raises
    ------
    ValueError
        If the channels are coupled (the true and nominal r or b differ), so no per-channel model exists.
    """
    g = lm.b_plant @ lm.m_nominal
    f = -lm.a_plant
    fn = np.linalg.solve(lm.m_nominal, lm.v_nominal)
    for name, mat in (("Mbar_t^-1 Mbar_n", g), ("Mbar_t^-1 Vbar_t", f), ("Mbar_n^-1 Vbar_n", fn)):
        off = abs(mat[0, 1]) + abs(mat[1, 0])
        if off > 1e-12 * max(1.0, np.abs(mat).max()):
            raise ValueError(f"channels are coupled: {name} has off-diagonal entries {mat[0, 1]:.3g}, {mat[1, 0]:.3g}"
                             " (true and nominal wheel radius or half track differ); use the MIMO model")
    return g[j, j], f[j, j], fn[j, j]


def _channel_rows(lm, j):
    """Rows of the continuous per-channel equations: state names and the law's linear coefficients."""
    c, K = lm.c[j], lm.k_lin[j]
    states = ["nu", "z"] + (["dhat"] if lm.use_observer else []) + (["eps"] if lm.use_aux else [])
    return states, c, K


@built_once
def channel_closed_loop(lm, j, dt=0):
    """Hand-built closed loop of channel j: inputs r, rdot, dist, inj; outputs nu, e, s, q_c, q.

    Parameters
    ----------
    lm : LoopModel
    j : int
        0 for v, 1 for w.
    dt : 0 or True or float
        0: continuous; otherwise the discrete loop at the sample time lm.h.
    """
    g, f, fn = channel_coefficients(lm, j)
    states, c, K = _channel_rows(lm, j)
    n = len(states)
    ix = {name: i for i, name in enumerate(states)}
    ks = lm.k_s if lm.use_aux else 0.0
    # q_c = Cq x + Dq u with u = (r, rdot, dist, inj)
    Cq = np.zeros(n)
    Cq[ix["nu"]] = -c - K + fn
    Cq[ix["z"]] = -K * c
    if "dhat" in ix:
        Cq[ix["dhat"]] = 1.0
    if "eps" in ix:
        Cq[ix["eps"]] = ks
    Dq = np.array([c + K, 1.0, 0.0, 0.0])
    Ce = np.zeros(n)
    Ce[ix["nu"]] = 1.0
    De = np.array([-1.0, 0.0, 0.0, 0.0])
    Cs = Ce.copy()
    Cs[ix["z"]] = c
    Ds = De.copy()
    Dinj = np.array([0.0, 0.0, 0.0, 1.0])
    Ddist = np.array([0.0, 0.0, 1.0, 0.0])
    A = np.zeros((n, n))
    B = np.zeros((n, 4))
    # plant rate g (q_c + inj - dist) - f nu, and the controller's rates
    A[ix["nu"]] = g * Cq
    A[ix["nu"], ix["nu"]] -= f
    B[ix["nu"]] = g * (Dq + Dinj - Ddist)
    A[ix["z"]], B[ix["z"]] = Ce, De
    if "dhat" in ix:
        A[ix["dhat"]], B[ix["dhat"]] = -lm.gain[j] * Cs, -lm.gain[j] * Ds
    if "eps" in ix:
        # applied minus commanded = the injection (measured by tau_applied; not seen by the
        # controller's own saturation model); decay K_eps
        A[ix["eps"], ix["eps"]] = -lm.k_eps
        B[ix["eps"]] = Dinj if lm.aux_sees_applied else 0.0
    if dt:
        Ad, Bd = np.eye(n), np.zeros((n, 4))
        h = lm.h
        # plant: exact ZOH of nu' = -f nu + g (input held)
        phi = math.exp(-f * h)
        gamma = h if f == 0.0 else (1.0 - phi) / f
        Ad[ix["nu"]] = gamma * A[ix["nu"]]
        Ad[ix["nu"], ix["nu"]] = phi + gamma * (A[ix["nu"], ix["nu"]] + f)
        Bd[ix["nu"]] = gamma * B[ix["nu"]]
        # controller integrals: forward Euler
        for name in ("z", "dhat"):
            if name in ix:
                Ad[ix[name]] += h * A[ix[name]]
                Bd[ix[name]] = h * B[ix[name]]
        if "eps" in ix:
            alpha = math.exp(-lm.k_eps * h)
            Ad[ix["eps"], ix["eps"]] = alpha
            Bd[ix["eps"]] = (1.0 - alpha) / lm.k_eps * B[ix["eps"]]
        A, B = Ad, Bd
    C = np.vstack([Ce + 0.0, Ce, Cs, Cq, Cq])
    C[0] = 0.0
    C[0, ix["nu"]] = 1.0
    D = np.vstack([np.zeros(4), De, Ds, Dq, Dq + Dinj])
    name = f"channel_{CHANNELS[j]}"
    return ct.ss(A, B, C, D, dt=(lm.h if dt else 0), inputs=list(CHANNEL_INPUTS), outputs=list(CHANNEL_OUTPUTS),
                 states=states, name=name)


@built_once
def channel_loop_gain(lm, j, dt=0, aux_path=True):
    """Hand-built loop gain of channel j broken at the plant input: L = -(q -> q_c).

    Parameters
    ----------
    aux_path : bool
        True: the controller's tau_applied input sees the plant's torque (as wired), so a
        difference between applied and commanded torque drives the auxiliary state.
        False: it sees the command (a gain error inside the plant, e.g. a wrong mass).
    """
    g, f, fn = channel_coefficients(lm, j)
    cl = channel_closed_loop(lm, j, dt=dt)
    # Open the loop: the plant input q becomes the input, q_c the output. Rebuild from the
    # closed-loop matrices by removing the q_c -> q feedback (rows of nu and eps).
    states = cl.state_labels
    ix = {name: i for i, name in enumerate(states)}
    A = np.array(cl.A)
    Cq = np.array(cl.C)[3]
    n = len(states)
    Bq = np.zeros((n, 1))
    if dt:
        h = lm.h
        phi = math.exp(-f * h)
        gamma = h if f == 0.0 else (1.0 - phi) / f
        A[ix["nu"]] = 0.0
        A[ix["nu"], ix["nu"]] = phi
        Bq[ix["nu"], 0] = gamma * g
        if "eps" in ix:
            beta = (1.0 - math.exp(-lm.k_eps * h)) / lm.k_eps
            if aux_path and lm.aux_sees_applied:
                A[ix["eps"]] -= beta * Cq
                Bq[ix["eps"], 0] = beta
    else:
        A[ix["nu"]] = 0.0
        A[ix["nu"], ix["nu"]] = -f
        Bq[ix["nu"], 0] = g
        if "eps" in ix and aux_path and lm.aux_sees_applied:
            A[ix["eps"]] -= Cq
            Bq[ix["eps"], 0] = 1.0
    return ct.ss(A, Bq, -Cq.reshape(1, -1), [[0.0]], dt=(lm.h if dt else 0), inputs=["q"], outputs=["-q_c"],
                 states=list(states), name=f"L_{CHANNELS[j]}")
