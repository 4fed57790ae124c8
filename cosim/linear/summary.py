"""Every figure of merit of a scenario's loop as one JSON-ready dict: :func:`compute`.

The models (loop, channel, two_wheel, nonlinear, whole_loop), their figures of merit (merit)
and the nonlinear checks (checks) are put together here; report.md, linear.json and the
figures are all written from this dict, so they agree by construction.
"""

import copy
import logging
import math

import numpy as np

from wmr_ismc.controller.parameters import kinematic_gains

from ..config import scenario as scenarios
from . import kinematic_modes
from .formats import LOOPS
from .channel import channel_closed_loop, channel_loop_gain
from .checks import (
    check_scenario,
    fmu_backend,
    frequency_check,
    has_whole_loop,
    inprocess_backend,
    stability_check,
    step_check,
)
from .loop import CHANNELS, FLOOR_MS, FLOOR_PM_DEG, WHEELS, frozen_reference, loop_model
from .merit import (
    SWEEPS,
    analytic_poles,
    closed_loop_poles,
    floor_merits,
    gain_sweep,
    largest_stable_step,
    largest_step_meeting_floors,
    mimo_merits,
    siso_merits,
    step_metrics,
    torque_limit_step,
)
from .nonlinear import linearized_loop
from .real_checks import margin_check, noise_check
from .real_loop import real_merits
from .two_wheel import mimo_closed_loop, mimo_loop_gain, velocity_loop
from .whole_loop import full_closed_loop, full_largest_stable_step, full_loop_gain

log = logging.getLogger(__name__)


SWEEP_FACTORS = (0.25, 0.5, 1.0, 2.0, 4.0)
QUICK_SWEEP_FACTORS = (0.5, 1.0, 2.0)
CHECK_FREQUENCIES = (2.0, 5.0, 10.0, 20.0, 40.0)  # rad/s, below and around the bandwidth
QUICK_CHECK_FREQUENCIES = (2.0, 20.0)
STEP_FACTORS = (0.9, 0.97, 1.03, 1.1)  # of the predicted largest stable step, co-simulated
QUICK_STEP_FACTORS = (0.9, 1.1)
BACKENDS = ("fmu", "inprocess")
BANDWIDTH_DB = -3
# the stages of compute(), in order, for a progress bar (report.analyze adds "figures")
STAGES = ("poles", "loop gains and margins", "step responses", "step-size sweep", "gain sweeps", "the whole loop",
          "the real loop", "nonlinear step checks", "nonlinear frequency checks", "nonlinear stability checks",
          "nonlinear noise and margin checks")


def _pole_pairs(poles):
    """Poles as [re, im] pairs (JSON has no complex numbers)."""
    return [[float(p.real), float(p.imag)] for p in np.sort_complex(np.asarray(poles, dtype=complex))]


def _rel_diff(a, b):
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))


def _agreement(lm):
    """Largest relative differences between the three constructions of the same loop."""
    omega = np.logspace(-1, 3, 9)
    cont = mimo_closed_loop(lm)
    lin = linearized_loop(lm)
    out = {"interconnect_vs_linearize": _rel_diff(lin(1j * omega), cont(1j * omega))}
    z = np.exp(1j * omega * lm.h)
    disc = mimo_closed_loop(lm, dt=True)
    worst_c, worst_d = 0.0, 0.0
    # loop input/output indices of channel j in the MIMO closed loop: r_j -> nu_j
    for j in range(2):
        hand = channel_closed_loop(lm, j)
        hand_d = channel_closed_loop(lm, j, dt=True)
        worst_c = max(worst_c, _rel_diff(np.squeeze(hand(1j * omega)[0, 0]), np.squeeze(cont(1j * omega)[j, j])))
        worst_d = max(worst_d, _rel_diff(np.squeeze(hand_d(z)[0, 0]), np.squeeze(disc(z)[j, j])))
    out["handbuilt_vs_interconnect"] = worst_c
    out["handbuilt_vs_interconnect_discrete"] = worst_d
    return out


