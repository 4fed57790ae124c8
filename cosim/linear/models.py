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
zero-order-hold exponential, with the signals of the previous sample (ISMCController._advance);
the plant is the exact ZOH discretisation. The discrete models reproduce that.
"""

import dataclasses
import logging
import math

import control as ct
import numpy as np
from scipy import optimize

from controller import make_controller
from controller.dynamic import commanded_torque, observer_rate, sliding_variable
from controller.kinematic import error_rates, kinematic_law, sigmas
from controller.nominal_model import NominalModel
from plant import Robot
from plant.dynamics import Coefficients, derivatives, saturate

from . import scenario as scenarios

log = logging.getLogger(__name__)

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


@dataclasses.dataclass(frozen=True)
class LoopModel:
    """Everything the linear velocity loop depends on, read from a scenario.

    Matrices are 2x2 in wheel coordinates (right, left) x (v, w); gains are per channel (v, w).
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
    controller_params: dict = dataclasses.field(repr=False, compare=False, default=None)
    plant_params: dict = dataclasses.field(repr=False, compare=False, default=None)

    @property
    def k_lin(self):
        """K_j = lambda1 k sech^2(k s_op,j) + lambda2: the reaching law linearised at the operating point."""
        return tuple(self.lambda1 * self.k_tanh / math.cosh(self.k_tanh * s) ** 2 + self.lambda2 for s in self.s_op)

    def replace(self, **changes):
        """A copy with fields changed (gain sweeps); the operating point is kept."""
        return dataclasses.replace(self, **changes)


def _matrix_of(linear_map, n_in=2):
    """Columns of a linear map R^n -> R^2 given as a function of n scalars."""
    cols = []
    for i in range(n_in):
        unit = [0.0] * n_in
        unit[i] = 1.0
        cols.append(linear_map(*unit))
    return np.array(cols, dtype=float).T


def loop_model(scenario="paper-circle", step=None, controller=None, plant=None):
    """The :class:`LoopModel` of a scenario's velocity loop at its steady state.

    Parameters
    ----------
    scenario : str or cosim.scenario.Scenario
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
    if p["law"] != "paper":
        raise ValueError(f"linear analysis is of the paper's law, but scenario {sc.name!r} uses law = {p['law']!r}")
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
    s_op = [0.0, 0.0]
    if not p["switch.observer"]:
        # no estimate: -lambda1 tanh(k s) - lambda2 s must supply the bias acceleration
        acc = np.linalg.solve(m_n, bias)
        for j in range(2):
            f = lambda s, a=acc[j]: -p["gain.lambda1"] * math.tanh(p["gain.k_tanh"] * s) - p["gain.lambda2"] * s - a  # noqa: E731
            s_op[j] = optimize.brentq(f, -1e3, 1e3) if acc[j] != 0.0 else 0.0
    if np.any(np.abs(tau_op) >= min(q["limit.tau_max"], p["limit.tau_max"])):
        raise ValueError(f"operating point of {sc.name!r} saturates the actuator: tau = {tau_op} N.m")
    return LoopModel(
        scenario=sc.name, h=sc.step, c=(p["gain.c_v"], p["gain.c_w"]), lambda1=p["gain.lambda1"],
        lambda2=p["gain.lambda2"], k_tanh=p["gain.k_tanh"], gain=(p["observer.gain_v"], p["observer.gain_w"]),
        k_eps=p["aux.k_eps"], k_s=p["aux.k_s"], use_observer=bool(p["switch.observer"]),
        use_aux=bool(p["switch.aux"]), m_nominal=m_n, v_nominal=v_n, a_plant=a_p, b_plant=b_p,
        nu_op=tuple(nu_op), s_op=tuple(s_op), tau_op=tuple(tau_op), tau_max=q["limit.tau_max"],
        controller_params=dict(p), plant_params=dict(q))


# ----------------------------------------------------------------------------------------
# Hand-built per-channel models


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
        # applied minus commanded = the injection (measured by tau_applied); decay K_eps
        A[ix["eps"], ix["eps"]] = -lm.k_eps
        B[ix["eps"]] = Dinj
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
            if aux_path:
                A[ix["eps"]] -= beta * Cq
                Bq[ix["eps"], 0] = beta
    else:
        A[ix["nu"]] = 0.0
        A[ix["nu"], ix["nu"]] = -f
        Bq[ix["nu"], 0] = g
        if "eps" in ix and aux_path:
            A[ix["eps"]] -= Cq
            Bq[ix["eps"], 0] = 1.0
    return ct.ss(A, Bq, -Cq.reshape(1, -1), [[0.0]], dt=(lm.h if dt else 0), inputs=["q"], outputs=["-q_c"],
                 states=list(states), name=f"L_{CHANNELS[j]}")


# ----------------------------------------------------------------------------------------
# MIMO models from named signals


def plant_ss(lm):
    """Continuous linear plant (5): nu' = A nu + B (tau - tau_d)."""
    B = np.hstack([lm.b_plant, -lm.b_plant])
    return ct.ss(lm.a_plant, B, np.eye(2), np.zeros((2, 4)), inputs=list(PLANT_INPUTS), outputs=list(PLANT_OUTPUTS),
                 states=["v", "w"], name="plant")


def actuator_ss(dt=0):
    """The plant input, unsaturated: tau = tau_c + inj, reported back as tau_applied.

    It stands for the plant FMU's input and its tau_applied output (saturation (34) is the
    identity at the operating point), with the test injection added on the wire.
    """
    D = np.vstack([np.hstack([np.eye(2), np.eye(2)])] * 2)
    return ct.ss([], np.zeros((0, 4)), np.zeros((4, 0)), D, dt=dt,
                 inputs=["tau_c_right", "tau_c_left", "inj_right", "inj_left"],
                 outputs=["tau_right", "tau_left", "tau_applied_right", "tau_applied_left"], name="actuator")


