"""Checks of the linear models against the nonlinear loop: in process or through the co-simulated FMUs.

A simulation backend is a function ``backend(scenario, step, stop_time, injection) -> dict``
of numpy arrays with keys time, tau_c (n, 2), tau_applied (n, 2), nu (n, 2), sampled at the
communication points. ``injection(t) -> (d_right, d_left)`` is added between the controller
output and the plant input.

Each check builds the loop model of its scenario started on the reference (:func:`check_scenario`) unless it
is given as ``lm`` (an analysis builds it once for all its checks, which then share its models).
"""

import logging
import math

import control as ct
import numpy as np

from wmr_ismc.controller import make_controller
from wmr_ismc.plant import Robot
from wmr_ismc.controller.step_bound import STEP_WARNING, Diverged
from wmr_ismc.plant.dynamics import saturate

from ..config import scenario as scenarios
from ..engine.errors import RunError
from .channel import channel_closed_loop, channel_loop_gain
from .loop import CHANNEL_OUTPUTS, CHANNELS, WHEELS, loop_model
from .merit import freqresp, largest_stable_step
from .two_wheel import mimo_closed_loop, velocity_loop
from .whole_loop import (
    full_closed_loop,
    full_largest_stable_step,
    full_loop,
    full_loop_gain,
    reference_rates,
)

log = logging.getLogger(__name__)
# The checks step past the controller's sample-period bound on purpose (the stability check
# brackets the small-signal limit); its step warning says so at every such run, to a user who
# did not choose that step. It is kept at debug level (-v).


class _ProbedStepWarnings(logging.Filter):
    def filter(self, record):
        if STEP_WARNING in record.getMessage():
            log.debug("%s (a step chosen by the check)", record.getMessage())
            return False
        return True


def inprocess_backend(scenario, step, stop_time, injection=None):
    """Library controller and plant in a Gauss-Seidel loop, with a torque injection at the plant input.

    The loop is that of cosim.engine.inprocess.run (sample, then plant step with the command held),
    plus the injection; the controller reads what the plant measures (late, noisy, from encoders on a real robot)
    and the torque it applied, as in the FMU wiring; ``nu`` is the true speeds.
    """
    sc = scenario if isinstance(scenario, scenarios.Scenario) else scenarios.load(scenario)
    ctrl = make_controller(sc.controller)
    robot = Robot(sc.plant)
    n = int(round(stop_time / step))
    time = np.arange(n + 1) * step
    tau_c = np.empty((n + 1, 2))
    tau_a = np.empty((n + 1, 2))
    nu = np.empty((n + 1, 2))
    ctrl.sample(0.0, *robot.measured())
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
        ctrl.sample((k + 1) * step, *robot.measured())
    return {"time": time, "tau_c": tau_c, "tau_applied": tau_a, "nu": nu}


FMU_RECORD = ("tau.right", "tau.left", "tau_applied.right", "tau_applied.left", "velocity.v", "velocity.w")


def fmu_backend(fmus):
    """A backend that co-simulates the controller and plant FMUs with :func:`cosim.engine.master.simulate`.

    Gauss-Seidel, plant first, as ``wmr-cosim run``; ``injection(t)`` is added on the controller ->
    plant ``tau.*`` connections through the master's ``inject`` hook, just before the plant's
    fmi2SetReal. The recorded ``tau.*`` is the controller's output (recorded at the producer).

    Parameters
    ----------
    fmus : dict
        Paths with keys 'controller' and 'plant' (as from :func:`wmr_ismc.cosim.engine.runners.ensure_fmus`).

    Returns
    -------
    callable
        ``backend(scenario, step, stop_time, injection)`` as :func:`inprocess_backend`.
    """
    from ..engine import master  # fmpy loads only when the FMUs are used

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
        probed = _ProbedStepWarnings()
        master.log.addFilter(probed)
        try:
            master.simulate(paths, (n + 1) * step, step,
                            parameters={"controller": master.controller_values(sc.controller), "plant": dict(sc.plant)},
                            order=["plant", "controller"], record=FMU_RECORD,
                            on_rows=lambda block: rows.append(block[:, 1:].copy()), inject=inject)  # time dropped
        finally:
            master.log.removeFilter(probed)
        data = np.concatenate(rows)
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
        reference_rates(lm)
    except ValueError as error:
        log.warning("%s; the checks compare with the velocity loop only", error)
        return False
    return True


