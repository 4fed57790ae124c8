"""Linear models of the velocity loop: plant (5) + integral sliding mode law + observer + auxiliary system.

The kinematic law (13)-(14) is the outer loop; here it is opened: the virtual velocities
nu_r and their rates nu_r' are exogenous inputs. The operating point is a steady state of a
scenario's reference (default: the paper circle, nu = (v_d, w_d)), s = 0, actuator not
saturated. Derivations: docs/linear-analysis.md.

Signals (python-control names; the project's FMU names in brackets)::

    plant       in  tau_right, tau_left [tau.*], dist_right, dist_left (tau_d of (5))
                out v, w [velocity.*]
    actuator    in  tau_c_right, tau_c_left, inj_right, inj_left (the test injection on the wire)
                out tau_right, tau_left = tau_c + inj, and the same as tau_applied_right, tau_applied_left
    controller  in  v, w, r_v, r_w [virtual.*], rdot_v, rdot_w, tau_applied_right, tau_applied_left
                out tau_c_right, tau_c_left [tau.* of the controller]

Per channel j, in "nominal acceleration units" q = Mbar_n^-1 tau (Mbar_n, Vbar_n nominal;
g_j, f_j the true plant's gain and friction in these units)::

    e = nu - r,  s = e + c z,  z' = e                           (26), e(0) offset dropped
    q_c = r' - c e - K s + Ks eps + fn nu + dhat,   K = lambda1 k sech^2(k s_op) + lambda2
    nu' = g (q - dist) - f nu
    dhat' = -L s                                                 (33), dhat = Mbar_n^-1 tau_hat
    eps' = -K_eps eps + (q_applied - q_c)                        (35), zero input when unsaturated

The sampled controller advances z and tau_hat by forward Euler and eps by the exact
zero-order-hold exponential, with the signals of the previous sample (PaperLaw._advance);
the plant is the exact ZOH discretisation. The discrete models reproduce that.
"""

import dataclasses
import functools
import math

import numpy as np
from scipy import optimize

from wmr_ismc.controller import make_controller
from wmr_ismc.controller.nominal_model import NominalModel
from wmr_ismc.controller.parameters import KINEMATIC_LAWS, LAW_GAINS, velocity_gains
from wmr_ismc.plant.dynamics import Coefficients, derivatives

from ..config import scenario as scenarios

CHANNELS = ("v", "w")
WHEELS = ("right", "left")
PLANT_INPUTS = ("tau_right", "tau_left", "dist_right", "dist_left")
PLANT_OUTPUTS = ("v", "w")
CONTROLLER_INPUTS = ("v", "w", "r_v", "r_w", "rdot_v", "rdot_w", "tau_applied_right", "tau_applied_left")
CONTROLLER_OUTPUTS = ("tau_c_right", "tau_c_left")
LOOP_INPUTS = ("r_v", "r_w", "rdot_v", "rdot_w", "dist_right", "dist_left", "inj_right", "inj_left")
LOOP_OUTPUTS = ("v", "w", "tau_c_right", "tau_c_left", "tau_right", "tau_left")
CHANNEL_INPUTS = ("r", "rdot", "dist", "inj")
CHANNEL_OUTPUTS = ("nu", "e", "s", "q_c", "q")

# Margin floors that the step-size sweep asks for (stated in docs/linear-analysis.md).
FLOOR_PM_DEG = 30.0
FLOOR_MS = 2.0