def _euler_step_limit(poles):
    """Largest h with |1 + h p| < 1 for every continuous pole p: the forward-Euler stability limit."""
    lim = [-2.0 * p.real / abs(p) ** 2 for p in poles if p.real < 0.0]
    return float(min(lim))


def resolve_backend(backend, fmu_dir="build/fmus", runtime="native"):
    """The simulation backend of the nonlinear checks.

    Parameters
    ----------
    backend : {'fmu', 'inprocess'} or callable
        'fmu': co-simulate WMRController.fmu and WMRPlant.fmu (built into ``fmu_dir/<runtime>``
        when missing or stale); 'inprocess': the library loop; a callable is used as it is.
    runtime : {'native', 'python'}
        The FMUs of the 'fmu' backend ('native' falls back to 'python' where it cannot be built).
    """
    if callable(backend):
        return backend
    if backend == "inprocess":
        return inprocess_backend
    if backend == "fmu":
        from ..engine.runners import ensure_fmus, resolve_runtime
        return fmu_backend(ensure_fmus(fmu_dir, resolve_runtime(runtime)))
    raise ValueError(f"unknown backend {backend!r}; choose one of {', '.join(BACKENDS)} or pass a function")


def _whole_loop(lm):
    """Poles, largest stable step and loop gains of the whole loop (kinematic law closed)."""
    poles = np.linalg.eigvals(full_closed_loop(lm).A)
    disc = np.linalg.eigvals(full_closed_loop(lm, dt=True).A)
    loops = {}
    for name, aux_path in zip(LOOPS, (True, False)):
        loops[name] = {}
        for j, ch in enumerate(CHANNELS):
            loops[name][ch] = siso_merits(full_loop_gain(lm, j, aux_path=aux_path))
            loops[name][f"{ch}_discrete"] = siso_merits(full_loop_gain(lm, j, dt=True, aux_path=aux_path))
    return {"poles": _pole_pairs(poles), "discrete_spectral_radius": float(np.abs(disc).max()),
            "h_stable": full_largest_stable_step(lm), "loops": loops}


def analysed(scenario, law=None):
    """(scenario analysed, frozen point or None, kinematic modes over the scenario's own reference) of
    ``scenario`` run with ``law`` (default its own)."""
    sc = scenario if isinstance(scenario, scenarios.Scenario) else scenarios.load(scenario)
    if law is not None:
        sc = sc.replace(controller={"law": law})
    modes = kinematic_modes.modes_of(sc.controller, sc.stop_time)
    sc, frozen = frozen_reference(sc)
    return sc, frozen, modes


# (the velocity loop's parameters, quick) -> its figures of merit: the velocity loop is the dynamic law's, the same
# for every kinematic law of a scenario whose reference it is analysed at (paper-circle's two laws), so an
# analysis of both computes them once
_VELOCITY_MERITS = {}
VELOCITY_MERITS_KEPT = 8