def controller_ss(lm, dt=0):
    """Linearised controller with the sampled controller's update rules when ``dt`` is true."""
    Mn, Vn = lm.m_nominal, lm.v_nominal
    Minv = np.linalg.inv(Mn)
    C = np.diag(lm.c)
    K = np.diag(lm.k_lin)
    L = np.diag(lm.gain)
    I2, Z2 = np.eye(2), np.zeros((2, 2))
    blocks = ["z"] + (["tauhat"] if lm.use_observer else []) + (["eps"] if lm.use_aux else [])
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
        w_x = -Minv @ Cc  # the auxiliary input Mbar^-1 (tau_applied - tau_c)
        w_y = Minv @ (np.hstack([Z2, Z2, Z2, I2]) - Dc)
    if dt:
        h = lm.h
        # forward Euler for the integral and the observer, as ISMCController._advance
        Ad, Bd = np.eye(n) + h * A, h * B
        if "eps" in col:
            # exact ZOH exponential for the auxiliary filter (controller.dynamic.auxiliary_step)
            alpha = math.exp(-lm.k_eps * h)
            beta = (1.0 - alpha) / lm.k_eps
            Ad[col["eps"]] = beta * w_x
            Ad[col["eps"], col["eps"]] += alpha * I2
            Bd[col["eps"]] = beta * w_y
        A, B = Ad, Bd
    elif "eps" in col:
        A[col["eps"]] = w_x
        A[col["eps"], col["eps"]] += -lm.k_eps * I2
        B[col["eps"]] = w_y
    states = [f"{b}_{ch}" for b in blocks for ch in CHANNELS]
    return ct.ss(A, B, Cc, Dc, dt=(lm.h if dt else 0), inputs=list(CONTROLLER_INPUTS),
                 outputs=list(CONTROLLER_OUTPUTS), states=states, name="controller")


def _plant(lm, dt):
    p = plant_ss(lm)
    return ct.c2d(p, lm.h, method="zoh", name="plant") if dt else p


def mimo_closed_loop(lm, dt=0):
    """Closed velocity loop from named signals: inputs LOOP_INPUTS, outputs LOOP_OUTPUTS."""
    d = lm.h if dt else 0
    return ct.interconnect([actuator_ss(d), _plant(lm, dt), controller_ss(lm, dt)],
                           inplist=list(LOOP_INPUTS), outlist=list(LOOP_OUTPUTS), inputs=list(LOOP_INPUTS),
                           outputs=list(LOOP_OUTPUTS), name="velocity_loop")


def mimo_loop_gain(lm, dt=0, aux_path=True, broken=WHEELS):
    """Loop gain broken at the plant input tau: L = -(tau -> tau_c) over the broken wheels.

    Parameters
    ----------
    broken : sequence of {'right', 'left'}
        Wheels whose input is cut (the cut wheel's tau is the input); the others stay closed.
    aux_path : bool
        See :func:`channel_loop_gain`.
    """
    d = lm.h if dt else 0
    connections = [[f"controller.{y}", f"plant.{y}"] for y in ("v", "w")]
    for wheel in WHEELS:
        connections.append([f"plant.tau_{wheel}", f"actuator.tau_{wheel}"])
        source = f"actuator.tau_applied_{wheel}" if aux_path else f"controller.tau_c_{wheel}"
        connections.append([f"controller.tau_applied_{wheel}", source])
        if wheel not in broken:
            connections.append([f"actuator.tau_c_{wheel}", f"controller.tau_c_{wheel}"])
    return ct.interconnect([actuator_ss(d), _plant(lm, dt), controller_ss(lm, dt)], connections=connections,
                           inplist=[f"actuator.inj_{w}" for w in broken],
                           outlist=[f"-controller.tau_c_{w}" for w in broken],
                           inputs=[f"tau_{w}" for w in broken], outputs=[f"-tau_c_{w}" for w in broken],
                           check_unused=False, name="L_tau")


def channel_transform(sys_2x2, lm):
    """Mbar_n^-1 G Mbar_n: a 2x2 system at the plant input in (v, w) acceleration coordinates."""
    Mn = lm.m_nominal
    return ct.ss([], [], [], np.linalg.inv(Mn), dt=sys_2x2.dt) * sys_2x2 * ct.ss([], [], [], Mn, dt=sys_2x2.dt)


# ----------------------------------------------------------------------------------------
# Nonlinear model of the same loop, linearised by python-control


def nonlinear_loop(lm):
    """NonlinearIOSystem of the continuous velocity loop using the controller's and plant's own functions.

    States (v, w, int_v, int_w, tauhat_r, tauhat_l, eps_v, eps_w); inputs LOOP_INPUTS;
    outputs LOOP_OUTPUTS. tanh is not linearised here; saturation (34) is applied to the
    plant input.
    """
    model = _nominal_model_of(lm)
    coeff = _plant_coefficients(lm)

    def law(x, u):
        v, w, iv, iw, thr, thl, eps_v, eps_w = x
        rv, rw, rdv, rdw = u[:4]
        ev, ew = v - rv, w - rw
        s_v = sliding_variable(ev, 0.0, iv, lm.c[0])
        s_w = sliding_variable(ew, 0.0, iw, lm.c[1])
        return (ev, ew, s_v, s_w), _torque(lm, model, ev, ew, s_v, s_w, rdv, rdw, eps_v, eps_w, v, w, thr, thl)

    def applied(tau_c, u):
        return (saturate(tau_c[0] + u[6], lm.tau_max), saturate(tau_c[1] + u[7], lm.tau_max))

    def update(t, x, u, params):
        (ev, ew, s_v, s_w), tau_c = law(x, u)
        tau = applied(tau_c, u)
        rates = derivatives(t, 0.0, x[0], x[1], tau[0] - u[4], tau[1] - u[5], coeff)
        dth = observer_rate(s_v, s_w, lm.gain[0], lm.gain[1], model) if lm.use_observer else (0.0, 0.0)
        if lm.use_aux:
            dv, dw = model.acceleration(tau[0] - tau_c[0], tau[1] - tau_c[1])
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


def _nominal_model_of(lm):
    """The controller's NominalModel of the scenario."""
    return NominalModel.from_parameters(lm.controller_params)


def _plant_coefficients(lm):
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


# ----------------------------------------------------------------------------------------
# The whole loop: kinematic law (13)-(14) closed through the error dynamics (12)
#
# Along a reference of constant (v_d, w_d) (a circle or a line) the error dynamics in the robot
# frame are time-invariant, so the loop linearised at x_e = y_e = theta_e = 0, phi = 0, nu = nu_d
# is LTI. nu_r' of the law contains the measured (v, w) through (12): this is the path the
# velocity-loop model above treats as exogenous.

