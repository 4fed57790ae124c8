"""README.md is for the person who uses the project: short, every command in it runs as shown, what `run` prints
is what it says, and its FMU2Slave loop tracks the path; the repository cites no issue numbers."""

import math
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import cli_runner
from locations import ROOT

README = (ROOT / "README.md").read_text()
BLOCKS = re.findall(r"```(\w+)\n(.*?)```", README, re.S)  # (language, text) of every fenced block


def blocks(language):
    return [text for lang, text in BLOCKS if lang == language]


def commands():
    """Every `wmr-cosim ...` command of the README's sh blocks, in order (the quick start's after its `&&`)."""
    found = []
    for text in blocks("sh"):
        for line in text.splitlines():
            command = line.rpartition("&& ")[2].strip()
            if command.startswith("wmr-cosim "):
                found.append(command)
    return found


def test_the_readme_is_short():
    assert len(README.splitlines()) <= 220


def test_no_issue_numbers_in_the_repository():
    if not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    done = subprocess.run(["git", "grep", "-ciE", "issue [0-9]"], cwd=ROOT, capture_output=True, text=True)
    assert done.stdout == "" and done.returncode == 1, done.stdout  # git grep exits 1 when nothing matches


def test_the_quick_start_is_what_ci_runs():
    install, tests = blocks("sh")[0].splitlines()
    assert install == "python3 -m venv .venv && . .venv/bin/activate && pip install -e '.[test]' && wmr-cosim run"
    assert tests == "pytest"
    ci = [line.strip() for line in (ROOT / ".ci" / "run").read_text().splitlines()]
    assert "python -m pip install --quiet -e '.[test]'" in ci and ci[-1] == "pytest"
    assert any(line.startswith("wmr-cosim run") for line in ci)


def s_curve(path):
    """A user's path: x = 0.3 t, y = 0.5 sin(0.5 t), 12 s at 10 Hz."""
    path.write_text("t,x,y\n" + "".join(f"{k / 10:.1f},{0.03 * k:.6f},{0.5 * math.sin(0.05 * k):.6f}\n"
                                        for k in range(121)))


@pytest.mark.fmu
def test_every_command_of_the_readme_runs_as_shown(native_fmu_paths, tmp_path):
    fmus = tmp_path / "build" / "fmus" / "native"
    shutil.copytree(Path(native_fmu_paths["controller"]).parent, fmus)  # as the first `run` would build them
    for text in blocks("toml"):
        name = re.match(r"# (\S+?)(:|$)", text, re.M).group(1)  # each TOML block names its file in its first line
        (tmp_path / name).write_text(text)
    s_curve(tmp_path / "path.csv")
    said = {}
    for command in commands():
        done = cli_runner.run_cli(*shlex.split(command)[1:], cwd=tmp_path, timeout=900)
        assert done.returncode == 0, (command, done.stderr[-2000:])
        assert "Traceback" not in done.stderr, command
        said[command] = done
    # what the quick start's run prints is what the README shows (each line up to its "...")
    shown = blocks("text")[0].splitlines()
    printed = [line for line in (said["wmr-cosim run"].stderr + said["wmr-cosim run"].stdout).splitlines()
               if "compiled the stepping kernel" not in line]  # once per machine, at the first run
    assert len(printed) == len(shown), printed
    for line, out in zip(shown, printed):
        assert out.startswith(line.partition("...")[0]), (line, out)
    assert (tmp_path / "results" / "tune" / "path.toml").is_file() and "valid" in said[commands()[-1]].stdout
    # the README's number for your robot
    assert "robot: within 1 cm from t = 7.17 s" in said["wmr-cosim run --scenario robot.toml"].stdout


@pytest.mark.fmu
def test_the_readmes_fmu2slave_loop_tracks_the_path(native_fmu_paths, tmp_path):
    (code,) = blocks("python")
    shutil.copytree(Path(native_fmu_paths["controller"]).parent, tmp_path / "build" / "fmus" / "native")
    done = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    found = re.fullmatch(r"t = (\S+) s: the robot at \((\S+) m, (\S+) m\), (\S+) mm from the path\n", done.stdout)
    assert found, done.stdout
    t, x, y, error = map(float, found.groups())
    # the default reference: the circle of radius 2 m about the origin at 0.3 rad/s, from phase 0
    assert t == 15 and math.hypot(x - 2 * math.cos(0.3 * t), y - 2 * math.sin(0.3 * t)) < 0.001
    assert error < 1.0 and f"It prints `{done.stdout.strip()}`" in README
