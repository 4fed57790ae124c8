"""A loop wired once by name and sampled at any step with numpy: the fast path of the step-size scans.

python-control's ``interconnect`` defines a loop from its components' named signals; it is the
model's definition and is called once per loop (:class:`SampledLoop`). The discrete loop at a
sample time h is then the same wiring closed over the discretised components: the plant by
zero-order hold (:func:`zoh`, the computation of ``control.c2d(..., "zoh")``), the controller by
its own update rules (:func:`sampled`). Closing a wiring is plain linear algebra
(:func:`close`), so a scan over h (the largest stable step, the floors, the gain sweeps) does not
rebuild the interconnection at every h. tests/cosim/test_linear.py checks the result against
``interconnect`` of the discretised components to round-off.
"""

import math

import control as ct
import numpy as np
from scipy import linalg


def zoh(A, B, h):
    """(Ad, Bd) of x' = A x + B u with u held over [0, h]: the exponential of [[A, B], [0, 0]] h."""
    n, m = B.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n], block[:n, n:] = A, B
    e = linalg.expm(block * h)
    return e[:n, :n], e[:n, n:]


def sampled(A, B, h, decays):
    """(Ad, Bd) of a linear controller advanced by the sampled controller's update rules.

    A state with a decay rate a in ``decays`` ({state index: a}; rate -a x + w, w a function of the
    held signals) takes the exact zero-order-hold step x+ = e^{-a h} x + (1 - e^{-a h})/a w (the
    filters phi and the auxiliary state eps); every other state takes a forward-Euler step (the
    integrals z and tau_hat). The output equation is unchanged: the law is evaluated at the sample.
    """
    n = A.shape[0]
    Ad, Bd = np.eye(n) + h * A, h * B
    for i, a in decays.items():
        alpha = math.exp(-a * h)
        beta = (1.0 - alpha) / a
        row = A[i].copy()
        row[i] += a
        Ad[i] = beta * row
        Ad[i, i] += alpha
        Bd[i] = beta * B[i]
    return Ad, Bd


def close(wired, parts):
    """(A, B, C, D) of an interconnection ``wired`` (from control.interconnect) with its components'
    matrices replaced by ``parts`` [(A, B, C, D), ...] (the same signals, in the order of wired.syslist).

    The components' inputs are u = M y + N v (M, N the connection and input maps, v the loop's
    inputs), their outputs y = C x + D u, the loop's outputs Py y + Pu u (the output map, which may
    pick inputs too): u = (I - M D)^-1 (M C x + N v).
    """
    A, B, C, D = (_block_diagonal([p[k] for p in parts]) for k in range(4))
    M, N = wired.connect_map, wired.input_map
    Py, Pu = wired.output_map[:, :M.shape[1]], wired.output_map[:, M.shape[1]:]
    W = np.linalg.inv(np.eye(M.shape[0]) - M @ D)
    Ux, Uv = W @ M @ C, W @ N  # u = Ux x + Uv v
    return A + B @ Ux, B @ Uv, Py @ (C + D @ Ux) + Pu @ Ux, Py @ D @ Uv + Pu @ Uv


def _block_diagonal(blocks):
    """Block-diagonal matrix of 2-D blocks, empty ones (no states) included with their shapes."""
    out = np.zeros((sum(b.shape[0] for b in blocks), sum(b.shape[1] for b in blocks)))
    i = j = 0
    for b in blocks:
        out[i:i + b.shape[0], j:j + b.shape[1]] = b
        i, j = i + b.shape[0], j + b.shape[1]
    return out


def matrices(sys):
    return tuple(np.array(m, dtype=float) for m in (sys.A, sys.B, sys.C, sys.D))


class SampledLoop:
    """A loop of (actuator, plant, controller), wired once by name; its discrete form at any sample time.

    Parameters
    ----------
    actuator, plant, controller : control.StateSpace
        Continuous components (the actuator static).
    decays : dict
        {controller state index: decay rate} of the states with an exact exponential update (:func:`sampled`).
    **wiring
        Arguments of control.interconnect (connections, inplist, outlist, inputs, outputs, ...).
    """

    def __init__(self, actuator, plant, controller, decays, **wiring):
        self.continuous = ct.interconnect([actuator, plant, controller], **wiring)
        self._parts = [matrices(s) for s in (actuator, plant, controller)]
        self._decays = decays

    def matrices(self, h):
        """(A, B, C, D) of the discrete loop at sample time h."""
        act, (Ap, Bp, Cp, Dp), (Ac, Bc, Cc, Dc) = self._parts
        return close(self.continuous, [act, (*zoh(Ap, Bp, h), Cp, Dp), (*sampled(Ac, Bc, h, self._decays), Cc, Dc)])

    def system(self, h):
        """The discrete loop at sample time h as a control.StateSpace with the loop's signal names."""
        c = self.continuous
        return ct.ss(*self.matrices(h), dt=h, inputs=c.input_labels, outputs=c.output_labels, states=c.state_labels,
                     name=c.name)

    def spectral_radius(self, h):
        """Largest |z| of the discrete loop at sample time h."""
        return float(np.abs(np.linalg.eigvals(self.matrices(h)[0])).max())