ERROR_STATES = ("xe", "ye", "the", "v", "w")
KINEMATIC_STATES = ("phi1", "phi2", "z_v", "z_w", "tauhat_r", "tauhat_l", "eps_v", "eps_w")
FULL_CONTROLLER_INPUTS = ERROR_STATES + ("tau_applied_right", "tau_applied_left")


def _reference_rates(lm):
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
    vd, wd = _reference_rates(lm)
    coeff = _plant_coefficients(lm)

    def update(t, x, u, params):
        xe, ye, the, v, w = x
        rates = derivatives(t, 0.0, v, w, u[0] - u[2], u[1] - u[3], coeff)
        return np.array([*error_rates(xe, ye, the, v, w, vd, wd), rates[3], rates[4]])

    return ct.nlsys(update, lambda t, x, u, params: np.array(x), inputs=list(PLANT_INPUTS),
                    outputs=list(ERROR_STATES), states=list(ERROR_STATES), name="plant")


def kinematic_controller_nl(lm):
    """The controller with its kinematic law, from the library's functions: states KINEMATIC_STATES,
    inputs FULL_CONTROLLER_INPUTS, outputs CONTROLLER_OUTPUTS. The e(0) offset of s is dropped."""
    vd, wd = _reference_rates(lm)
    model = _nominal_model_of(lm)
    p = lm.controller_params
    sig = sigmas(p["gain.k1"], p["gain.k2"], p["gain.k3"])

    def law(x, u):
        phi1, phi2, zv, zw, thr, thl, eps_v, eps_w = x
        xe, ye, the, v, w = u[:5]
        vr, wr, vr_dot, wr_dot, u1, u2 = kinematic_law(xe, ye, the, v, w, vd, wd, 0.0, 0.0, phi1, phi2, *sig)
        ev, ew = v - vr, w - wr
        s_v, s_w = sliding_variable(ev, 0.0, zv, lm.c[0]), sliding_variable(ew, 0.0, zw, lm.c[1])
        tau_c = _torque(lm, model, ev, ew, s_v, s_w, vr_dot, wr_dot, eps_v, eps_w, v, w, thr, thl)
        return (u1, u2, ev, ew, s_v, s_w), tau_c

    def update(t, x, u, params):
        (u1, u2, ev, ew, s_v, s_w), tau_c = law(x, u)
        dth = observer_rate(s_v, s_w, lm.gain[0], lm.gain[1], model) if lm.use_observer else (0.0, 0.0)
        dv, dw = model.acceleration(u[5] - tau_c[0], u[6] - tau_c[1])
        deps = (-lm.k_eps * x[6] + dv, -lm.k_eps * x[7] + dw) if lm.use_aux else (0.0, 0.0)
        return np.array([-x[0] + u1, -x[1] + u2, ev, ew, dth[0], dth[1], deps[0], deps[1]])

    return ct.nlsys(update, lambda t, x, u, params: np.array(law(x, u)[1]), inputs=list(FULL_CONTROLLER_INPUTS),
                    outputs=list(CONTROLLER_OUTPUTS), states=list(KINEMATIC_STATES), name="controller")


def _torque(lm, model, ev, ew, s_v, s_w, vr_dot, wr_dot, eps_v, eps_w, v, w, tauhat_r, tauhat_l):
    """The library's commanded torque (36) with the loop model's gains."""
    aux_v, aux_w = (lm.k_s * eps_v, lm.k_s * eps_w) if lm.use_aux else (0.0, 0.0)
    return commanded_torque(ev, ew, s_v, s_w, vr_dot, wr_dot, aux_v, aux_w, v, w, tauhat_r, tauhat_l,
                            lm.c[0], lm.c[1], lm.lambda1, lm.lambda2, lm.k_tanh, model)


def _sampled(sys_c, h, decays):
    """Discretise a linear controller by the sampled controller's update rules.

    A state with a decay rate a in ``decays`` (rate -a x + w, w a function of the held signals)
    takes the exact zero-order-hold step x+ = e^{-a h} x + (1 - e^{-a h})/a w (the filters phi and
    eps); every other state takes a forward-Euler step (the integrals z and tau_hat). The output
    equation is unchanged: the law is evaluated at the sample.
    """
    A, B = np.array(sys_c.A), np.array(sys_c.B)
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
    return ct.ss(Ad, Bd, sys_c.C, sys_c.D, dt=h, inputs=sys_c.input_labels, outputs=sys_c.output_labels,
                 states=sys_c.state_labels, name=sys_c.name)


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


def full_components(lm, dt=0):
    """(actuator, plant, controller) of the whole loop, linearised at :func:`full_operating_point`.

    Discrete (``dt`` true): the plant by zero-order hold at lm.h, the controller by :func:`_sampled`.
    """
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
    if dt:
        decays = {KINEMATIC_STATES.index("phi1"): 1.0, KINEMATIC_STATES.index("phi2"): 1.0}  # (14): unit time constant
        if lm.use_aux:
            decays.update({KINEMATIC_STATES.index("eps_v"): lm.k_eps, KINEMATIC_STATES.index("eps_w"): lm.k_eps})
        ctrl = _sampled(ctrl, lm.h, decays)
        plant = ct.c2d(plant, lm.h, method="zoh", name="plant")
    return actuator_ss(lm.h if dt else 0), plant, ctrl


def full_closed_loop(lm, dt=0):
    """The whole loop: inputs inj_right, inj_left, dist_right, dist_left; outputs ERROR_STATES, tau_c_*, tau_*."""
    comps = full_components(lm, dt)
    inputs = ["inj_right", "inj_left", "dist_right", "dist_left"]
    outputs = list(ERROR_STATES) + ["tau_c_right", "tau_c_left", "tau_right", "tau_left"]
    return ct.interconnect(list(comps), inplist=inputs, outlist=outputs, inputs=inputs, outputs=outputs,
                           name="whole_loop")