@dataclasses.dataclass(frozen=True, eq=False)
class LoopModel:
    """Everything the linear velocity loop depends on, read from a scenario.

    Matrices are 2x2 in wheel coordinates (right, left) x (v, w); gains are per channel (v, w). Compared and
    hashed by identity, so that each loop model's models are built once (:func:`built_once`).
    """

    scenario: str
    h: float  # controller sample time = communication step (s)
    c: tuple  # integral weights c_v, c_w (1/s)
    lambda1: float
    lambda2: float
    k_tanh: float
    gain: tuple  # observer gains L_v, L_w (1/s2)
    k_eps: float
    k_s: float
    use_observer: bool
    use_aux: bool
    m_nominal: np.ndarray  # Mbar of the controller's model
    v_nominal: np.ndarray  # Vbar of the controller's model
    a_plant: np.ndarray  # d nu'/d nu of the true plant = -Mbar_t^-1 Vbar_t
    b_plant: np.ndarray  # d nu'/d tau of the true plant = Mbar_t^-1
    nu_op: tuple  # operating point (v_d, w_d)
    s_op: tuple  # sliding variables at the operating point (0 unless the observer is off and there is bias)
    tau_op: tuple  # applied torque at the operating point (N.m)
    tau_max: float
    # the auxiliary system measures the plant's applied torque (aux.applied_torque = 'input'); with its own
    # saturation model ('model') it sees sat(tau_c) = tau_c near the operating point, so a torque injected
    # at the plant input does not reach it and its state only decays (pole -K_eps, not excited)
    aux_sees_applied: bool = True
    controller_params: dict = dataclasses.field(repr=False, compare=False, default=None)
    plant_params: dict = dataclasses.field(repr=False, compare=False, default=None)

    @property
    def k_lin(self):
        """K_j = lambda1 k sech^2(k s_op,j) + lambda2: the reaching law linearised at the operating point."""
        return tuple(self.lambda1 * self.k_tanh / math.cosh(self.k_tanh * s) ** 2 + self.lambda2 for s in self.s_op)

    def replace(self, **changes):
        """A copy with fields changed (gain sweeps); the operating point is kept."""
        return dataclasses.replace(self, **changes)

    def velocity_key(self):
        """The velocity loop's parameters as a hashable key: equal for two loop models whose velocity loops are the
        same (those of two kinematic laws at one operating point), whatever their kinematic gains."""
        return tuple((f.name, tuple(map(tuple, value)) if isinstance(value, np.ndarray) else value)
                     for f in dataclasses.fields(self) if f.compare for value in (getattr(self, f.name),))


def _matrix_of(linear_map, n_in=2):
    """Columns of a linear map R^n -> R^2 given as a function of n scalars."""
    cols = []
    for i in range(n_in):
        unit = [0.0] * n_in
        unit[i] = 1.0
        cols.append(linear_map(*unit))
    return np.array(cols, dtype=float).T


def built_once(builder):
    """A model builder ``builder(lm, *args)`` (args hashable) that builds each model once: the first call for a
    loop model and arguments builds it, every later one (the figures of merit, the checks, the figures of one
    analysis) gets the same object, which nobody changes. A changed copy (``lm.replace(...)``: another step, a
    gain of a sweep) is another loop model, with models of its own."""
    return functools.lru_cache(maxsize=256)(builder)