def _velocity_loop_merits(lm, quick, stage):
    """The figures of merit of the velocity loop of ``lm`` alone (poles, loop gains, steps, step sizes but the
    torque-limit bound, gain sweeps), computed once per velocity loop; ``stage`` as compute's ``progress``."""
    key = (lm.velocity_key(), quick)
    if key in _VELOCITY_MERITS:
        for name in STAGES[:5]:
            stage(name)
        return _VELOCITY_MERITS[key]
    stage(STAGES[0])
    cont_poles = closed_loop_poles(lm)
    disc_poles = closed_loop_poles(lm, dt=True)
    out = {"poles": {"continuous": _pole_pairs(cont_poles), "discrete": _pole_pairs(disc_poles),
                     "discrete_spectral_radius": float(np.abs(disc_poles).max())}}
    try:
        out["poles"]["analytic"] = {ch: _pole_pairs(analytic_poles(lm, j)) for j, ch in enumerate(CHANNELS)}
    except ValueError:
        pass
    out["agreement"] = _agreement(lm)
    stage(STAGES[1])
    loops = {}
    for name, aux_path in zip(LOOPS, (True, False)):
        entry = {}
        for j, ch in enumerate(CHANNELS):
            entry[ch] = siso_merits(channel_loop_gain(lm, j, aux_path=aux_path))
            entry[f"{ch}_discrete"] = siso_merits(channel_loop_gain(lm, j, dt=True, aux_path=aux_path))
        for wheel in WHEELS:
            entry[f"{wheel}_wheel"] = siso_merits(mimo_loop_gain(lm, aux_path=aux_path, broken=(wheel,)))
        entry["both"] = mimo_merits(mimo_loop_gain(lm, aux_path=aux_path))
        entry["both_discrete"] = mimo_merits(mimo_loop_gain(lm, dt=True, aux_path=aux_path))
        loops[name] = entry
    out["loops"] = loops
    stage(STAGES[2])
    out["steps"] = {ch: {"continuous": step_metrics(lm, j), "discrete": step_metrics(lm, j, dt=True)}
                    for j, ch in enumerate(CHANNELS)}
    stage(STAGES[3])
    h_stable = largest_stable_step(lm)
    sizes = {"h_stable": h_stable, "h_stable_euler": _euler_step_limit(cont_poles)}
    for name, aux_path in zip(LOOPS, (True, False)):
        sizes[f"h_floor_{name}"] = largest_step_meeting_floors(lm, h_stable, aux_path=aux_path)
    grid = np.concatenate([np.logspace(-4, math.log10(0.9 * h_stable), 6 if quick else 12),
                           [0.99 * h_stable, 1.05 * h_stable]])
    sweep = []
    loop = velocity_loop(lm)
    for hh in grid:
        row = {"h": float(hh), "spectral_radius": loop.spectral_radius(hh)}
        for name, aux_path in zip(LOOPS, (True, False)):
            pm, ms, _ = floor_merits(lm, hh, aux_path=aux_path, loop=loop)
            row[f"pm_deg_{name}"], row[f"ms_{name}"] = pm, ms
        sweep.append(row)
    sizes["sweep"] = sweep
    out["step_size"] = sizes
    stage(STAGES[4])
    out["gain_sweeps"] = {p: gain_sweep(lm, p, QUICK_SWEEP_FACTORS if quick else SWEEP_FACTORS) for p in SWEEPS}
    while len(_VELOCITY_MERITS) >= VELOCITY_MERITS_KEPT:
        _VELOCITY_MERITS.pop(next(iter(_VELOCITY_MERITS)))
    _VELOCITY_MERITS[key] = out
    return out