def full_loop_gain(lm, j, dt=0, aux_path=True):
    """Loop gain of channel j at the plant input with the kinematic loop and the other channel closed.

    In nominal acceleration units: the plant input q_j = (Mbar_n^-1 tau)_j is the input, -q_c,j the
    output, q_k = q_c,k for the other channel. That is what an injection on channel j measures
    as -Q_c,j / Q_j. ``aux_path`` as for :func:`channel_loop_gain`.
    """
    actuator, plant, ctrl = full_components(lm, dt)
    connections = [[f"controller.{y}", f"plant.{y}"] for y in ERROR_STATES]
    for wheel in WHEELS:
        connections.append([f"plant.tau_{wheel}", f"actuator.tau_{wheel}"])
        source = f"actuator.tau_applied_{wheel}" if aux_path else f"controller.tau_c_{wheel}"
        connections.append([f"controller.tau_applied_{wheel}", source])
    cut = ct.interconnect([actuator, plant, ctrl], connections=connections,
                          inplist=[f"actuator.inj_{w}" for w in WHEELS],
                          outlist=[f"-controller.tau_c_{w}" for w in WHEELS],
                          inputs=[f"tau_{w}" for w in WHEELS], outputs=[f"-tau_c_{w}" for w in WHEELS],
                          check_unused=False, name="L_tau")
    sys = channel_transform(cut, lm)  # q -> -q_c, both channels cut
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


def full_largest_stable_step(lm, h_lo=1e-4, h_hi=0.2):
    """Largest sample time at which the whole discrete loop is stable, by a log scan and bisection."""
    def radius(h):
        return float(np.abs(np.linalg.eigvals(full_closed_loop(lm.replace(h=h), dt=True).A)).max())
    hs = np.logspace(math.log10(h_lo), math.log10(h_hi), 30)
    rho = np.array([radius(h) for h in hs])
    if rho[0] >= 1.0:
        raise ValueError(f"the whole discrete loop is unstable already at h = {h_lo} s")
    bad = np.flatnonzero(rho >= 1.0)
    if bad.size == 0:
        return math.inf
    i = bad[0]
    return float(optimize.brentq(lambda h: radius(h) - 1.0, hs[i - 1], hs[i], xtol=1e-9))


# ----------------------------------------------------------------------------------------
# Figures of merit


def closed_loop_poles(lm, dt=0):
    """Eigenvalues of the MIMO closed loop (continuous s or discrete z)."""
    return np.sort_complex(np.linalg.eigvals(mimo_closed_loop(lm, dt).A))


def analytic_poles(lm, j):
    """Closed-loop poles of channel j derived in docs: -c, roots of p^2 + K p + L (or -K), -K_eps.

    Valid for the nominal friction-free plant (g = 1, f = fn = 0).
    """
    c, K = lm.c[j], lm.k_lin[j]
    poles = [-c]
    poles += list(np.roots([1.0, K, lm.gain[j]])) if lm.use_observer else [-K]
    if lm.use_aux:
        poles.append(-lm.k_eps)
    return np.sort_complex(np.array(poles, dtype=complex))


def frequency_grid(dt=0, h=None, n=1500):
    """Log frequency grid in rad/s: 1e-2 to 1e4, or up to 0.999 x Nyquist for discrete loops."""
    top = math.log10(0.999 * math.pi / h) if dt else 4.0
    return np.logspace(-2.0, top, n)


def _freqresp(sys, omega):
    return np.asarray(sys(np.exp(1j * omega * sys.dt)) if sys.dt else sys(1j * omega)).reshape(-1)


def _refine_max(fun, omega, values):
    """Maximum of fun over a log grid, refined around the best grid point."""
    i = int(np.argmax(values))
    lo, hi = omega[max(i - 1, 0)], omega[min(i + 1, len(omega) - 1)]
    if hi <= lo:
        return float(values[i]), float(omega[i])
    res = optimize.minimize_scalar(lambda lw: -fun(10.0 ** lw), bounds=(math.log10(lo), math.log10(hi)),
                                   method="bounded", options={"xatol": 1e-10})
    if -res.fun > values[i]:
        return float(-res.fun), float(10.0 ** res.x)
    return float(values[i]), float(omega[i])


def direct_margins(L, omega=None):
    """Gain and phase margins of a SISO loop by root finding on its frequency response.

    Every sign change on the grid of |L| - 1 (gain crossover) and of Im L with Re L < 0
    (phase crossover) is refined with brentq on log frequency. Works the same for continuous
    and discrete loops (python-control's stability_margins falls back to an interpolation for
    discrete loops that missed the crossovers here).

    Returns
    -------
    dict
        gm_upper, w_gm_upper, gm_lower, w_gm_lower, pm_deg (smallest over crossovers), w_gc.
    """
    dt = L.dt
    omega = frequency_grid(dt, L.dt if dt else None) if omega is None else omega
    resp = lambda lw: _freqresp(L, np.array([10.0 ** lw]))[0]  # noqa: E731
    Lw = _freqresp(L, omega)
    lw = np.log10(omega)
    gc, pc = [], []
    mag = np.abs(Lw) - 1.0
    for i in np.flatnonzero(np.sign(mag[:-1]) != np.sign(mag[1:])):
        gc.append(10.0 ** optimize.brentq(lambda x: abs(resp(x)) - 1.0, lw[i], lw[i + 1], xtol=1e-14))
    im = Lw.imag
    for i in np.flatnonzero(np.sign(im[:-1]) != np.sign(im[1:])):
        if Lw.real[i] < 0.0 or Lw.real[i + 1] < 0.0:
            x = optimize.brentq(lambda x: resp(x).imag, lw[i], lw[i + 1], xtol=1e-14)
            if resp(x).real < 0.0:
                pc.append(10.0 ** x)
    pms = [(float(np.degrees(np.angle(-_freqresp(L, np.array([w]))[0]))), w) for w in gc]
    gms = [(1.0 / abs(_freqresp(L, np.array([w]))[0]), w) for w in pc]
    up = [g for g in gms if g[0] > 1.0]
    down = [g for g in gms if g[0] < 1.0]
    gm_up, w_up = min(up) if up else (math.inf, math.nan)
    gm_dn, w_dn = max(down) if down else (0.0, math.nan)
    pm, wgc = min(pms) if pms else (math.inf, math.nan)
    return {"gm_upper": float(gm_up), "w_gm_upper": float(w_up), "gm_lower": float(gm_dn), "w_gm_lower": float(w_dn),
            "pm_deg": float(pm), "w_gc": float(wgc)}


