"""The controller in a loop we did not build: reference inputs, WMRReference.fmu and the three-FMU system,
no torque feedback, scenario SSPs; both runtimes."""

import math
import tempfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description

from cli_runner import run_cli
from raw_fmi import DISCARD, ERROR, OK, WARNING, RawFmu
from wmr_ismc.controller import trajectories
from wmr_ismc.controller.parameters import DEFAULTS
from wmr_ismc.cosim.config import scenario as scenarios
from wmr_ismc.cosim.engine import master
from wmr_ismc.cosim.engine.files import keep_pythonfmu_globals

pytestmark = pytest.mark.fmu
DESIRED = [name for name, *_ in trajectories.SIGNALS]


@pytest.fixture(params=["native", "python"])
def paths(request):
    return request.getfixturevalue("native_fmu_paths" if request.param == "native" else "fmu_paths")


def _rows(**kwargs):
    rows = []
    master.run(on_row=lambda t, values: rows.append((t, *values)), **kwargs)
    return np.array(rows)


def test_three_fmus_equal_two_on_every_builtin_scenario(paths):
    two = {"controller": paths["controller"], "plant": paths["plant"]}
    for name in scenarios.builtin_names():
        # a reference read from the inputs has no future to plan a join or a lead on: the two-FMU run without them
        sc = scenarios.load(name).replace(stop_time=2.0, controller={"start.join_max": 0.0, "start.lead_max": 0.0})
        for algorithm in master.ALGORITHMS:
            internal = _rows(scenario=sc, fmus=two, algorithm=algorithm)
            through_inputs = _rows(scenario=sc, fmus={**two, "reference": paths["reference"]}, algorithm=algorithm)
            from_ssp = _rows(scenario=sc, ssp=paths["reference_ssp"], algorithm=algorithm)
            # the reference FMU samples t + h with the controller's own code: the same doubles
            assert np.array_equal(internal, through_inputs), (name, algorithm)
            assert np.array_equal(internal, from_ssp), (name, algorithm)


def test_without_torque_feedback_paper_circle_is_bit_identical_to_the_wired_run(paths):
    sc = scenarios.load("paper-circle")
    if paths is not None and "python" in str(paths["controller"]):
        sc = sc.replace(stop_time=5.0)  # the pythonfmu runtime is slower; the native run covers 40 s
    fmus = {"controller": paths["controller"], "plant": paths["plant"]}
    desired = {name: start for name, _, _, _, start in trajectories.SIGNALS}
    record = ("pose.x", "pose.y", "pose.theta", "tau.right", "tau.left", "auxiliary.v", "auxiliary.w")

    def run(applied_torque, connections):
        rows = []
        unconnected = {} if connections is None else {"tau_applied.right": 0.0, "tau_applied.left": 0.0}
        master.simulate(fmus, sc.stop_time, sc.step, connections=connections, order=["plant", "controller"],
                        parameters={"plant": sc.plant, "controller": {**sc.controller, **desired, **unconnected,
                                                                      "aux.applied_torque": applied_torque}},
                        record=record, record_every=sc.record_every, on_row=lambda t, v: rows.append((t, *v)))
        return np.array(rows)

    wired = run("input", None)  # the plant's applied torque into the auxiliary system
    all_wires = master.connect_by_name({k: read_model_description(str(p)) for k, p in fmus.items()})
    own_model = run("model", [c for c in all_wires if not c.input.startswith("tau_applied.")])
    assert np.array_equal(wired, own_model)
    assert np.abs(wired[:, record.index("auxiliary.v") + 1]).max() > 1e-3  # the auxiliary system did act


def Instance(fmu, tmp_path):
    """One FMU instance (either runtime) through the raw FMI functions, from its own unzipped copy."""
    unzipped = extract(str(fmu), unzipdir=tempfile.mkdtemp(prefix=Path(fmu).stem, dir=tmp_path))
    keep_pythonfmu_globals(unzipped)
    return RawFmu(fmu, unzipped, name="i")


PLANT_OUT = ["pose.x", "pose.y", "pose.theta", "velocity.v", "velocity.w", "tau_applied.right", "tau_applied.left"]


def _path(t):
    """A path the library does not know (x = 0.55 t + 0.15 sin 0.35t, y = 0.4 sin 0.2t + 0.1 cos 0.3t, within
    the bounds the default gains are certified for) and its first three derivatives, as
    (x, y, dx, dy, ddx, ddy, dddx, dddy)."""
    return (0.55 * t + 0.15 * math.sin(0.35 * t), 0.4 * math.sin(0.2 * t) + 0.1 * math.cos(0.3 * t),
            0.55 + 0.0525 * math.cos(0.35 * t), 0.08 * math.cos(0.2 * t) - 0.03 * math.sin(0.3 * t),
            -0.018375 * math.sin(0.35 * t), -0.016 * math.sin(0.2 * t) - 0.009 * math.cos(0.3 * t),
            -0.00643125 * math.cos(0.35 * t), -0.0032 * math.cos(0.2 * t) + 0.0027 * math.sin(0.3 * t))


