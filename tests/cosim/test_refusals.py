"""Every refusal names the remedy that fits its cause, with the user's own scenario filled in.

The table of causes and messages is docs/derivation.md, "Refusals and their remedies"; each row has a test here.
"""

import logging
from pathlib import Path

import pytest

from cli_runner import run_cli
from wmr_ismc.controller import check
from wmr_ismc.cosim import sweep
from wmr_ismc.cosim.config import reference, scenario


def write(folder, name, text):
    path = Path(folder) / name
    path.write_text(text)
    return path


def refusal(sc, **kw):
    with pytest.raises(check.ConstraintError) as error:
        reference.enforce(sc, **kw)
    return error.value


def test_gains_that_break_25_point_to_tune_with_the_users_file_and_name_the_override(tmp_path):
    path = write(tmp_path, "mine.toml", "[controller.damped]\nk2 = 0.2\n")  # sigma1 = 1/(2 k2 beta1) too large
    error = refusal(scenario.load(path))
    assert error.cause == "gains" and error.condition.label == "(25.1)"
    text = str(error)
    assert f"`wmr-cosim tune --scenario {path}`" in text and "`--override-constraints`" in text
    assert "NAME|FILE" not in text and "damped.k1, damped.k2" in text


def test_gains_written_for_the_other_law_are_recognised(tmp_path):
    """The default law's gains written into the paper's table: they meet (25) with the damped law's rates."""
    path = write(tmp_path, "copied.toml", '[controller]\nlaw = "paper"\n[controller.paper]\nk1 = 3.06\nk2 = 0.578\n'
                                          "k3 = 0.102\n")
    text = str(refusal(scenario.load(path)))
    assert "meet (25) with the filter rates of the damped law" in text and "run law = 'damped'" in text


def test_a_reference_outside_the_limits_names_the_limit_and_a_value_not_tune(tmp_path):
    path = write(tmp_path, "slow.toml", '[controller.trajectory]\nkind = "line"\nspeed = 0.1\n')  # v_d = v_min
    error = refusal(scenario.load(path))
    assert error.cause == "limits" and error.condition.label == "(25.2)"
    text = str(error)
    assert "no gains can meet it" in text and f"set [controller.limit] v_min = 0.05 in {path}" in text
    assert "speed the path up" in text and "tune" not in text


def test_a_path_shorter_than_the_stop_time_says_shorten_or_extend_and_the_override_does_not_apply(tmp_path):
    write(tmp_path, "path.csv", "t,x,y\n" + "".join(f"{t / 10},{0.05 * t},0\n" for t in range(601)))  # 60 s
    path = write(tmp_path, "mine.toml", 'stop_time = 80.0\n[controller.trajectory]\nkind = "csv"\nfile = "path.csv"\n')
    sc = scenario.load(path)
    for override in (False, True):
        error = refusal(sc, override=override)
        assert error.cause == "stop"
        text = str(error)
        assert (f"shorten the run (`--stop 60`, or stop_time = 60 in {path}) or extend the samples of path.csv to "
                "t >= 80 s") in text
        assert "tune" not in text and "override" not in text
    # with gains that also break (25) the path's length is said first: no gains can make a run the path cannot cover
    gains = write(tmp_path, "both.toml", path.read_text() + "[controller.damped]\nk2 = 0.2\n")
    assert refusal(scenario.load(gains)).cause == "stop"


def test_a_path_that_starts_late_says_shift_its_times(tmp_path):
    write(tmp_path, "late.csv", "".join(f"{2 + t / 10},{0.05 * t},0\n" for t in range(301)))
    path = write(tmp_path, "late.toml", 'stop_time = 20.0\n[controller.trajectory]\nkind = "csv"\nfile = "late.csv"\n')
    error = refusal(scenario.load(path))
    assert error.cause == "start" and "shift the times of the samples of late.csv to start at 0" in str(error)