def library_margins(L):
    """Gain and phase margins from ct.stability_margins (continuous loops), in the form of direct_margins."""
    gms, pms, _, wpcs, wgcs, _ = ct.stability_margins(L, returnall=True)
    gms, pms, wpcs, wgcs = map(np.atleast_1d, (gms, pms, wpcs, wgcs))
    up = [(g, w) for g, w in zip(gms, wpcs) if g > 1.0 and np.isfinite(g)]
    down = [(g, w) for g, w in zip(gms, wpcs) if g < 1.0]
    gm_up, w_up = min(up) if up else (math.inf, math.nan)
    gm_dn, w_dn = max(down) if down else (0.0, math.nan)
    if len(pms):
        k = int(np.argmin(pms))
        pm, wgc = float(pms[k]), float(wgcs[k])
    else:
        pm, wgc = math.inf, math.nan
    return {"gm_upper": float(gm_up), "w_gm_upper": float(w_up), "gm_lower": float(gm_dn), "w_gm_lower": float(w_dn),
            "pm_deg": pm, "w_gc": wgc}


def siso_merits(L, omega=None):
    """Margins, crossover, Ms, Mt, disk margins and bandwidth of a SISO loop gain L.

    Returns
    -------
    dict
        gm_upper (gain increase to instability, >1, inf if none), w_gm_upper, gm_lower (gain
        decrease factor to instability, <1, 0 if none), w_gm_lower, pm_deg, w_gc, ms, w_ms,
        mt, disk_margin, disk_gm, disk_pm_deg, bandwidth (-3 dB of T = L/(1+L)), stable (bool).
    """
    dt = L.dt
    omega = frequency_grid(dt, L.dt if dt else None) if omega is None else omega
    if dt:
        out = direct_margins(L, omega)
    else:
        out = library_margins(L)
    def s_mag(w):  # noqa: E306
        lw = _freqresp(L, np.array([w]))[0]
        return abs(1.0 / (1.0 + lw))
    def t_mag(w):  # noqa: E306
        lw = _freqresp(L, np.array([w]))[0]
        return abs(lw / (1.0 + lw))
    Lw = _freqresp(L, omega)
    ms, w_ms = _refine_max(s_mag, omega, np.abs(1.0 / (1.0 + Lw)))
    mt, _ = _refine_max(t_mag, omega, np.abs(Lw / (1.0 + Lw)))
    dm, dgm, dpm = ct.disk_margins(L, omega)
    T = ct.feedback(L, 1)
    stable = bool(np.all(np.abs(T.poles()) < 1.0) if dt else np.all(T.poles().real < 0.0))
    bw = _bandwidth(T, omega)
    out.update({"ms": ms, "w_ms": w_ms, "mt": mt, "disk_margin": float(dm),
            "disk_gm": float(dgm), "disk_pm_deg": float(dpm), "bandwidth": bw, "stable": stable})
    return out


def _bandwidth(T, omega):
    """First frequency where |T| falls 3 dB below its DC gain, refined by root finding."""
    dc = abs(complex(T.dcgain()))
    target = dc / math.sqrt(2.0)
    mag = np.abs(_freqresp(T, omega))
    below = np.flatnonzero(mag < target)
    if below.size == 0 or below[0] == 0:
        return math.nan
    i = below[0]
    f = lambda lw: abs(_freqresp(T, np.array([10.0 ** lw]))[0]) - target  # noqa: E731
    return float(10.0 ** optimize.brentq(f, math.log10(omega[i - 1]), math.log10(omega[i]), xtol=1e-12))


def mimo_merits(L, omega=None):
    """MIMO figures at the plant input (both wheels cut at once).

    ct.disk_margins needs slycot for MIMO loops, which is not a dependency; the disk margin
    here is the unstructured bound alpha = 1 / max_w sigma_max(S - I/2) (balanced disk,
    skew 0). It is a lower bound of the margin for independent perturbations of each wheel,
    and exact when the loop is a scalar times the identity.
    """
    dt = L.dt
    omega = frequency_grid(dt, L.dt if dt else None) if omega is None else omega
    resp = L(np.exp(1j * omega * dt)) if dt else L(1j * omega)  # (2, 2, n)
    I2 = np.eye(2)
    s_max, t_max, b_max = [], [], []
    for k in range(len(omega)):
        S = np.linalg.inv(I2 + resp[:, :, k])
        s_max.append(np.linalg.svd(S, compute_uv=False)[0])
        t_max.append(np.linalg.svd(I2 - S, compute_uv=False)[0])
        b_max.append(np.linalg.svd(S - 0.5 * I2, compute_uv=False)[0])
    k = int(np.argmax(s_max))
    alpha = 1.0 / max(b_max)
    dgm = 20.0 * math.log10((2.0 + alpha) / (2.0 - alpha)) if alpha < 2.0 else math.inf
    return {"disk_margin": float(alpha), "disk_gm": float(dgm), "disk_pm_deg": float(np.degrees(2 * math.atan(alpha / 2))),
            "ms_sigma": float(s_max[k]), "w_ms": float(omega[k]), "mt_sigma": float(max(t_max))}


def step_metrics(lm, j, dt=0, t_final=2.0):
    """step_info of channel j: reference step r -> nu (feedforward rdot = 0), and a
    disturbance step dist -> q_c (the law learning the disturbance), with the peak velocity error."""
    cl = channel_closed_loop(lm, j, dt=dt)
    n = int(round(t_final / lm.h)) + 1
    t = np.linspace(0.0, (n - 1) * lm.h, n) if dt else np.linspace(0.0, t_final, 4001)
    ref = ct.step_response(cl, T=t, input=CHANNEL_INPUTS.index("r"))
    dist = ct.step_response(cl, T=t, input=CHANNEL_INPUTS.index("dist"))
    nu_ref = np.squeeze(ref.outputs[CHANNEL_OUTPUTS.index("nu")])
    qc_dist = np.squeeze(dist.outputs[CHANNEL_OUTPUTS.index("q_c")])
    e_dist = np.squeeze(dist.outputs[CHANNEL_OUTPUTS.index("e")])
    info_ref = ct.step_info(nu_ref, T=t, yfinal=1.0)
    info_dist = ct.step_info(qc_dist, T=t, yfinal=1.0)
    keys = ("RiseTime", "SettlingTime", "Overshoot", "Peak", "PeakTime")
    out = {f"ref_{k}": float(info_ref[k]) for k in keys}
    out.update({f"dist_{k}": float(info_dist[k]) for k in keys})
    i = int(np.argmax(np.abs(e_dist)))
    out["dist_peak_error"] = float(abs(e_dist[i]))
    out["dist_peak_error_time"] = float(t[i])
    return out


