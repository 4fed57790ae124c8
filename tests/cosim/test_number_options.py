"""Every number option of every command refuses 0, negative numbers, nan and inf where they make no sense: one
line naming the option, exit 2, no traceback; the values of a scenario file likewise name their key."""

import argparse

import pytest

import cli_runner
from wmr_ismc.cosim import cli
from wmr_ismc.cosim.commands import run as run_command
from wmr_ismc.cosim.config import scenario

# what each number option takes (written here, not read from the parsers): every option below must be found
TAKES = {
    ("run", "--step"): "seconds", ("run", "--stop"): "seconds", ("run", "--record-interval"): "seconds",
    ("compare", "--step"): "seconds", ("compare", "--stop"): "seconds",
    ("tune", "--step"): "seconds", ("tune", "--margin"): "fraction", ("tune", "--late-error"): "metres",
    ("tune", "--workers"): "processes", ("sweep", "--workers"): "processes", ("sweep", "--stop"): "seconds",
    ("sweep", "--case-timeout"): "seconds",
}
MEANINGFUL = {"fraction": {"0"}}  # a margin of 0: candidates that just meet (25)


def number_options():
    """(command, option) of every option of every subcommand that converts its text to something else."""
    parser = argparse.ArgumentParser()
    subparsers = parser.add_subparsers()
    for module in cli.COMMANDS:
        module.register(subparsers)
    found = []
    for command, sub in subparsers.choices.items():
        for action in sub._actions:
            if action.option_strings and action.type is not None and action.choices is None:
                found.append((command, action.option_strings[-1]))
    return found


def test_every_number_option_is_known_here():
    assert set(number_options()) == set(TAKES)


SENSELESS = [(command, option, value) for (command, option), takes in sorted(TAKES.items())
             for value in ("0", "-1", "nan", "inf", "-inf", "ten") if value not in MEANINGFUL.get(takes, ())]


@pytest.mark.parametrize("command, option, value", SENSELESS)
def test_a_senseless_number_is_refused_in_one_line_naming_the_option(command, option, value, capsys):
    with pytest.raises(SystemExit) as done:
        cli.main([command, f"{option}={value}"])  # '=': argparse reads '-1' as the option's value
    assert done.value.code == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert err.startswith(f"wmr-cosim {command}: argument {option}: must be ") and f"got {value!r}" in err, err


def test_the_command_line_refuses_step_0_as_a_user_sees_it(tmp_path):
    done = cli_runner.run_cli("run", "--step", "0", cwd=tmp_path)
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr == ("wmr-cosim run: argument --step: must be a number of seconds > 0, got '0' (`wmr-cosim run "
                           "--help` lists the options)\n")
    assert not (tmp_path / "build").exists()  # refused before anything was built


def test_the_library_refuses_a_senseless_step_by_name_too(tmp_path):
    for step in (0.0, float("nan"), float("inf"), -1.0):
        with pytest.raises(scenario.ScenarioError, match="step must be a positive number of seconds"):
            run_command.run("paper-circle", step=step, engine="inprocess", out=tmp_path, plot=False)


@pytest.mark.parametrize("text, said", [
    ("[plant.robot]\nmass = 'ten'\n", "plant parameter 'robot.mass' = 'ten' must be a finite number > 0 (kg)"),
    ("[plant.robot]\nmass = true\n", "plant parameter 'robot.mass' = True must be a finite number > 0 (kg)"),
    ("[plant.initial]\nx = nan\n", "plant parameter 'initial.x' = nan must be a finite number (m)"),
    ("[plant.solver]\nmax_step = 2.0\n", "'solver.max_step' = 2.0 must be a finite number > 0 and <= 1 (s)"),
    ("[controller.heading]\nhysteresis = 4.0\n", "'heading.hysteresis' = 4.0 must be a finite number >= 0 and <= 3 (rad)"),
    ("[controller.gain]\nlambda1 = -inf\n", "'gain.lambda1' = -inf must be a finite number >= 0 (1/s2)"),
    ("stop_time = inf\n", "stop_time must be a positive number of seconds, got inf"),
    ("description = 5\n", "description must be text in quotes, got 5"),
])
def test_a_bad_value_in_a_scenario_file_names_its_key_with_bounds_as_people_write_them(tmp_path, text, said):
    (tmp_path / "bad.toml").write_text(text)
    with pytest.raises(scenario.ScenarioError) as error:
        scenario.load(tmp_path / "bad.toml")
    assert said in str(error.value) and "inf)" not in str(error.value) and "0.0 and" not in str(error.value)
