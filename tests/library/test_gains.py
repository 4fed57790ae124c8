"""Gains belong to a law; a scenario without gains gets the closed-form choice for its reference (every ordinary path runs without a gain set by hand)."""

import math

import numpy as np
import pytest

from wmr_ismc.controller import check, gains, trajectories
from wmr_ismc.controller.kinematic import filter_sigmas
from wmr_ismc.controller.parameters import DEFAULTS, LAW_GAINS, kinematic_gains, resolve
from wmr_ismc.cosim.config import scenario
from wmr_ismc.cosim.engine import inprocess, master
from wmr_ismc.cosim.linear.kinematic_modes import kinematic_modes

REFERENCES = [
    {"trajectory.kind": "line", "trajectory.speed": 0.2},
    {"trajectory.kind": "line", "trajectory.speed": 0.3, "trajectory.heading": 1.0},
    {"trajectory.kind": "line", "trajectory.speed": 0.5},
    {"trajectory.kind": "circle", "trajectory.radius": 2.0, "trajectory.rate": 0.3},
    {"trajectory.kind": "circle", "trajectory.radius": 0.8, "trajectory.rate": -0.5},
    {"trajectory.kind": "figure-eight", "trajectory.radius": 2.0, "trajectory.rate": 0.2},
    {"trajectory.kind": "figure-eight", "trajectory.radius": 1.5, "trajectory.rate": 0.25},
]


def bounds_of(params, t_end=40.0):
    return check.trajectory_bounds(trajectories.from_parameters(resolve(params)), 0.0, t_end)


@pytest.mark.parametrize("law", ["damped", "paper"])
@pytest.mark.parametrize("ref", REFERENCES, ids=lambda r: f"{r['trajectory.kind']}-{r.get('trajectory.speed', '')}"
                                                           f"{r.get('trajectory.rate', '')}")
def test_the_closed_form_meets_25_with_its_margin_and_stable_modes(ref, law):
    chosen = gains.closed_form(law, bounds_of(ref), resolve(ref))
    params = {**ref, "law": law, **chosen}
    for c in check.conditions(params, 40.0):
        if c.label.startswith("(25"):
            assert check.margin(c) >= gains.MARGIN * abs(c.bound) - 1e-12, (c, chosen)
    b = bounds_of(ref)
    for v, w in ((b.v_d_min, 0.0), (b.v_d_max, 0.0), (b.v_d_min, b.w_d_max)):
        k1, k2, k3, beta1, beta2 = kinematic_gains(resolve(params))
        assert kinematic_modes(k1, k2, k3, v, w, (beta1, beta2))[0].real < 0


def test_the_closed_form_by_hand_on_a_line():
    """v = 0.3 m/s, default limits: sigma1 = v - (1 + m) v_min (25.2 binds), beta1 = 6 sigma1, and the lateral
    cubic has the triple root -p with p the largest that (25.3) and (25.5) allow, at most 1.2 /s."""
    chosen = gains.closed_form("damped", bounds_of({"trajectory.kind": "line", "trajectory.speed": 0.3}), DEFAULTS)
    m = gains.MARGIN
    sigma1 = 0.3 - (1 + m) * 0.1
    k1, k2, k3, beta1, beta2 = (chosen[n] for n in LAW_GAINS["damped"])
    s1, s2, s3 = filter_sigmas(k1, k2, k3, beta1, beta2)
    assert s1 == pytest.approx(sigma1, rel=1e-2) and beta1 == pytest.approx(6 * sigma1, rel=1e-2)
    p = beta2 / 3
    assert s2 == pytest.approx(16 * p / 9, rel=1e-2) and s3 * 0.3 ** 2 == pytest.approx(p * p / 3, rel=1e-2)
    # the lateral polynomial s^3 + beta2 s^2 + (beta2 sigma2 / 2 + sigma3 v^2) s + beta2 sigma3 v^2 = (s + p)^3
    # (the coefficients: a triple root moves by the cube root of a rounding error)
    assert [beta2, beta2 * s2 / 2 + s3 * 0.09, beta2 * s3 * 0.09] == pytest.approx([3 * p, 3 * p * p, p ** 3], rel=2e-2)
    room_w = (1 - m) * 3.5  # (25.3) with w_d = 0: sigma2 + sigma3 v_d <= room; one of (25.3), (25.5) or p = 1.2 binds
    binding = [abs(s2 + s3 * 0.3 - room_w) / room_w, abs(p - gains.P_MAX)]
    rows = {c.label: c for c in check.conditions({"trajectory.kind": "line", "trajectory.speed": 0.3, **chosen}, 40.0)}
    binding.append(check.margin(rows["(25.5)"]) / rows["(25.5)"].bound - m)
    assert min(abs(x) for x in binding) < 0.02