def spectral_radius(lm, h):
    """Largest |z| of the discrete closed loop at sample time h."""
    return float(np.abs(np.linalg.eigvals(mimo_closed_loop(lm.replace(h=h), dt=True).A)).max())


def largest_stable_step(lm, h_lo=1e-5, h_hi=1.0):
    """Largest sample time at which the discrete loop is stable (spectral radius < 1), by bisection.

    The bracket is first scanned on a log grid, because the radius need not be monotone in h.
    """
    hs = np.logspace(math.log10(h_lo), math.log10(h_hi), 60)
    rho = np.array([spectral_radius(lm, h) for h in hs])
    if rho[0] >= 1.0:
        raise ValueError(f"the discrete loop is unstable already at h = {h_lo} s")
    bad = np.flatnonzero(rho >= 1.0)
    if bad.size == 0:
        return math.inf
    i = bad[0]
    return float(optimize.brentq(lambda h: spectral_radius(lm, h) - 1.0, hs[i - 1], hs[i], xtol=1e-12))


def discrete_merits(lm, h, aux_path=True):
    """siso_merits of the v and w discrete loop gains at sample time h."""
    m = lm.replace(h=h)
    return [siso_merits(channel_loop_gain(m, j, dt=True, aux_path=aux_path)) for j in range(2)]


def floor_merits(lm, h, aux_path=True, n=400):
    """(worst PM over channels in degrees, worst Ms, stable) of the discrete loops at sample time h (coarse grid)."""
    m = lm.replace(h=h)
    pm, ms = math.inf, 0.0
    for j in range(2):
        L = channel_loop_gain(m, j, dt=True, aux_path=aux_path)
        omega = frequency_grid(True, h, n)
        pm = min(pm, direct_margins(L, omega)["pm_deg"])
        ms = max(ms, float(np.abs(1.0 / (1.0 + _freqresp(L, omega))).max()))
    return pm, ms, spectral_radius(lm, h) < 1.0


def largest_step_meeting_floors(lm, h_stable, aux_path=True, pm_floor=FLOOR_PM_DEG, ms_floor=FLOOR_MS):
    """Largest h below h_stable at which both channels keep PM >= pm_floor and Ms <= ms_floor.

    Scans 30 steps up to h_stable and bisects the first violation (margins decay with h here).
    """
    def ok(h):
        pm, ms, stable = floor_merits(lm, h, aux_path)
        return stable and pm >= pm_floor and ms <= ms_floor
    hs = np.linspace(h_stable / 30.0, h_stable * 0.999, 30)
    if not ok(hs[0]):
        hs = np.concatenate([[hs[0] / 100.0, hs[0] / 10.0], hs])
        if not ok(hs[0]):
            return 0.0
    for a, b in zip(hs[:-1], hs[1:]):
        if not ok(b):
            for _ in range(30):
                mid = 0.5 * (a + b)
                a, b = (mid, b) if ok(mid) else (a, mid)
            return float(a)
    return float(hs[-1])


def step_sweep(lm, steps, aux_path=True):
    """Spectral radius and discrete margins per channel at each sample time."""
    rows = []
    for h in steps:
        merits = discrete_merits(lm, h, aux_path)
        rows.append({"h": float(h), "spectral_radius": spectral_radius(lm, h),
                     "pm_deg": [r["pm_deg"] for r in merits], "ms": [r["ms"] for r in merits],
                     "gm_upper": [r["gm_upper"] for r in merits]})
    return rows


SWEEPS = {"c": ("c", True), "lambda2": ("lambda2", False), "k_tanh": ("k_tanh", False), "observer_gain": ("gain", True)}


def gain_sweep(lm, parameter, factors, aux_path=True):
    """Poles and continuous margins of channel v as one gain is scaled by each factor.

    Parameters
    ----------
    parameter : {'c', 'lambda2', 'k_tanh', 'observer_gain'}
    factors : sequence of float
        Multipliers of the scenario's value.
    """
    if parameter not in SWEEPS:
        raise ValueError(f"unknown sweep parameter {parameter!r}; choose one of {', '.join(SWEEPS)}")
    field, per_channel = SWEEPS[parameter]
    base = getattr(lm, field)
    rows = []
    for f in factors:
        value = tuple(f * b for b in base) if per_channel else f * base
        m = lm.replace(**{field: value})
        poles = np.linalg.eigvals(channel_closed_loop(m, 0).A)
        merits = siso_merits(channel_loop_gain(m, 0, aux_path=aux_path))
        rows.append({"factor": float(f), "value": float(value[0] if per_channel else value),
                     "poles": [[float(p.real), float(p.imag)] for p in np.sort_complex(poles)],
                     "pm_deg": merits["pm_deg"], "gm_upper": merits["gm_upper"], "gm_lower": merits["gm_lower"],
                     "ms": merits["ms"], "bandwidth": merits["bandwidth"],
                     "h_stable": largest_stable_step(m)})
    return rows


# ----------------------------------------------------------------------------------------
# Nonlinear checks: a simulation backend is a function
#   backend(scenario, step, stop_time, injection) -> dict of numpy arrays
# with keys time, tau_c (n, 2), tau_applied (n, 2), nu (n, 2), sampled at the communication points.
# injection(t) -> (d_right, d_left) is added between the controller output and the plant input.