def test_the_command_line_refusal_fills_in_the_controller_flag(tmp_path):
    """`--controller paper` on a scenario whose paper gains break (25): the tune command names the law too."""
    write(tmp_path, "mine.toml", "stop_time = 1.0\n[controller.paper]\nk2 = 0.2\n")
    done = run_cli("run", "--engine", "inprocess", "--scenario", "mine.toml", "--controller", "paper", "--out", "o",
                   cwd=tmp_path)
    assert done.returncode == 1
    assert "`wmr-cosim tune --scenario mine.toml --controller paper`" in done.stderr
    assert "`--override-constraints`" in done.stderr


def test_the_physical_limits_are_information_said_once_and_no_warning_with_the_defaults(caplog, monkeypatch):
    monkeypatch.setattr(check, "_TOLD", set())  # as in a fresh process
    with caplog.at_level(logging.INFO):
        for _ in range(3):
            reference.enforce(scenario.load("paper-circle"))
            reference.enforce(scenario.load("figure-eight"))
    said = [r for r in caplog.records if "the torque will saturate at times" in r.message]
    assert len(said) == 1 and said[0].levelno == logging.INFO
    # A_v = 2 tau_max / (r m) = 1.4 / 0.5 = 2.8 m/s2, A_w = 2 b tau_max / (r I) = 0.21 / 0.3942 = 0.533 rad/s2
    assert "limit.tau_max = 0.7 N m gives 2.8, 0.533" in said[0].message
    assert len(said[0].message.splitlines()) == 1 and len(said[0].message) < 240  # one short line
    assert not [r for r in caplog.records if r.levelno >= logging.WARNING]


def test_a_reference_beyond_the_torque_limit_is_a_warning_naming_the_torque_it_needs(caplog, monkeypatch):
    monkeypatch.setattr(check, "_TOLD", set())
    fast_turns = {"trajectory.kind": "figure-eight", "trajectory.radius": 0.5, "trajectory.rate": 1.2,
                  "limit.w_max": 30.0, "limit.a_w": 500.0, "limit.v_max": 2.0, "limit.a_v": 20.0}
    with caplog.at_level(logging.WARNING):
        check.enforce(fast_turns, 20.0, override=True)
    message = next(r.message for r in caplog.records if "cannot follow it even on the path" in r.message)
    needed = float(message.split("to at least ")[1].split(" N m")[0])
    row = next(c for c in check.conditions(fast_turns, 20.0) if c.label == "drive reference")
    assert needed == pytest.approx(row.value * 0.7, rel=1e-2) and needed > 0.7


@pytest.mark.fmu
def test_a_sweep_says_once_before_starting_which_cases_it_will_reject(fmu_paths, tmp_path, caplog):
    spec = write(tmp_path, "k2.toml", '[parameters.k2]\ntargets = ["controller.paper.k2"]\n'
                                      f"values = [{5 / 3!r}, 0.2, 0.25]\n")
    with caplog.at_level(logging.WARNING):
        sweep.run(scenario.load("paper-circle").replace(stop_time=0.5), str(spec), out=tmp_path / "out", workers=1,
                  fmu_dir=Path(fmu_paths["controller"]).parent.parent, progress=False, report=False,
                  runtime="python")
    said = [r.message for r in caplog.records if "rejected" in r.message]
    assert len(said) == 1 and said[0].startswith("2 of 3 cases will be recorded as rejected")
    assert "(25.1)" in said[0] and "override_constraints = true" in said[0]
    rows, _ = sweep.read_rows(tmp_path / "out" / "sweep.csv")
    first, *others = sorted(rows, key=lambda r: int(r["index"]))
    # the first case ran (0.5 s is too short to settle, so it fails the success criterion); the others did not
    assert first["status"] == "failed" and first["pos_err_late_max_m"] and [r["status"] for r in others] == ["rejected"] * 2
    assert not any(r["pos_err_late_max_m"] for r in others)
