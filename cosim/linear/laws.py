"""Both kinematic laws side by side: which laws a scenario asks for, and the summary table of the report.

A scenario asks for its own law and for every other kinematic law whose gains it sets (paper-circle
runs the paper's law and sets gains for the damped one too). The summary is one row per figure of
merit (:data:`SUMMARY_ROWS`), one column per law, every number from the dicts of
:func:`cosim.linear.summary.compute`; a further figure is one more row.
"""

from wmr_ismc.controller.parameters import KINEMATIC_LAWS, LAW_GAINS

from .loop import CHANNELS
from .formats import fmt, fmt_pole
from .real_loop import JITTER_SHARE


def laws_of(sc):
    """The kinematic laws a scenario asks for: its own first, then those whose gains it sets."""
    own = sc.controller["law"]
    if own not in KINEMATIC_LAWS:
        raise ValueError(f"linear analysis is of the kinematic laws ({', '.join(KINEMATIC_LAWS)}), but scenario "
                         f"{sc.name!r} runs law = {own!r}; `--controller damped` analyses the default law on it")
    return [own] + [law for law in KINEMATIC_LAWS if law != own and set(LAW_GAINS[law]) & sc.given]


def _worst(d, key, pick, discrete):
    """The worst of a figure over the two channels of the whole loop as wired (the velocity loop without one),
    of the discrete loop at the scenario's step or of the continuous one."""
    loops = d["whole_loop"]["loops"]["as_wired"] if "whole_loop" in d else d["loops"]["as_wired"]
    return pick(loops[f"{ch}_discrete" if discrete else ch][key] for ch in CHANNELS)


def _slowest(poles):
    return fmt_pole(max(poles, key=lambda p: p[0]))


def _fmu_errors(d, key):
    return max((r[key] for rows in d["nonlinear"]["frequency"].values() for r in rows), key=abs)


def _step_limit(d):
    rows = d["nonlinear"]["stability"]
    below = max(r["growth"] for r in rows if r["factor"] < 1.0)
    above = min(r["growth"] for r in rows if r["factor"] > 1.0)
    return f"growth {fmt(below)} below, {fmt(above)} above"


def _real(d, key, pick):
    """The worst of a figure of the real loop over its channels, or UNSTABLE."""
    rl = d["real_loop"]
    if not all(rl[ch]["stable"] for ch in CHANNELS):
        return "UNSTABLE"
    return fmt(pick(rl[ch][key] for ch in CHANNELS))


def _point(d):
    if d["frozen"] is None:
        return "the reference itself (constant v_d, w_d)"
    f = d["frozen"]
    return f"frozen at v_d = {fmt(f['v_d'])} m/s, w_d = {fmt(f['w_d'])} rad/s (a {f['kind']})"


# (label, figure of merit of one law's dict)
SUMMARY_ROWS = (
    ("gains k1, k2, k3, beta1, beta2", lambda d: ", ".join(fmt(v) for v in d["kinematic_gains"].values())),
    ("operating point analysed", _point),
    ("slowest kinematic mode (1/s)", lambda d: fmt_pole(
        [d["kinematic_modes"]["modes"][0]["real"], d["kinematic_modes"]["modes"][0]["imag"]])),
    ("its damping", lambda d: fmt(d["kinematic_modes"]["modes"][0]["damping"])),
    ("decay bound of the slowest mode, the trace over the modes (1/s)",
     lambda d: fmt(d["kinematic_modes"]["decay_bound"])),
    ("slowest pole of the whole loop (1/s)",
     lambda d: _slowest(d["whole_loop"]["poles"]) if "whole_loop" in d else "n/a"),
    ("PM, worst channel, as wired, discrete at the step (deg)", lambda d: fmt(_worst(d, "pm_deg", min, True))),
    ("PM, worst channel, as wired, continuous (deg)", lambda d: fmt(_worst(d, "pm_deg", min, False))),
    ("lower GM, worst channel, discrete", lambda d: fmt(_worst(d, "gm_lower", max, True))),
    ("Ms, worst channel, discrete", lambda d: fmt(_worst(d, "ms", max, True))),
    ("bandwidth, smallest, discrete (rad/s)", lambda d: fmt(_worst(d, "bandwidth", min, True))),
    ("largest stable step, small signal (s)",
     lambda d: fmt(d["whole_loop"]["h_stable"] if "whole_loop" in d else d["step_size"]["h_stable"])),
    ("the step limit through the backend", _step_limit),
    ("frequency response vs the backend: largest gain error (dB)", lambda d: fmt(_fmu_errors(d, "gain_error_db"))),
    ("frequency response vs the backend: largest phase error (deg)", lambda d: fmt(_fmu_errors(d, "phase_error_deg"))),
    ("real loop: delay margin, worst channel (s)", lambda d: _real(d, "delay_margin_s", min)),
    ("real loop: disk margin, worst channel", lambda d: _real(d, "disk_margin", min)),
    (f"real loop: noise RMS for a jitter of {fmt(JITTER_SHARE)} tau_max, worst channel",
     lambda d: _real(d, "noise_for_jitter", min)),
    ("torque step vs the backend: worst error / step",
     lambda d: fmt(max(r["max_error_ratio"] for r in d["nonlinear"]["step"].values()))),
)


def side_by_side(ds):
    """The summary table (Markdown lines) of the laws' dicts ``ds`` ({law: dict})."""
    lines = ["| | " + " | ".join(f"{law} law" for law in ds) + " |", "|---" * (len(ds) + 1) + "|"]
    lines += [f"| {label} | " + " | ".join(row(d) for d in ds.values()) + " |" for label, row in SUMMARY_ROWS]
    return lines