def inprocess_backend(scenario, step, stop_time, injection=None):
    """Library controller and plant in a Gauss-Seidel loop, with a torque injection at the plant input.

    The loop is that of cosim.inprocess.run (sample, then plant step with the command held),
    plus the injection; the controller reads the torque the plant applied, as in the FMU wiring.
    """
    sc = scenario if isinstance(scenario, scenarios.Scenario) else scenarios.load(scenario)
    ctrl = make_controller(sc.controller)
    robot = Robot(sc.plant)
    n = int(round(stop_time / step))
    time = np.arange(n + 1) * step
    tau_c = np.empty((n + 1, 2))
    tau_a = np.empty((n + 1, 2))
    nu = np.empty((n + 1, 2))
    ctrl.sample(0.0, *robot.state, *robot.tau_applied)
    for k in range(n + 1):
        t = k * step
        tau_c[k] = ctrl.tau_r, ctrl.tau_l
        nu[k] = robot.state[3], robot.state[4]
        d = injection(t) if injection is not None else (0.0, 0.0)
        if k == n:
            tau_a[k] = saturate(ctrl.tau_r + d[0], robot.tau_max), saturate(ctrl.tau_l + d[1], robot.tau_max)
            break
        robot.step(t, step, ctrl.tau_r + d[0], ctrl.tau_l + d[1])
        tau_a[k] = robot.tau_applied
        ctrl.sample((k + 1) * step, *robot.state, *robot.tau_applied)
    return {"time": time, "tau_c": tau_c, "tau_applied": tau_a, "nu": nu}


FMU_RECORD = ("tau.right", "tau.left", "tau_applied.right", "tau_applied.left", "velocity.v", "velocity.w")


def fmu_backend(fmus):
    """A backend that co-simulates the controller and plant FMUs with :func:`cosim.master.simulate`.

    Gauss-Seidel, plant first, as ``wmr-cosim run``; ``injection(t)`` is added on the controller ->
    plant ``tau.*`` connections through the master's ``inject`` hook, just before the plant's
    fmi2SetReal. The recorded ``tau.*`` is the controller's output (recorded at the producer).

    Parameters
    ----------
    fmus : dict
        Paths with keys 'controller' and 'plant' (as from :func:`cosim.run_command.ensure_fmus`).

    Returns
    -------
    callable
        ``backend(scenario, step, stop_time, injection)`` as :func:`inprocess_backend`.
    """
    from . import master  # fmpy loads only when the FMUs are used

    paths = {"controller": fmus["controller"], "plant": fmus["plant"]}

    def backend(scenario, step, stop_time, injection=None):
        sc = scenario if isinstance(scenario, scenarios.Scenario) else scenarios.load(scenario)
        n = int(round(stop_time / step))
        rows = []
        inject = None
        if injection is not None:
            inject = {("plant", "tau.right"): lambda t: injection(t)[0],
                      ("plant", "tau.left"): lambda t: injection(t)[1]}
        # The plant's tau_applied read at t_k is what it applied over [t_k-1, t_k]; run one step
        # more and shift it, so that row k holds the torque over [t_k, t_k+1] as in inprocess_backend.
        master.simulate(paths, (n + 1) * step, step, parameters={"controller": dict(sc.controller),
                                                                 "plant": dict(sc.plant)},
                        order=["plant", "controller"], record=FMU_RECORD, on_row=lambda t, r: rows.append(list(r)),
                        inject=inject)
        data = np.array(rows)
        return {"time": np.arange(n + 1) * step, "tau_c": data[:n + 1, 0:2], "tau_applied": data[1:, 2:4],
                "nu": data[:n + 1, 4:6]}

    backend.__name__ = "fmu_backend"
    return backend


def check_scenario(scenario="paper-circle", disturbances=False):
    """The scenario started on its reference at steady state (nu = nu_d), for small-signal checks.

    The paper's disturbances are switched off unless ``disturbances``; model error and friction stay.
    """
    sc = scenario if isinstance(scenario, scenarios.Scenario) else scenarios.load(scenario)
    ref = make_controller(sc.controller).trajectory.sample(0.0)
    plant = {"initial.x": ref[0], "initial.y": ref[1], "initial.theta": ref[2], "initial.v": ref[3],
             "initial.w": ref[4]}
    if not disturbances:
        plant.update({"disturbance.torque_scale": 0.0, "disturbance.force_scale": 0.0})
    return sc.replace(plant=plant)


def _channel_torque(lm, channel, amplitude):
    """Wheel torques that inject ``amplitude`` in nominal acceleration units into one channel only."""
    q = np.zeros(2)
    q[CHANNELS.index(channel)] = amplitude
    return lm.m_nominal @ q


def has_whole_loop(lm):
    """True when the reference has constant (v_d, w_d), so :func:`full_closed_loop` exists."""
    try:
        _reference_rates(lm)
    except ValueError as error:
        log.warning("%s; the checks compare with the velocity loop only", error)
        return False
    return True


def step_check(scenario="paper-circle", channel="v", amplitude=0.02, stop_time=1.0, backend=inprocess_backend,
               step=None):
    """Linear vs nonlinear response to a small torque step injected at the plant input.

    The step is ``amplitude`` (nominal acceleration units, m/s2 or rad/s2) on one channel,
    applied from t = 0. The nonlinear response is the injected run minus an uninjected run;
    the linear one is the discrete whole loop (kinematic law closed, :func:`full_closed_loop`)
    at the same step, and for reference the velocity loop alone (:func:`channel_closed_loop`).

    Returns
    -------
    dict
        time, linear and nonlinear q_c responses of the channel, max_error_ratio
        (max |q_c,nl - q_c,lin| / amplitude), nu_error_ratio (the same for nu relative to its
        peak), and both ratios against the velocity loop alone (``*_velocity_loop``).
    """
    sc = check_scenario(scenario)
    lm = loop_model(sc, step=step)
    h = lm.h
    tau_d = _channel_torque(lm, channel, amplitude)
    base = backend(sc, h, stop_time, None)
    inj = backend(sc, h, stop_time, lambda t: tau_d)
    j = CHANNELS.index(channel)
    minv = np.linalg.inv(lm.m_nominal)
    qc_nl = ((inj["tau_c"] - base["tau_c"]) @ minv.T)[:, j]
    nu_nl = (inj["nu"] - base["nu"])[:, j]
    t = base["time"]
    cl = channel_closed_loop(lm, j, dt=True)
    resp = ct.forced_response(cl, T=t, U=np.outer([0.0, 0.0, 0.0, amplitude], np.ones(len(t))))
    qc_vel = resp.outputs[CHANNEL_OUTPUTS.index("q_c")]
    nu_vel = resp.outputs[CHANNEL_OUTPUTS.index("nu")]
    whole = has_whole_loop(lm)
    if whole:
        full = full_closed_loop(lm, dt=True)
        resp = ct.forced_response(full, T=t, U=np.outer(np.concatenate([tau_d, [0.0, 0.0]]), np.ones(len(t))))
        out = resp.outputs
        qc_lin = (minv @ out[[full.output_labels.index("tau_c_right"), full.output_labels.index("tau_c_left")]])[j]
        nu_lin = out[full.output_labels.index(CHANNELS[j])]
    else:
        qc_lin, nu_lin = qc_vel, nu_vel
    sat = bool(np.any(np.abs(inj["tau_applied"]) >= lm.tau_max))

    def ratio(nl, lin):
        return float(np.abs(nl - lin).max() / max(np.abs(lin).max(), 1e-300))

    return {"time": t, "qc_linear": qc_lin, "qc_nonlinear": qc_nl, "nu_linear": nu_lin, "nu_nonlinear": nu_nl,
            "amplitude": amplitude, "channel": channel, "saturated": sat, "whole_loop": whole,
            "max_error_ratio": float(np.abs(qc_nl - qc_lin).max() / amplitude), "nu_error_ratio": ratio(nu_nl, nu_lin),
            "max_error_ratio_velocity_loop": float(np.abs(qc_nl - qc_vel).max() / amplitude),
            "nu_error_ratio_velocity_loop": ratio(nu_nl, nu_vel)}


