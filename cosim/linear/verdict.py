"""The verdict at the top of report.md: stable or not at the scenario's step, the margins against the
floors, the largest stable step, the slowest kinematic mode, and what to do when something fails.

:func:`assess` computes it from the dict of :func:`cosim.linear.summary.compute` into a dict that goes
into linear.json too, so every number of the verdict is one of linear.json (tests/cosim/test_linear.py).
"""

from .loop import CHANNELS
from .formats import fmt

DAMPING_FLOOR = 0.1  # a slowest kinematic mode damped less than this rings for many periods: tune the gains
MARGINS = ("pm_deg", "gm_upper", "gm_lower", "ms")


def assess(d, scenario, law_flag=""):
    """The verdict of the analysis ``d``; ``scenario`` is what the user named and ``law_flag`` the
    ``--controller X`` of a law other than the scenario's own (both filled into the advice)."""
    whole = "whole_loop" in d
    loops = (d["whole_loop"] if whole else d)["loops"]["as_wired"]
    radius = d["whole_loop"]["discrete_spectral_radius"] if whole else d["poles"]["discrete_spectral_radius"]
    h_stable = d["whole_loop"]["h_stable"] if whole else d["step_size"]["h_stable"]
    floors = d["floors"]
    margins = {ch: {k: loops[f"{ch}_discrete"][k] for k in MARGINS} for ch in CHANNELS}
    weak = [ch for ch, m in margins.items() if not (m["pm_deg"] >= floors["pm_deg"] and m["ms"] <= floors["ms"])]
    slowest = max(d["kinematic_modes"]["modes"], key=lambda m: m["real"])
    best = max(((param, r) for param, rows in d["gain_sweeps"].items() for r in rows), key=lambda pr: pr[1]["pm_deg"])
    return {"scenario": str(scenario), "law_flag": law_flag, "model": "whole loop" if whole else "velocity loop", "stable": radius < 1.0,
            "spectral_radius": radius, "distance_from_one": abs(1.0 - radius), "h": d["sample_time_s"],
            "h_stable": h_stable,
            "h_stable_over_h": h_stable / d["sample_time_s"], "h_floor": d["step_size"]["h_floor_as_wired"],
            "h_bound": d["step_size"]["h_bound_torque_limit"],
            "margins": margins, "meets_floors": not weak, "weak_channels": weak, "slowest_mode": slowest,
            "damping_floor": DAMPING_FLOOR, "best_pm": {"gain": best[0], "factor": best[1]["factor"],
                                                        "pm_deg": best[1]["pm_deg"]},
            "real_loop": _real_loop(d["real_loop"], floors)}


def _real_loop(rl, floors):
    """What the verdict says of the real loop: stable or not; its margins against the floors; its worst channel's
    delay margin and disk margin; the noise level that makes a torque jitter of rl['jitter_share'] tau_max."""
    unstable = [ch for ch in CHANNELS if not rl[ch]["stable"]]
    if unstable:
        return {"stable": False, "unstable_channels": unstable}
    worst = {key: min((rl[ch][key], ch) for ch in CHANNELS) for key in ("delay_margin_s", "disk_margin")}
    samples = rl[worst["delay_margin_s"][1]]["delay_margin_samples"]
    weak = [ch for ch in CHANNELS if not (rl[ch]["pm_deg"] >= floors["pm_deg"] and rl[ch]["ms"] <= floors["ms"])]
    return {"stable": True, "pm_deg": {ch: rl[ch]["pm_deg"] for ch in CHANNELS},
            "ms": {ch: rl[ch]["ms"] for ch in CHANNELS}, "meets_floors": not weak, "weak_channels": weak,
            "delay_margin_s": worst["delay_margin_s"][0], "delay_margin_samples": samples,
            "delay_channel": worst["delay_margin_s"][1], "disk_margin": worst["disk_margin"][0],
            "noise_for_jitter": {ch: rl[ch]["noise_for_jitter"] for ch in CHANNELS},
            "jitter_share": rl["jitter_share"]}