def test_a_reference_fed_by_a_host_is_tracked_as_well_as_the_same_path_inside(native_fmu_paths, tmp_path):
    stop, h, late = 30.0, 0.001, 20.0
    start = {"initial.x": -0.2, "initial.y": 0.4, "initial.theta": 0.3}
    csv = tmp_path / "path.csv"
    csv.write_text("t,x,y\n" + "".join(f"{k / 10:.1f},{_path(k / 10)[0]:.6f},{_path(k / 10)[1]:.6f}\n"
                                       for k in range(int(stop * 10) + 11)))
    internal = scenarios.make("csv-path", "", stop, h, 0.01, {"trajectory.kind": "csv", "trajectory.file": str(csv),
                                                              "start.join_max": 0.0},  # a host's reference gets none
                              start)
    rows = _rows(scenario=internal, fmus={k: native_fmu_paths[k] for k in ("controller", "plant")},
                 record=("pose.x", "pose.y"))
    errors_inside = [math.hypot(x - _path(t)[0], y - _path(t)[1]) for t, x, y in rows if t >= late]

    # the host: its own planner sets the seven reference inputs of the controller every step
    ctrl, plant = Instance(native_fmu_paths["controller"], tmp_path), Instance(native_fmu_paths["plant"], tmp_path)
    assert plant.set(start) == OK and ctrl.set({"trajectory.kind": "input"}) == OK
    assert plant.init() == OK

    def feed(t):
        return ctrl.set({**dict(zip(PLANT_OUT, plant.get(PLANT_OUT))),
                         **dict(zip(DESIRED, trajectories.unicycle_reference(*_path(t)))), })

    ctrl.setup()
    assert ctrl("fmi2EnterInitializationMode") == OK and feed(0.0) == OK and ctrl("fmi2ExitInitializationMode") == OK
    errors_outside = []
    for k in range(round(stop / h)):
        t = k * h
        assert plant.set(dict(zip(("tau.right", "tau.left"), ctrl.get(["tau.right", "tau.left"])))) == OK
        assert plant.step(t, h) == OK
        assert feed(t + h) == OK and ctrl.step(t, h) == OK  # no excursion: no warning
        if t + h >= late and k % 10 == 9:
            x, y = plant.get(["pose.x", "pose.y"])
            errors_outside.append(math.hypot(x - _path(t + h)[0], y - _path(t + h)[1]))
    ctrl.free()
    plant.free()
    print(f"late position error: reference inside {max(errors_inside):.4g} m, fed by the host {max(errors_outside):.4g} m")
    assert max(errors_inside) < 0.01  # settled: the comparison is of tracking, not of a transient
    assert max(errors_outside) <= 1.1 * max(errors_inside)


def _circle_sample(t):
    return trajectories.Circle(0.0, 0.0, 2.0, 0.3, 0.0).sample(t)


def test_excursions_are_one_warning_each_and_bad_reference_inputs_are_refused(paths, tmp_path):
    native = "native" in str(paths["controller"])
    # a reference that stops twice (v_d = 0 breaks (25.2)): one warning per excursion, not per sample
    ctrl = Instance(paths["controller"], tmp_path)
    ctrl.set({"trajectory.kind": "input", "fmi.warning_status": "warning", "pose.x": 2.0,
              **dict(zip(DESIRED, _circle_sample(0.0)))})
    assert ctrl.init() == OK
    statuses = []
    for k in range(40):
        t = (k + 1) * 0.01
        sample = list(_circle_sample(t))
        if 10 <= k < 15 or 25 <= k < 30:
            sample[3:] = [0.0, 0.0, 0.0, 0.0]  # stopped
        ctrl.set(dict(zip(DESIRED, sample)))
        statuses.append(ctrl.step(k * 0.01, 0.01))
    warned = [k for k, s in enumerate(statuses) if s == WARNING]
    assert warned == ([10, 25] if native else [])  # pythonfmu 0.7 cannot return fmi2Warning: the log says it
    assert set(statuses) <= {OK, WARNING}
    logged = ctrl.logged(WARNING)
    assert len(logged) == 2 and all("(25.2) v_d_min - sigma1 >= v_min broken by" in m for m in logged), logged
    assert "at t = 0.11 s" in logged[0] and "at t = 0.26 s" in logged[1] and "lateral correction" in logged[0]
    ctrl.free()

    # bad inputs: never set (the start values), not finite, a negative speed
    refused = ERROR if native else OK  # pythonfmu: a logged error, then every step is a discard
    unset = Instance(paths["controller"], tmp_path)
    unset.set({"trajectory.kind": "input"})
    assert unset.init() == refused and unset.step(0.0, 0.01) == (ERROR if native else DISCARD)
    assert any("desired.v = -1" in m and "start value" in m for m in unset.logged(ERROR)), unset.messages
    unset.free()
    for bad, said in ((math.nan, "desired.x"), (-0.5, "the reference speed must be >= 0")):
        r = Instance(paths["controller"], tmp_path)
        r.set({"trajectory.kind": "input", **dict(zip(DESIRED, _circle_sample(0.0)))})
        assert r.init() == OK
        name = "desired.x" if math.isnan(bad) else "desired.v"
        status = r.set({name: bad})
        status = max(status, r.step(0.0, 0.01))
        assert status == (ERROR if native else DISCARD), (bad, r.messages)
        assert any(said in m for m in r.logged(ERROR)), r.messages
        r.free()