def frequency_check(scenario="paper-circle", channel="v", frequencies=(2.0, 5.0, 10.0, 20.0, 40.0), amplitude=0.05,
                    settle=1.5, periods=3, backend=inprocess_backend, step=None):
    """Loop gain at the plant input measured with sinusoidal torque injections.

    For each frequency the injection is ``amplitude`` sin(w t) on one channel; after ``settle``
    seconds, an integer number of periods of q = Mbar_n^-1 tau_applied and q_c = Mbar_n^-1 tau_c
    minus an uninjected run are projected on e^{-j w t_k}; L = -Q_c / Q. Compared with the discrete
    loop gain (as wired) at the same step: of the whole loop (:func:`full_loop_gain`, the
    kinematic law and the other channel closed), and for reference of the velocity loop alone.
    """
    sc = check_scenario(scenario)
    lm = loop_model(sc, step=step)
    h = lm.h
    j = CHANNELS.index(channel)
    minv = np.linalg.inv(lm.m_nominal)
    Lv = channel_loop_gain(lm, j, dt=True, aux_path=True)
    Ld = full_loop_gain(lm, j, dt=True, aux_path=True) if has_whole_loop(lm) else Lv
    longest = max(settle + math.ceil(periods * 2 * math.pi / w / h) * h for w in frequencies)
    base = backend(sc, h, longest, None)
    rows = []
    for w in frequencies:
        n_per = periods * 2.0 * math.pi / w
        stop = settle + math.ceil(n_per / h) * h
        direction = _channel_torque(lm, channel, amplitude)
        run = backend(sc, h, stop, lambda t, w=w: direction * math.sin(w * t))
        n = len(run["time"])
        t = run["time"]
        window = (t >= settle) & (t < settle + n_per - 1e-12)
        q = ((run["tau_applied"] - base["tau_applied"][:n]) @ minv.T)[:, j]
        qc = ((run["tau_c"] - base["tau_c"][:n]) @ minv.T)[:, j]
        phasor = np.exp(-1j * w * t[window])
        measured = -np.sum(qc[window] * phasor) / np.sum(q[window] * phasor)
        linear = _freqresp(Ld, np.array([w]))[0]
        velocity = _freqresp(Lv, np.array([w]))[0]
        rows.append({"omega": float(w), "gain_db_measured": float(20 * np.log10(abs(measured))),
                     "gain_db_velocity_loop": float(20 * np.log10(abs(velocity))),
                     "phase_deg_velocity_loop": float(np.degrees(np.angle(velocity))),
                     "phase_deg_measured": float(np.degrees(np.angle(measured))),
                     "gain_db_linear": float(20 * np.log10(abs(linear))),
                     "phase_deg_linear": float(np.degrees(np.angle(linear))),
                     "gain_error_db": float(20 * np.log10(abs(measured) / abs(linear))),
                     "phase_error_deg": float(np.degrees(np.angle(measured / linear)))})
    return rows


def stability_check(scenario="paper-circle", h_star=None, factors=(0.9, 1.1), stop_time=3.0,
                    backend=inprocess_backend):
    """Simulate the loop at steps h_star * factor and report the growth of the velocity error.

    h_star defaults to the largest stable step of the whole loop (of the velocity loop when the
    reference has no LTI error dynamics).

    The run starts on the reference and gets a torque pulse of 0.05 m/s2 (and rad/s2) on both
    channels over the first step; growth is max |nu - nu_base| over the last fifth of the run divided by
    the peak over the first fifth (< 1: decaying).
    """
    sc = check_scenario(scenario)
    lm = loop_model(sc)
    whole = has_whole_loop(lm)
    if h_star is None:
        h_star = full_largest_stable_step(lm) if whole else largest_stable_step(lm)
    rows = []
    for f in factors:
        h = h_star * f
        n = int(round(stop_time / h))
        stop = n * h
        pulse = _channel_torque(lm, "v", 0.05) + _channel_torque(lm, "w", 0.05)
        base = backend(sc, h, stop, None)
        run = backend(sc, h, stop, lambda t, h=h: pulse if t < h / 2 else (0.0, 0.0))
        dev = np.abs(run["nu"] - base["nu"]).max(axis=1)
        fifth = max(1, (n + 1) // 5)
        first, last = dev[:fifth].max(), dev[-fifth:].max()
        saturated = bool(np.any(np.abs(run["tau_applied"]) >= lm.tau_max))
        rho = spectral_radius(lm, h)
        row = {"factor": float(f), "h": float(h), "spectral_radius": rho, "growth": float(last / first),
               "saturated": saturated, "final_deviation": float(dev[-1])}
        if whole:
            row["spectral_radius_whole_loop"] = float(np.abs(np.linalg.eigvals(
                full_closed_loop(lm.replace(h=h), dt=True).A)).max())
        rows.append(row)
    return rows