def loop_model(scenario="paper-circle", step=None, controller=None, plant=None):
    """The :class:`LoopModel` of a scenario's velocity loop at its steady state.

    Parameters
    ----------
    scenario : str or cosim.config.scenario.Scenario
    step : float, optional
        Sample time h in s; default the scenario's communication step.
    controller, plant : dict, optional
        Parameter overrides applied to the scenario.

    Raises
    ------
    ValueError
        If the law is not the paper's or the operating point saturates the actuator.
    """
    sc = scenario if isinstance(scenario, scenarios.Scenario) else scenarios.load(scenario)
    sc = sc.replace(step=step, controller=controller, plant=plant)
    p, q = sc.controller, sc.plant
    if p["law"] not in KINEMATIC_LAWS:
        raise ValueError(f"linear analysis is of the kinematic laws ({', '.join(KINEMATIC_LAWS)}), but scenario "
                         f"{sc.name!r} uses law = {p['law']!r}; pass controller={{'law': 'damped'}} (`--controller "
                         "damped`) to analyse the default law on its reference")
    model = NominalModel.from_parameters(p)
    m_n = _matrix_of(model.torque)
    v_n = _matrix_of(model.friction)
    coeff = Coefficients({**q, "disturbance.torque_scale": 0.0, "disturbance.force_scale": 0.0})
    # The plant's own right-hand side is linear in (nu, tau): its columns are the matrices.
    rate = lambda v, w, tr, tl: np.array(derivatives(0.0, 0.0, v, w, tr, tl, coeff)[3:])  # noqa: E731
    a_p = _matrix_of(lambda v, w: rate(v, w, 0.0, 0.0))
    b_p = _matrix_of(lambda tr, tl: rate(0.0, 0.0, tr, tl))
    ctrl = make_controller(p)
    ref = ctrl.trajectory.sample(0.0)
    nu_op = np.array([ref[3], ref[4]])
    # Steady state: the plant needs Vbar_t nu; the law supplies Vbar_n nu + tau_hat (+ Mbar a from s).
    tau_op = -np.linalg.solve(b_p, a_p @ nu_op) + 0.0  # + 0.0: no negative zero in the report
    bias = tau_op - v_n @ nu_op  # torque the law must add beyond its friction model
    # the velocity loop the law runs: the damped law's placed at damped.velocity_rate, else gain.*, observer.gain_*
    c_v, c_w, lambda1, lambda2, k_tanh, l_v, l_w = velocity_gains(p)
    s_op = [0.0, 0.0]
    if not p["switch.observer"]:
        # no estimate: -lambda1 tanh(k s) - lambda2 s must supply the bias acceleration
        acc = np.linalg.solve(m_n, bias)
        for j in range(2):
            f = lambda s, a=acc[j]: -lambda1 * math.tanh(k_tanh * s) - lambda2 * s - a  # noqa: E731
            s_op[j] = optimize.brentq(f, -1e3, 1e3) if acc[j] != 0.0 else 0.0
    limit = min(q["limit.tau_max"], p["limit.tau_max"])
    if np.any(np.abs(tau_op) >= limit):
        raise ValueError(f"operating point of {sc.name!r} saturates the actuator: its steady state on the reference "
                         f"(v, w) = ({nu_op[0]:.4g} m/s, {nu_op[1]:.4g} rad/s) needs the wheel torques "
                         f"({tau_op[0]:.4g}, {tau_op[1]:.4g}) N.m against the limit {limit:.4g} N.m, and the linear "
                         "model is of the unsaturated loop; lower the reference's speed or turn rate (trajectory.*), "
                         "or raise limit.tau_max (plant and controller) above the friction torque")
    return LoopModel(
        scenario=sc.name, h=sc.step, c=(c_v, c_w), lambda1=lambda1, lambda2=lambda2, k_tanh=k_tanh, gain=(l_v, l_w),
        k_eps=p["aux.k_eps"], k_s=p["aux.k_s"], use_observer=bool(p["switch.observer"]),
        use_aux=bool(p["switch.aux"]), aux_sees_applied=p["aux.applied_torque"] == "input", m_nominal=m_n, v_nominal=v_n, a_plant=a_p, b_plant=b_p,
        nu_op=tuple(nu_op), s_op=tuple(s_op), tau_op=tuple(tau_op), tau_max=q["limit.tau_max"],
        controller_params=dict(p), plant_params=dict(q))


def frozen_reference(sc):
    """``sc`` itself if its reference has constant (v_d, w_d); otherwise ``sc`` on the circle (or line) of the
    frozen point (v_d, w_d) whose kinematic modes are the slowest, and that point.

    The error dynamics of a reference whose (v_d, w_d) change are time-varying; linearised at a frozen point
    they are those of the constant-curvature reference with the same (v_d, w_d), so the analysis, and its
    checks through the FMUs, use that reference (an indication for the varying one, not a proof).

    Returns
    -------
    (Scenario, dict or None)
        The scenario to analyse and, for a frozen point, {"v_d", "w_d", "kind"}.
    """
    from .kinematic_modes import modes_of  # the frozen point with the slowest modes, as the report lists them

    modes = modes_of(sc.controller, sc.stop_time)
    if not modes["frozen"]:
        return sc, None
    v_d, w_d = modes["v_d"], modes["w_d"]
    if abs(w_d) < 1e-9:
        trajectory = {"trajectory.kind": "line", "trajectory.speed": v_d, "trajectory.heading": 0.0}
    else:
        trajectory = {"trajectory.kind": "circle", "trajectory.radius": v_d / abs(w_d), "trajectory.rate": w_d,
                      "trajectory.phase": 0.0}
    trajectory.update({"trajectory.x0": 0.0, "trajectory.y0": 0.0})
    kept = {name: sc.controller[name] for law in KINEMATIC_LAWS for name in LAW_GAINS[law]}  # the gains it runs
    frozen = {"v_d": v_d, "w_d": w_d, "kind": trajectory["trajectory.kind"]}
    return sc.replace(controller={**trajectory, **kept}), frozen
