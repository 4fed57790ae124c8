"""Kinematic modes: the kinematic law (13)-(14) linearised with the velocity loop ideal.

Along a reference of constant (v_d, w_d), with nu = nu_r (ideal velocity tracking), the error
dynamics (12) and the filters (14) linearised at zero error are, in the state
(x_e, y_e, theta_e, phi1, phi2)::

    x_e'     =  w_d y_e - phi1
    y_e'     = -w_d x_e + v_d theta_e
    theta_e' = -phi2 - sigma3 v_d y_e
    phi1'    = -phi1 + sigma1 x_e
    phi2'    = -phi2 + (sigma2 / 2) theta_e

(Gamma = 1, g = y_e, sin(theta_e/2) = theta_e/2 to first order). With filters of rates beta1,
beta2 (the damped law; the paper's have unit rate) the phi rows are multiplied by beta_i, and the
trace is -(beta1 + beta2) whatever the gains: the five modes' decay rates sum to it, so the
slowest decays at most at (beta1 + beta2)/5 (:func:`decay_bound`; 0.4 1/s for the paper's law). With w_d = 0 the loop splits into
s^2 + s + sigma1 (along the path) and s^3 + s^2 + (sigma2/2 + sigma3 v_d^2) s + sigma3 v_d^2
(across it). These are the slow modes of the whole loop (whole_loop.full_closed_loop): the velocity
loop is 20-100 times faster, and the two agree to 1e-5 on paper-circle (tests/cosim/test_kinematic_modes.py).
For a reference whose (v_d, w_d) change (figure-eight, CSV) the modes are evaluated frozen at
reference samples: an indication, not a stability proof.
"""

import math

import numpy as np

from wmr_ismc.controller import trajectories
from wmr_ismc.controller.kinematic import filter_sigmas
from wmr_ismc.controller.parameters import kinematic_gains

STATES = ("xe", "ye", "the", "phi1", "phi2")


def decay_bound(rates=(1.0, 1.0)):
    """The fastest decay the slowest mode can have: minus the trace over the number of modes (1/s)."""
    return (rates[0] + rates[1]) / len(STATES)


def kinematic_matrix(sigma1, sigma2, sigma3, v_d, w_d, rates=(1.0, 1.0)):
    """A of the linearised kinematic loop in the state :data:`STATES`, filters of rates (beta1, beta2)."""
    beta1, beta2 = rates
    return np.array([[0.0, w_d, 0.0, -1.0, 0.0],
                     [-w_d, 0.0, v_d, 0.0, 0.0],
                     [0.0, -sigma3 * v_d, 0.0, 0.0, -1.0],
                     [beta1 * sigma1, 0.0, 0.0, -beta1, 0.0],
                     [0.0, 0.0, beta2 * 0.5 * sigma2, 0.0, -beta2]])


def kinematic_modes(k1, k2, k3, v_d, w_d, rates=(1.0, 1.0)):
    """Eigenvalues of :func:`kinematic_matrix` for the gains (k1, k2, k3), slowest first."""
    poles = np.linalg.eigvals(kinematic_matrix(*filter_sigmas(k1, k2, k3, *rates), v_d, w_d, rates))
    return poles[np.lexsort((poles.imag, -poles.real))]


def damping(pole):
    """Damping ratio -Re p / |p| (1 for a real pole)."""
    return -pole.real / abs(pole) if abs(pole) > 0 else 1.0


def slowest_mode(k1, k2, k3, references, rates=(1.0, 1.0)):
    """The slowest mode over frozen (v_d, w_d) pairs: the pole with the largest real part."""
    return max((kinematic_modes(k1, k2, k3, v, w, rates)[0] for v, w in references), key=lambda p: p.real)


def reference_points(trajectory, t_start, t_end, samples=61):
    """(v_d, w_d) at ``samples`` times of a trajectory where it cruises (the frozen operating points).

    Where a reference stops (and on its ramps to and from a stop) the lateral error has no
    feedback (v_d = 0 in (13)): that zero mode is the robot's, not the gains' (docs/derivation.md).
    """
    rows = trajectories.sample_run(trajectory, t_start, t_end, samples)
    return [tuple(r[3:5]) for r, cruises in zip(rows, trajectories.cruising([r[3] for r in rows])) if cruises]


def modes_of(params, t_end):
    """The kinematic modes of controller parameters ``params`` over a run to ``t_end``: a JSON-ready dict.

    ``modes`` are those of the frozen operating point (v_d, w_d) with the slowest mode (the only
    one for a circle or a line).
    """
    trajectory = trajectories.from_parameters(params)
    t_start = max(0.0, getattr(trajectory, "t_start", 0.0))
    points = reference_points(trajectory, t_start, min(t_end, getattr(trajectory, "t_end", math.inf)))
    k1, k2, k3, beta1, beta2 = kinematic_gains(params)
    gains, rates = (k1, k2, k3), (beta1, beta2)
    v_d, w_d = max(points, key=lambda point: kinematic_modes(*gains, *point, rates)[0].real)
    spread = np.ptp(np.array(points), axis=0).max()
    return {"v_d": float(v_d), "w_d": float(w_d), "frozen": bool(spread > 1e-9), "decay_bound": decay_bound(rates),
            "trace": float(np.trace(kinematic_matrix(*filter_sigmas(*gains, *rates), v_d, w_d, rates))),
            "modes": mode_rows(kinematic_modes(*gains, v_d, w_d, rates))}


def mode_rows(poles):
    """Modes as dicts (real, imag, frequency, damping, time constant); one row per conjugate pair."""
    rows = []
    for p in poles:
        if p.imag < -1e-12:
            continue
        rows.append({"real": float(p.real), "imag": float(abs(p.imag)), "frequency_radps": float(abs(p)),
                     "damping": float(damping(p)), "time_constant_s": float(-1.0 / p.real) if p.real < 0 else math.inf})
    return rows
