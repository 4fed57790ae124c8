"""The paper's claims on full closed-loop runs of the in-process reference loop."""

import math

import numpy as np
import pytest

from wmr_ismc.controller import check
from wmr_ismc.controller.parameters import DEFAULTS
from wmr_ismc.cosim.engine import inprocess
from wmr_ismc.cosim.engine.errors import RunError
from wmr_ismc.cosim.records import metrics
from wmr_ismc.cosim.config import scenario


def simulate(sc):
    """Every communication point of a run as a structured array (recording at every step)."""
    rows = []
    inprocess.run(sc.replace(record_interval=sc.step), on_row=lambda t, values: rows.append((t, *values)))
    return np.rec.fromrecords(rows, names=("time",) + inprocess.RECORDED)


@pytest.fixture(scope="module")
def paper():
    return simulate(scenario.load("paper-circle"))


@pytest.fixture(scope="module")
def paper_no_aux():
    return simulate(scenario.load("paper-circle").replace(controller={"switch.aux": False}))


def summary(data):
    return metrics.summarize(data, tau_max=0.7)


def test_paper_circle_tracks_to_millimetres(paper):
    t = paper["time"]
    position = np.hypot(paper["error.x"], paper["error.y"])
    assert position[t >= 30].max() <= 0.005
    assert np.abs(paper["error.theta"][t >= 30]).max() <= 0.01
    assert position[t >= 20].max() < 0.01


def test_paper_circle_respects_the_limits_at_every_step(paper):
    """|v| <= v_max; the controller's saturation model is what the plant applied (each applied torque the last
    command clipped to +-0.7 N m: what the anti-windup and the auxiliary system with aux.applied_torque = 'model'
    assume), its flag is set exactly where its command exceeds the limit, and once started its command is within
    the limit (measured: saturated until 1.83 s, |tau| <= 0.148 N m from 10 s on)."""
    assert np.abs(paper["velocity.v"]).max() <= 1.0
    command = np.stack([paper["tau.right"], paper["tau.left"]])
    applied = np.stack([paper["tau_applied.right"], paper["tau_applied.left"]])
    assert np.array_equal(applied[:, 1:], np.clip(command[:, :-1], -0.7, 0.7))
    over = (np.abs(command) > 0.7).any(axis=0)
    assert over.any() and np.array_equal(paper["saturated"].astype(bool), over)
    assert np.abs(command[:, paper["time"] >= 5.0]).max() <= 0.7


def test_phi_filters_stay_within_sigma(paper):
    """(15): |phi1| < sigma1 and |phi2| < sigma2; phi = nu_r - (v_d, w_d + sigma3 v_d g) is not recorded,
    so check v_r - v_d = phi1 directly."""
    sigma1 = 0.3
    assert np.abs(paper["virtual.v"] - paper["reference.v"]).max() < sigma1


def test_observer_improves_late_tracking(paper):
    without = simulate(scenario.load("paper-circle").replace(controller={"switch.observer": False}))
    assert summary(paper)["pos_err_late_max_m"] < summary(without)["pos_err_late_max_m"]


def test_auxiliary_system_halves_the_torque_excess_with_tracking_no_worse(paper, paper_no_aux):
    on, off = summary(paper), summary(paper_no_aux)
    assert on["tau_excess_integral_Nms"] <= 0.5 * off["tau_excess_integral_Nms"]
    assert on["pos_err_late_max_m"] <= 1.01 * off["pos_err_late_max_m"]
    assert on["heading_err_late_max_rad"] <= 1.01 * off["heading_err_late_max_rad"]


def test_without_anti_windup_the_literal_law_diverges():
    """The integrators wind up under the torque limit until the controller refuses a sample as diverged
    (controller/step_bound.py: speeds or command beyond the limits that follow from the limits)."""
    with pytest.raises(RunError, match="the loop has diverged"):
        simulate(scenario.load("paper-circle").replace(
            stop_time=20.0, controller={"switch.anti_windup": False, "switch.aux": False}))


@pytest.mark.parametrize("law, bound", [("paper", 0.01), ("damped", 0.03)])
def test_observer_estimates_the_disturbance_after_two_seconds(law, bound):
    """The paper's law (observer gain 1000): within the paper's 0.01 N m of the paper's 0.10 N m disturbance from
    2 s on. The default law's observer runs at its placed velocity loop's rate (L = p^2 = 64), slower so that
    speed noise stays out of the estimate: within 0.03 N m (docs/derivation.md section 17)."""
    data = simulate(scenario.load("observer-check").replace(controller={"law": law}))
    late = data["time"] >= 2.0
    error = np.maximum(np.abs(data["estimate.right"] - data["disturbance.right"]),
                       np.abs(data["estimate.left"] - data["disturbance.left"]))
    assert error[late].max() <= bound
    assert np.abs(np.stack([data["tau.right"], data["tau.left"]])).max() < 0.7  # no saturation involved