def test_the_default_laws_table_defaults_are_the_closed_form_for_the_default_reference():
    """What an FMI host that sets only ``law`` runs: the choice the tool makes for the same reference."""
    chosen = gains.closed_form("damped", bounds_of({}), DEFAULTS)
    assert chosen == {name: DEFAULTS[name] for name in LAW_GAINS["damped"]}
    # the paper's law's defaults are the paper's gains (k2 corrected), which meet (25) on the paper circle
    assert (DEFAULTS["paper.k1"], DEFAULTS["paper.k2"], DEFAULTS["paper.k3"]) == (0.9, 5.0 / 3.0, 1.4)
    assert all(check.margin(c) >= 0 for c in check.conditions({"law": "paper"}, 40.0) if c.enforced)


def test_no_gains_fit_a_reference_outside_the_limits():
    too_slow = bounds_of({"trajectory.kind": "line", "trajectory.speed": 0.1})  # v_d = v_min: no room for sigma1
    assert gains.closed_form("damped", too_slow, DEFAULTS) is None


def test_a_law_uses_only_its_own_gains():
    p = resolve({"law": "paper", "damped.k1": 7.0})
    assert kinematic_gains(p) == (0.9, 5.0 / 3.0, 1.4, 1.0, 1.0)
    p = resolve({"law": "damped", "paper.k1": 7.0})
    assert kinematic_gains(p) == tuple(DEFAULTS[n] for n in LAW_GAINS["damped"])
    with pytest.raises(ValueError, match="baseline.k_x"):
        kinematic_gains(resolve({"law": "baseline"}))


def test_the_names_before_gains_belonged_to_a_law_are_refused_with_their_new_names(tmp_path):
    path = tmp_path / "old.toml"
    path.write_text('[controller]\nlaw = "paper"\n[controller.gain]\nk1 = 4.0\n')
    with pytest.raises(scenario.ScenarioError, match=r"'gain.k1' is a gain of a law now: damped.k1 .* or paper.k1 "
                                                     r".*\[controller.paper\] k1"):
        scenario.load(path)


def test_a_scenario_without_gains_gets_the_closed_form_and_one_with_gains_keeps_them(tmp_path):
    path = tmp_path / "slow.toml"
    path.write_text('[controller.trajectory]\nkind = "line"\nspeed = 0.3\n')
    sc = scenario.load(path)
    expected = gains.closed_form("damped", bounds_of({"trajectory.kind": "line", "trajectory.speed": 0.3}, 40.0),
                                 sc.controller)
    assert {n: sc.controller[n] for n in LAW_GAINS["damped"]} == expected
    assert all(check.margin(c) >= 0 for c in check.conditions(sc.controller, sc.stop_time) if c.enforced)
    # a changed reference chooses them anew; gains the scenario sets are kept, and refused if they break (25)
    faster = sc.replace(controller={"trajectory.speed": 0.5})
    assert faster.controller["damped.k2"] != sc.controller["damped.k2"]
    given = sc.replace(controller={"damped.k1": 3.06, "damped.k2": 0.578})
    assert given.controller["damped.k1"] == 3.06 and given.controller["damped.k3"] == DEFAULTS["damped.k3"]
    # written back, the chosen gains are left out and chosen again
    copy = tmp_path / "copy.toml"
    copy.write_text(scenario.dumps(sc, base_dir=tmp_path))
    assert "damped" not in copy.read_text() and scenario.load(copy).controller == sc.controller


@pytest.mark.parametrize("speed", [0.2, 0.3, 0.5])
def test_paths_at_ordinary_speeds_without_gains_run_and_settle_through_the_fmus(speed, native_fmu_paths, tmp_path):
    """A line at 0.2, 0.3 and 0.5 m/s, no gains in the scenario, the robot 0.3 m to the side and
    20 degrees off: no refusal, within 1 cm by 50 s."""
    path = tmp_path / "path.toml"
    path.write_text(f'stop_time = 60.0\n[controller.trajectory]\nkind = "line"\nspeed = {speed}\n'
                    '[plant.initial]\ny = 0.3\ntheta = -0.35\n')
    sc = scenario.load(path)
    from wmr_ismc.cosim.config import reference
    reference.enforce(sc)  # no refusal
    rows = []
    master.run(sc, fmus={k: native_fmu_paths[k] for k in ("controller", "plant")},
               on_row=lambda t, values: rows.append((t, *values)))
    data = np.rec.fromrecords(rows, names=("time",) + inprocess.RECORDED)
    error = np.hypot(data["error.x"], data["error.y"])
    assert error[data["time"] >= 50.0].max() < 0.01
    assert math.isclose(data["time"][-1], 60.0)