def compute(scenario="paper-circle", quick=False, backend="fmu", law=None, progress=None):
    """Every figure of merit of the loop of ``scenario`` with its law (or ``law``), as a JSON-ready dict, and the
    loop model analysed (whose models, built once, the figures reuse).

    A reference whose (v_d, w_d) vary is analysed, and checked through the backend, at its frozen
    point with the slowest kinematic modes (:func:`cosim.linear.loop.frozen_reference`).

    Parameters
    ----------
    scenario : str or cosim.config.scenario.Scenario
    quick : bool
        Fewer sweep points and nonlinear checks (for tests).
    backend : {'fmu', 'inprocess'} or callable
        Simulation backend for the nonlinear checks (see :func:`resolve_backend`).
    law : {'damped', 'paper'}, optional
        The kinematic law to analyse, with its gains in the scenario (default the scenario's law).
    progress : callable(stage), optional
        Called with each name of :data:`STAGES` as that stage starts.
    """
    stage = progress or (lambda name: None)
    backend = resolve_backend(backend)
    sc, frozen, modes = analysed(scenario, law)
    lm = loop_model(sc)
    h = lm.h
    d = {"scenario": lm.scenario, "law": sc.controller["law"], "frozen": frozen,
         "kinematic_gains": dict(zip(("k1", "k2", "k3", "beta1", "beta2"), kinematic_gains(sc.controller))),
         "sample_time_s": h, "backend": getattr(backend, "__name__", str(backend)),
         "floors": {"pm_deg": FLOOR_PM_DEG, "ms": FLOOR_MS}, "bandwidth_db": BANDWIDTH_DB,
         "operating_point": {"v": lm.nu_op[0], "w": lm.nu_op[1], "tau_right": lm.tau_op[0], "tau_left": lm.tau_op[1],
                             "s_v": lm.s_op[0], "s_w": lm.s_op[1], "K_v": lm.k_lin[0], "K_w": lm.k_lin[1],
                             "tau_max": lm.tau_max},
         "gains": {"c_v": lm.c[0], "c_w": lm.c[1], "lambda1": lm.lambda1, "lambda2": lm.lambda2, "k_tanh": lm.k_tanh,
                   "L_v": lm.gain[0], "L_w": lm.gain[1], "k_eps": lm.k_eps, "k_s": lm.k_s}}
    log.info("linear analysis of %s at h = %g s", lm.scenario, h)
    velocity = copy.deepcopy(_velocity_loop_merits(lm, quick, stage))  # the caller's to change
    d.update({key: velocity[key] for key in ("poles", "agreement", "loops")}, kinematic_modes=modes)
    whole = has_whole_loop(lm)
    stage(STAGES[5])
    if whole:
        d["whole_loop"] = _whole_loop(lm)
    stage(STAGES[6])
    d["real_loop"] = real_merits(lm)
    sizes = velocity["step_size"]
    h_stable = sizes["h_stable"]
    bound = dict(zip(("h_bound_torque_limit", "h_bound_torque_limit_set_by"), torque_limit_step(lm)))
    d.update(steps=velocity["steps"], step_size={"h_stable": h_stable, "h_stable_euler": sizes["h_stable_euler"],
                                                 **bound, **{k: v for k, v in sizes.items() if k.startswith("h_floor")},
                                                 "sweep": sizes["sweep"]},
             gain_sweeps=velocity["gain_sweeps"])
    # nonlinear checks with the backend
    nl = {"step": {}, "frequency": {}, "stability": None}
    stage(STAGES[7])
    checked = loop_model(check_scenario(sc))  # the checks' scenario starts on the reference; one model for all
    for ch in CHANNELS:
        r = step_check(sc, channel=ch, stop_time=0.5 if quick else 1.0, backend=backend, lm=checked)
        nl["step"][ch] = {k: r[k] for k in ("amplitude", "saturated", "whole_loop", "max_error_ratio", "nu_error_ratio",
                                            "max_error_ratio_velocity_loop", "nu_error_ratio_velocity_loop")}
        nl["step"][ch]["series"] = {k: np.asarray(r[k]).tolist() for k in ("time", "qc_linear", "qc_nonlinear")}
    freqs = QUICK_CHECK_FREQUENCIES if quick else CHECK_FREQUENCIES
    stage(STAGES[8])
    for ch in CHANNELS:
        nl["frequency"][ch] = frequency_check(sc, channel=ch, frequencies=freqs, backend=backend,
                                              periods=2 if quick else 3, lm=checked)
    h_star = d["whole_loop"]["h_stable"] if whole else h_stable
    stage(STAGES[9])
    nl["stability"] = stability_check(sc, h_star=h_star, stop_time=1.5 if quick else 3.0,
                                      factors=QUICK_STEP_FACTORS if quick else STEP_FACTORS, backend=backend,
                                      lm=checked)
    stage(STAGES[10])
    nl["noise"] = noise_check(sc, backend, stop_time=1.5 if quick else 5.5)
    nl["margins"] = margin_check(sc, backend, stop_time=2.0 if quick else 3.0)
    d["nonlinear"] = nl
    return d, lm