def test_scenario_ssps_bind_the_scenario_and_a_file_that_does_not_parse_is_refused(native_fmu_paths, tmp_path):
    out = tmp_path / "fmus"
    bad = tmp_path / "broken.toml"
    bad.write_text("stop_time = [1\n")
    failed = run_cli("build", "--runtime", "native", "--out", str(out), "--scenario", str(bad), cwd=tmp_path)
    assert failed.returncode == 1 and f"--scenario {bad}" in failed.stderr and "not valid TOML" in failed.stderr
    assert not out.exists()  # nothing built
    sc = scenarios.load("figure-eight").replace(stop_time=1.0)
    from wmr_ismc.fmu_src import build
    fmus = {Path(p).stem: p for p in native_fmu_paths.values() if str(p).endswith(".fmu")}
    ssps = build.build_scenario_ssps(tmp_path, fmus, sc.name, sc.controller, sc.plant, sc.step, sc.stop_time)
    from wmr_ismc.cosim.engine.files import read_ssp
    for system, path in ssps.items():
        read = read_ssp(path, tmp_path / system)
        assert read.step == sc.step
        assert read.parameters["controller"]["damped.k1"] == sc.controller["damped.k1"] != DEFAULTS["damped.k1"]
        assert read.parameters["plant"] == sc.plant
        assert read.parameters["controller"]["trajectory.kind"] == ("input" if system == "three" else "figure-eight")
    # the bindings alone (no values given by the master) run what `wmr-cosim run` runs; a reference read from the
    # inputs (three) has no future to plan a join on: what `run` runs without one
    two_fmus = {k: native_fmu_paths[k] for k in ("controller", "plant")}
    expected = {"two": _rows(scenario=sc, fmus=two_fmus),
                "three": _rows(scenario=sc.replace(controller={"start.join_max": 0.0}), fmus=two_fmus)}
    assert not np.array_equal(expected["two"], expected["three"])  # this start gets a join
    for system, order in (("two", ["plant", "controller"]), ("three", ["reference", "plant", "controller"])):
        rows = []
        master.simulate(ssps[system], sc.stop_time, order=order, record=master.RECORDED,
                        record_every=sc.record_every, on_row=lambda t, v: rows.append((t, *v)))
        assert np.array_equal(np.array(rows), expected[system]), system


def test_a_jacobi_master_gives_the_controller_the_plants_initial_pose(paths):
    """Under Jacobi the controller samples its inputs in exitInitializationMode before the plant has left
    initialisation mode: the plant's outputs read there as its initial state for the parameters set, so the
    first sample (and a join planned from it) is the same as under Gauss-Seidel. Before, they read as the
    default start (1.5, -0.5): the first command and the join were the default start's."""
    start = (-1.5, 2.0, 0.4)  # not the plant's default; far from the path: the damped law plans a join
    sc = scenarios.load("paper-circle").replace(
        stop_time=0.5, controller={"law": "damped"},
        plant={"initial.x": start[0], "initial.y": start[1], "initial.theta": start[2]})
    two = {"controller": paths["controller"], "plant": paths["plant"]}
    first = {algorithm: _rows(scenario=sc, fmus=two, algorithm=algorithm)[0] for algorithm in master.ALGORITHMS}
    column = {name: 1 + master.RECORDED.index(name) for name in ("reference.x", "reference.y", "path.error")}
    for row in first.values():
        assert row[column["reference.x"]] == start[0] and row[column["reference.y"]] == start[1]
        assert row[column["path.error"]] == pytest.approx(np.hypot(start[0] - 2.0, start[1]))
    assert np.array_equal(first["jacobi"], first["gauss-seidel"])