def test_model_mismatch_still_converges():
    s = summary(simulate(scenario.load("model-mismatch")))
    assert s["pos_err_late_max_m"] < 0.01
    assert s["heading_err_late_max_rad"] < 0.02


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_heading_error_near_pi_converges_without_chattering_or_a_full_turn(sign):
    """theta_e(0) = sign (pi - 0.05) on the paper circle. The law uses theta_e wrapped to (-pi, pi]:
    it turns towards the nearer side as seen at each instant. With w_d = 0.3 rad/s and the robot at
    rest, theta_e = pi - 0.05 is pushed past pi within 0.2 s, so it then turns the other way; it must
    cross +-pi at most once (no chattering) and never unwind a full turn."""
    sc = scenario.load("paper-circle").replace(plant={
        "initial.x": 2.0, "initial.y": 0.0, "initial.theta": math.pi / 2 - sign * (math.pi - 0.05)})
    data = simulate(sc)
    heading = data["error.theta"]
    assert heading[0] == pytest.approx(sign * (math.pi - 0.05))
    assert np.count_nonzero(np.abs(np.diff(heading)) > math.pi) <= 1
    assert abs(np.unwrap(heading)[-1] - heading[0]) < math.pi + 0.2
    assert summary(data)["pos_err_late_max_m"] < 0.01


@pytest.fixture(scope="module")
def damped():
    """The paper's experiment with the default law and the gains paper-circle gives it (it runs the paper's)."""
    gains = {"law": "damped"}
    return simulate(scenario.load("paper-circle").replace(controller=gains)), gains


def test_default_law_keeps_the_paper_start(damped, paper):
    """The floors for the paper's own start: late error <= 5 mm, heading <= 0.01 rad, within 1 cm from <= 16.5 s,
    limits kept (the commanded torque within 0.7 N m, |v| <= 1 m/s); and no worse than the paper's law on any of
    these."""
    data, _ = damped
    mine, theirs = summary(data), summary(paper)
    assert mine["pos_err_late_max_m"] <= min(0.005, theirs["pos_err_late_max_m"])
    assert mine["heading_err_late_max_rad"] <= min(0.01, theirs["heading_err_late_max_rad"])
    assert mine["settle_time_1cm_s"] <= min(16.5, theirs["settle_time_1cm_s"])
    # the law's own command, not what the plant clips: the planned join keeps it within the limit (measured 0.588 N m)
    assert mine["tau_commanded_abs_max_Nm"] <= 0.7 and mine["v_abs_max_mps"] <= 1.0


def test_default_law_auxiliary_system_halves_the_torque_excess(damped):
    data, gains = damped
    off = summary(simulate(scenario.load("paper-circle").replace(controller={**gains, "switch.aux": False})))
    assert summary(data)["tau_excess_integral_Nms"] <= 0.5 * off["tau_excess_integral_Nms"]


def test_paper_k2_is_rejected_against_one_metre_per_second():
    with pytest.raises(check.ConstraintError, match=r"\(25\.1\)"):
        check.enforce({"law": "paper", "paper.k2": 0.2}, t_end=40.0)


def test_default_gains_pass_the_parameter_check_with_margins():
    rows = check.enforce({}, t_end=40.0)
    enforced = [r for r in rows if r.enforced]
    assert len(enforced) == 7 and all(check.margin(r) >= 0 for r in enforced)
    v_limit = next(r for r in rows if r.label == "(25.1)")
    sigma1 = 1 / (2 * DEFAULTS["damped.k2"] * DEFAULTS["damped.beta1"])
    assert v_limit.value == pytest.approx(0.6 + sigma1)  # v_d + sigma1 of the default law


def test_override_runs_a_violating_set_with_a_warning(caplog):
    check.enforce({"law": "paper", "paper.k2": 0.2}, t_end=40.0, override=True)
    assert "(25.1)" in caplog.text and "override" in caplog.text


def test_nan_gain_is_rejected_by_name():
    with pytest.raises(ValueError, match="gain.lambda2"):
        scenario.load("paper-circle").replace(controller={"gain.lambda2": math.nan})


def test_a_csv_reference_shorter_than_the_run_is_refused_with_the_remedy_that_fits(tmp_path):
    path = tmp_path / "short.csv"
    path.write_text("".join(f"{t / 10},{0.06 * t},0\n" for t in range(11)))  # 1 s along x at 0.6 m/s
    params = {"trajectory.kind": "csv", "trajectory.file": str(path)}
    with pytest.raises(check.ConstraintError, match="ends at t = 1 s, before the stop time 40 s: shorten the run "
                                                    r".*or extend the reference's samples to t >= 40 s") as error:
        check.enforce(params, t_end=40.0)
    assert error.value.cause == "stop" and "tune" not in str(error.value)  # gains cannot lengthen a path
    with pytest.raises(check.ConstraintError, match="shorten the run"):
        check.enforce(params, t_end=40.0, override=True)  # an override cannot run past the path's end
    assert next(r for r in check.conditions(params, 40.0) if r.label == "stop").value == pytest.approx(1.0)