def render(v, floors):
    """Markdown lines of the verdict ``v`` from :func:`assess` (numbers only through :func:`fmt`)."""
    h = fmt(v["h"])
    floor_text = (f"(PM >= {fmt(floors['pm_deg'])} deg, Ms <= {fmt(floors['ms'])})")
    if v["stable"]:
        weak = ", ".join(v["weak_channels"])
        lines = [f"**Verdict: stable** at the scenario's step h = {h} s (discrete {v['model']}: its largest pole "
                 f"magnitude |z| is {fmt(v['distance_from_one'])} below the stability limit 1); the margins at the plant input (as wired, discrete) "
                 + ("meet the floors " if v["meets_floors"] else f"are below the floors on channel {weak} ")
                 + floor_text + ".", "",
                 "| channel | PM, discrete (deg) | GM up, discrete | GM down, discrete | Ms, discrete |",
                 "|---|---|---|---|---|"]
        lines += [f"| {ch} | " + " | ".join(fmt(m[k]) for k in MARGINS) + " |" for ch, m in v["margins"].items()]
    else:
        lines = [f"**Verdict: UNSTABLE** at the scenario's step h = {h} s (discrete {v['model']}: max abs z = "
                 f"{fmt(v['spectral_radius'])}, not below 1): the loop diverges, and margins do not apply "
                 f"{floor_text}."]
    lines += ["", _real_loop_sentence(v["real_loop"])]
    mode = v["slowest_mode"]
    mode_text = f"{fmt(mode['real'])} +- {fmt(mode['imag'])}j" if mode["imag"] else fmt(mode["real"])
    lines += ["", f"Largest stable step {fmt(v['h_stable'])} s ({fmt(v['h_stable_over_h'])} times h) about the "
                  f"operating point, {fmt(v['h_bound'])} s under the torque limit (the controller's step.max); the "
                  f"floors hold up to h = {fmt(v['h_floor'])} s. Slowest kinematic mode {mode_text} 1/s, damping "
                  f"{fmt(mode['damping'])}, time constant {fmt(mode['time_constant_s'])} s: the pose error's "
                  "slowest decay along this reference.", "",
              "**What to do:** " + " ".join(a[0].upper() + a[1:] for a in _advice(v)), ""]
    return lines


def _real_loop_sentence(r):
    if not r["stable"]:
        return (f"**The real loop is UNSTABLE** on channel {', '.join(r['unstable_channels'])}: with the scenario's "
                "measurement delay, actuator lag and speed measurement the velocity loop diverges (its section below).")
    noise, pm, ms = r["noise_for_jitter"], r["pm_deg"], r["ms"]
    floors = "meet the floors" if r["meets_floors"] else f"are below the floors on channel {', '.join(r['weak_channels'])}"
    return (f"The real loop (speed estimate, delay, lag, encoders) is stable and its margins {floors} (PM "
            f"{fmt(pm['v'])}, {fmt(pm['w'])} deg, Ms {fmt(ms['v'])}, {fmt(ms['w'])} on v, w): delay margin "
            f"{fmt(r['delay_margin_s'])} s ({fmt(r['delay_margin_samples'])} samples, channel {r['delay_channel']}), "
            f"disk margin {fmt(r['disk_margin'])}; speed noise of RMS {fmt(noise['v'])} m/s on v or "
            f"{fmt(noise['w'])} rad/s on w makes a torque jitter of {fmt(r['jitter_share'])} tau_max.")


def _advice(v):
    command = f"wmr-cosim tune --scenario {v['scenario']}{v['law_flag']}"
    tune = f"`{command}`"
    said = []
    if not v["stable"]:
        said.append(f"the loop diverges at h = {fmt(v['h'])} s: set a step below {fmt(v['h_stable'])} s, at most "
                    f"{fmt(v['h_bound'])} s for a start under the torque limit (`step` in the scenario file), or "
                    f"`{command} --step {fmt(v['h'])}` for gains that work at this step.")
    elif v["h"] > v["h_bound"]:
        said.append(f"stable about the operating point, but the step is beyond the controller's bound under the "
                    f"torque limit, {fmt(v['h_bound'])} s: a saturated start may diverge; set a shorter step or "
                    f"`{command} --step {fmt(v['h'])}`.")
    elif not v["meets_floors"]:
        best = v["best_pm"]
        said.append(f"stable, but with little margin for model error and delay: keep the step at most "
                    f"{fmt(v['h_floor'])} s; of the gain sweeps below, {best['gain']} x{fmt(best['factor'])} "
                    f"gives the most phase margin ({fmt(best['pm_deg'])} deg).")
    mode = v["slowest_mode"]
    if mode["real"] >= 0:
        said.append(f"the kinematic gains do not converge along this reference: {tune} chooses gains that do.")
    elif mode["damping"] < v["damping_floor"]:
        said.append(f"the kinematic gains leave a mode damped less than {fmt(v['damping_floor'])}, so the pose "
                    f"error rings for a long time: {tune} chooses better damped gains.")
    if not said:
        said.append("nothing: the loop is stable with margin at this step. The analysis is linear about the "
                    "reference without saturation; the start-up under the torque limit is judged by `wmr-cosim run`.")
    return said