def step_check(scenario="paper-circle", channel="v", amplitude=0.02, stop_time=1.0, backend=inprocess_backend,
               step=None, lm=None):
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
    lm = lm or loop_model(sc, step=step)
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


def _window_gain(tau_applied, tau_c, minv, j, phasor):
    """-Q_c / Q of channel j: the wheel torques in acceleration units projected on the phasor (window, e^{-j w t})."""
    window, e = phasor
    q, qc = (tau_applied @ minv.T)[:, j], (tau_c @ minv.T)[:, j]
    return -np.sum(qc[window] * e) / np.sum(q[window] * e)


def frequency_check(scenario="paper-circle", channel="v", frequencies=(2.0, 5.0, 10.0, 20.0, 40.0), amplitude=0.05,
                    settle=1.5, periods=3, backend=inprocess_backend, step=None, lm=None):
    """Loop gain at the plant input measured with sinusoidal torque injections, against the linear model.

    For each frequency the injection is ``amplitude`` sin(w t) on one channel from t = 0; after
    ``settle`` seconds, an integer number of periods of q = Mbar_n^-1 tau_applied and
    q_c = Mbar_n^-1 tau_c minus an uninjected run are projected on e^{-j w t_k}; L = -Q_c / Q.

    The linear model, the discrete closed loop at the same step (the whole loop,
    :func:`full_closed_loop`, when the reference allows it, else the velocity loop), is given the
    same injection from its equilibrium and its q, q_c go through the same window and projection:
    the error (``gain_error_db``, ``phase_error_deg``) compares the two like with like. The window
    is finite and starts with the injection, so both carry the transient of the loop's modes;
    the lightly damped kinematic mode (paper-circle, paper's law: 1.32 rad/s, time constant 58 s)
    moves a two-period estimate at 2 rad/s by 0.49 dB from the steady-state L, in the linear model
    as in the FMUs. That difference of the window from the loop gain itself, L(e^{j w h}) of the
    discrete loop gain (:func:`full_loop_gain`, the kinematic law and the other channel closed),
    is reported as ``window_bias_db`` and ``window_bias_deg``, and the velocity loop alone's L
    for reference.
    """
    sc = check_scenario(scenario)
    lm = lm or loop_model(sc, step=step)
    h = lm.h
    j = CHANNELS.index(channel)
    minv = np.linalg.inv(lm.m_nominal)
    whole = has_whole_loop(lm)
    Lv = channel_loop_gain(lm, j, dt=True, aux_path=True)
    Ld = full_loop_gain(lm, j, dt=True, aux_path=True) if whole else Lv
    closed = full_closed_loop(lm, dt=True) if whole else mimo_closed_loop(lm, dt=True)
    inputs = [closed.input_labels.index(f"inj_{wheel}") for wheel in WHEELS]
    outputs = {name: [closed.output_labels.index(f"{name}_{wheel}") for wheel in WHEELS] for name in ("tau", "tau_c")}
    longest = max(settle + math.ceil(periods * 2 * math.pi / w / h) * h for w in frequencies)
    base = backend(sc, h, longest, None)
    rows = []
    for w in frequencies:
        n_per = periods * 2.0 * math.pi / w
        stop = settle + math.ceil(n_per / h) * h
        direction = _channel_torque(lm, channel, amplitude)
        run = backend(sc, h, stop, lambda t, w=w, direction=direction: direction * math.sin(w * t))
        n = len(run["time"])
        t = run["time"]
        window = (t >= settle) & (t < settle + n_per - 1e-12)
        phasor = (window, np.exp(-1j * w * t[window]))
        measured = _window_gain(run["tau_applied"] - base["tau_applied"][:n], run["tau_c"] - base["tau_c"][:n], minv, j,
                                phasor)
        U = np.zeros((closed.ninputs, n))
        U[inputs] = np.outer(direction, np.sin(w * t))
        y = ct.forced_response(closed, T=t, U=U).outputs
        windowed = _window_gain(y[outputs["tau"]].T, y[outputs["tau_c"]].T, minv, j, phasor)
        linear = freqresp(Ld, np.array([w]))[0]
        velocity = freqresp(Lv, np.array([w]))[0]
        rows.append({"omega": float(w), "gain_db_measured": float(20 * np.log10(abs(measured))),
                     "phase_deg_measured": float(np.degrees(np.angle(measured))),
                     "gain_db_linear": float(20 * np.log10(abs(linear))),
                     "phase_deg_linear": float(np.degrees(np.angle(linear))),
                     "gain_error_db": float(20 * np.log10(abs(measured) / abs(windowed))),
                     "phase_error_deg": float(np.degrees(np.angle(measured / windowed))),
                     "window_bias_db": float(20 * np.log10(abs(windowed) / abs(linear))),
                     "window_bias_deg": float(np.degrees(np.angle(windowed / linear))),
                     "gain_db_velocity_loop": float(20 * np.log10(abs(velocity))),
                     "phase_deg_velocity_loop": float(np.degrees(np.angle(velocity)))})
    return rows


def stability_check(scenario="paper-circle", h_star=None, factors=(0.9, 1.1), stop_time=3.0,
                    backend=inprocess_backend, lm=None):
    """Simulate the loop at steps h_star * factor and report the growth of the velocity error.

    h_star defaults to the largest stable step of the whole loop (of the velocity loop when the
    reference has no LTI error dynamics).

    The run starts on the reference and gets a torque pulse of 0.05 m/s2 (and rad/s2) on both
    channels over the first step; growth is max |nu - nu_base| over the last fifth of the run divided by
    the peak over the first fifth (< 1: decaying).
    """
    sc = check_scenario(scenario)
    lm = lm or loop_model(sc)
    whole = has_whole_loop(lm)
    if h_star is None:
        h_star = full_largest_stable_step(lm) if whole else largest_stable_step(lm)
    full = full_loop(lm) if whole else None
    velocity = velocity_loop(lm)
    rows = []
    for f in factors:
        h = h_star * f
        n = int(round(stop_time / h))
        stop = n * h
        pulse = _channel_torque(lm, "v", 0.05) + _channel_torque(lm, "w", 0.05)
        rho = velocity.spectral_radius(h)
        try:
            base = backend(sc, h, stop, None)
            run = backend(sc, h, stop, lambda t, h=h: pulse if t < h / 2 else (0.0, 0.0))
        except (Diverged, RunError):  # the controller refused a sample as diverged: a step past the torque limit's
            row = {"factor": float(f), "h": float(h), "spectral_radius": rho, "growth": math.inf, "saturated": True,
                   "final_deviation": math.inf}
        else:
            dev = np.abs(run["nu"] - base["nu"]).max(axis=1)
            fifth = max(1, (n + 1) // 5)
            first, last = dev[:fifth].max(), dev[-fifth:].max()
            saturated = bool(np.any(np.abs(run["tau_applied"]) >= lm.tau_max))
            row = {"factor": float(f), "h": float(h), "spectral_radius": rho, "growth": float(last / first),
                   "saturated": saturated, "final_deviation": float(dev[-1])}
        if whole:
            row["spectral_radius_whole_loop"] = full.spectral_radius(h)
        rows.append(row)
    return rows
