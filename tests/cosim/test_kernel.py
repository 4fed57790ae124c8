"""The compiled stepping kernel of the master: bit-identical to the Python loop (FMI 2.0 and 3.0),
its number formatting identical to Python's, the GIL released, the cache keyed, sanitizer-clean.

The failure cases (fmi2Error, fmi2Discard, NaN mid-run) through both loops are in
test_reliability.py, next to the failing FMU they use; the FMI 3.0 one (fmi3Discard of a diverging
controller) is here.
"""

import json
import os
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from cli_runner import run_cli
from wmr_ismc.cosim.config import scenario as scenarios
from wmr_ismc.cosim.engine import kernel, master
from wmr_ismc.cosim.engine.wiring import controller_values
from wmr_ismc.cosim.records import csv_file
from wmr_ismc.fmu_src import native_build

pytestmark = [pytest.mark.fmu,
              pytest.mark.skipif(not native_build.available(), reason=f"no C compiler: {native_build.INSTALL_HINT}")]


def _csv(path, names, runner, loop):
    """results.csv as the user gets it: the kernel's blocks formatted in C, the Python loop's rows in Python."""
    with csv_file.CsvWriter(path, names, fast_format=kernel.format_rows) as writer:
        if loop == "kernel":
            runner(on_rows=writer.write_rows, loop="kernel")
        else:
            runner(on_row=writer.write, loop="python")
    return Path(path).read_bytes()


# -- the formatter ------------------------------------------------------------------------------

def test_rows_are_formatted_exactly_as_python_formats_17_digits():
    rng = np.random.default_rng(20)
    every_double = rng.integers(0, 2 ** 64, size=20_000, dtype=np.uint64).view(np.float64)  # all exponents
    decaying = np.exp(-rng.uniform(0, 745, size=5_000))  # what a state decaying to 0 writes, subnormals too
    typical = rng.standard_normal(20_000) * 10.0 ** rng.integers(-8, 18, size=20_000)
    edges = [0.0, -0.0, 1.0, -1.0, 0.1, 1e-5, 1e-4, 9.9999999999999995e-07, 1e-6, 1e16, 1e17, 2.0 ** 53, 2.0 ** 57,
             99999999999999999.0, 5e-324, 2.2250738585072014e-308, 1.7976931348623157e308, 0.5, 123.456,
             float("inf"), float("-inf"), float("nan")]
    values = np.concatenate([every_double, decaying, -decaying, typical, edges, *_ties(rng)])
    values = values[: len(values) // 7 * 7].reshape(-1, 7)
    assert kernel.format_rows(values) == csv_file.format_rows(values)


def _ties(rng):
    """Doubles whose 18th significant digit is an exact 5 (the ties of rounding half to even), and their
    neighbours: x 10^p = (q 5^p) / 2 is half an odd integer for x = q / 2^(p + 1), q odd, and has 17 digits
    before the point for q 5^p in [2e16, 2e17) (such doubles, q < 2^53, exist for 1 <= p <= 24: 1e-8 < x < 1e16)."""
    ties = []
    for p in range(1, 25):
        low, high = -(-2 * 10 ** 16 // 5 ** p), min(2 * 10 ** 17 // 5 ** p, 2 ** 53)
        q = rng.integers(low, high, size=200) | 1
        ties.append(np.ldexp(q.astype(np.float64), -(p + 1)))
    ties = np.concatenate(ties)
    digits = [format(x, ".40e").split("e")[0].replace(".", "") for x in ties[:: 50]]
    assert all(d[17] == "5" and set(d[18:]) == {"0"} for d in digits)  # the premise: exactly 5 at digit 18
    return ties, np.nextafter(ties, np.inf), np.nextafter(ties, 0.0), -ties


# -- bit-identical to the Python loop -----------------------------------------------------------------

def _scenario_runner(sc, fmus, algorithm):
    return lambda **kw: master.run(sc, fmus=fmus, algorithm=algorithm, **kw)


NATIVE_PAIRS = {2: "native_fmu_paths", 3: "native_fmi3_paths"}  # FMI version: the fixture of its native FMUs


@pytest.mark.parametrize("fmi", sorted(NATIVE_PAIRS))
@pytest.mark.parametrize("algorithm", master.ALGORITHMS)
@pytest.mark.parametrize("name", scenarios.builtin_names())
def test_native_results_csv_is_bit_identical_to_the_python_loop(name, algorithm, fmi, request, tmp_path):
    sc = scenarios.load(name)  # full length
    paths = request.getfixturevalue(NATIVE_PAIRS[fmi])
    fmus = {k: paths[k] for k in ("controller", "plant")}
    run = _scenario_runner(sc, fmus, algorithm)
    through_kernel = _csv(tmp_path / "kernel.csv", master.RECORDED, run, "kernel")
    through_python = _csv(tmp_path / "python.csv", master.RECORDED, run, "python")
    assert through_kernel.count(b"\n") == sc.steps // sc.record_every + 2  # header, t = 0 .. stop
    assert through_kernel == through_python


@pytest.mark.parametrize("algorithm", master.ALGORITHMS)
@pytest.mark.parametrize("name", scenarios.builtin_names())
def test_pythonfmu_results_csv_is_bit_identical_to_the_python_loop(name, algorithm, fmu_paths, tmp_path):
    full = scenarios.load(name)
    # the pythonfmu FMUs cost 30 us a step whichever loop calls them: the shortest scenario at full length
    sc = full if (name, algorithm) == ("observer-check", "gauss-seidel") else full.replace(stop_time=1.0)
    fmus = {k: fmu_paths[k] for k in ("controller", "plant")}
    run = _scenario_runner(sc, fmus, algorithm)
    through_kernel = _csv(tmp_path / "kernel.csv", master.RECORDED, run, "kernel")
    assert through_kernel == _csv(tmp_path / "python.csv", master.RECORDED, run, "python")


# the literal law without anti-windup diverges on paper-circle (test_closed_loop.py): the controller
# refuses the step from t = 0.491 s with fmi3Discard, inside a chunk of the kernel, between record points
DIVERGING = {"stop_time": 20.0, "controller": {"switch.anti_windup": False, "switch.aux": False}}


@pytest.mark.parametrize("algorithm", master.ALGORITHMS)
def test_an_fmi3_discard_stops_both_loops_with_the_same_error_time_and_rows(algorithm, native_fmi3_paths, tmp_path):
    sc = scenarios.load("paper-circle").replace(**DIVERGING)
    fmus = {k: native_fmi3_paths[k] for k in ("controller", "plant")}
    outcome = {}
    for loop in ("kernel", "python"):
        with pytest.raises(master.FmuError) as caught:
            _csv(tmp_path / f"{loop}.csv", master.RECORDED, _scenario_runner(sc, fmus, algorithm), loop)
        outcome[loop] = (str(caught.value), caught.value.time, caught.value.component,
                         (tmp_path / f"{loop}.csv").read_bytes())
    message, t, component, rows = outcome["kernel"]
    assert outcome["kernel"] == outcome["python"]
    assert component == "controller" and "fmi3DoStep returned discard" in message and "diverged" in message, message
    assert 0.0 < t < sc.stop_time
    assert rows.count(b"\n") == round(t / sc.step) // sc.record_every + 2  # header, t = 0 .. the failed step's t


def test_the_linear_analysis_injection_is_bit_identical_to_the_python_loop(native_fmu_paths):
    sc = scenarios.load("paper-circle")
    fmus = {k: native_fmu_paths[k] for k in ("controller", "plant")}
    inject = {("plant", "tau.right"): lambda t: 0.01 * np.sin(7.0 * t), ("plant", "tau.left"): lambda t: -0.02 * t}
    rows = {}
    for loop in ("kernel", "python"):
        kept = []
        master.simulate(fmus, 2.0, 0.001, parameters={"controller": controller_values(sc.controller),
                                                      "plant": dict(sc.plant)},
                        order=["plant", "controller"], record=("tau.right", "tau_applied.right", "tau_applied.left"),
                        on_row=lambda t, r: kept.append((t, *r)), inject=inject, loop=loop)
        rows[loop] = np.array(kept)
    assert np.array_equal(rows["kernel"], rows["python"])
    # and the signal arrived: the applied torque is the command plus the injection
    assert not np.array_equal(rows["kernel"][:, 1], rows["kernel"][:, 2])


@pytest.mark.parametrize("fmi", sorted(NATIVE_PAIRS))
def test_cli_run_through_the_kernel_equals_the_python_loop_and_says_which_ran(fmi, request, tmp_path):
    from wmr_ismc.cosim.commands import run as run_command

    fmu_dir = Path(request.getfixturevalue(NATIVE_PAIRS[fmi])["controller"]).parent.parent
    summaries = {loop: run_command.run("observer-check", out=tmp_path / loop, fmu_dir=fmu_dir, plot=False, loop=loop,
                                       fmi=fmi) for loop in ("kernel", "python")}
    assert summaries["kernel"]["master_loop"] == "kernel" and summaries["python"]["master_loop"] == "python"
    assert summaries["kernel"]["fmi"] == fmi
    assert (tmp_path / "kernel" / "results.csv").read_bytes() == (tmp_path / "python" / "results.csv").read_bytes()


# -- the GIL ------------------------------------------------------------------------------------------

def test_the_kernel_releases_the_gil_while_native_fmus_step(native_fmu_paths):
    # With a switch interval of an hour the interpreter never takes the GIL from a thread; the
    # counting thread runs only while the main thread has released it. Between two blocks of rows
    # the main thread runs Python and one kernel_run call: if the count moved, the call released it.
    saved = sys.getswitchinterval()
    sys.setswitchinterval(3600.0)
    count, stop, seen = [0], threading.Event(), []

    def counting():
        while not stop.is_set():
            count[0] += 1
            time.sleep(0)  # releases the GIL, so the main thread gets it back when it asks

    thread = threading.Thread(target=counting)
    try:
        thread.start()
        sc = scenarios.load("paper-circle").replace(stop_time=60.0)  # 100 calls of 600 steps
        master.run(sc, fmus={k: native_fmu_paths[k] for k in ("controller", "plant")},
                   on_rows=lambda block: seen.append(count[0]), loop="kernel")
    finally:
        stop.set()
        thread.join()
        sys.setswitchinterval(saved)
    moved = sum(b > a for a, b in zip(seen, seen[1:]))
    # not every call: on a loaded machine the counting thread may be scheduled only after a call has
    # returned; without the release it could never move between two blocks
    assert len(seen) > 50 and moved > (len(seen) - 1) / 10, (moved, len(seen))


# -- the cache ----------------------------------------------------------------------------------------

def test_the_cached_kernel_is_keyed_by_source_flags_and_compiler(tmp_path, monkeypatch):
    compiler = native_build.c_compiler()
    first = kernel.build(compiler)
    assert kernel.build(compiler) == first  # cached
    assert kernel.build(compiler, ("-DWMR_UNUSED=1",)) != first
    wrapper = tmp_path / "cc"  # another compiler (here: the same one behind a script)
    wrapper.write_text(f'#!/bin/sh\nexec {compiler} "$@"\n')
    wrapper.chmod(0o755)
    assert kernel.build(str(wrapper)) != first
    changed = tmp_path / "src"
    changed.mkdir()
    for name in kernel.SOURCES:
        shutil.copy(kernel.HERE / name, changed / name)
    with open(changed / "kernel.c", "a") as f:
        f.write("/* changed */\n")
    monkeypatch.setattr(kernel, "HERE", changed)
    rebuilt = kernel.build(compiler)
    assert rebuilt != first and rebuilt.is_file()


def test_without_a_compiler_the_python_loop_runs_with_one_warning(fmu_paths, tmp_path):
    fmu_dir = Path(fmu_paths["controller"]).parent.parent
    env = {k: v for k, v in os.environ.items() if k != "CC"}
    env["PATH"] = str(tmp_path / "empty")  # no cc, gcc or clang
    env["WMR_ISMC_CACHE"] = str(tmp_path / "cache")
    out = run_cli("run", "--stop", "0.2", "--no-plot", "--runtime", "python", "--fmu-dir", str(fmu_dir), "--out", "out",
                  cwd=tmp_path, env=env, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stderr.count("the master steps in Python") == 1, out.stderr
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["master_loop"] == "python"


# -- sanitizers ---------------------------------------------------------------------------------------

SANITIZED_RUN = r"""
import sys
import numpy as np
from wmr_ismc.cosim.config import scenario
from wmr_ismc.cosim.engine import kernel, master
from wmr_ismc.cosim.engine.wiring import controller_values
from wmr_ismc.cosim.records import csv_file
pairs = [{"controller": c, "plant": p} for c, p in zip(sys.argv[1::2], sys.argv[2::2])]  # FMI 2.0, FMI 3.0
sc = scenario.load("paper-circle").replace(stop_time=2.0)
for fmus in pairs:
    for algorithm in master.ALGORITHMS:
        blocks = []
        master.run(sc, fmus=fmus, algorithm=algorithm, on_rows=blocks.append, loop="kernel")
        rows = np.concatenate(blocks)
        assert len(rows) == sc.steps // sc.record_every + 1
        assert kernel.format_rows(rows) == csv_file.format_rows(rows)
values = np.random.default_rng(1).integers(0, 2 ** 64, size=4000, dtype=np.uint64).view(np.float64).reshape(-1, 8)
assert kernel.format_rows(values) == csv_file.format_rows(values)
print("ok", kernel.library()._name)
"""


def test_the_kernel_under_sanitizers_runs_a_scenario_cleanly(native_fmu_paths, native_fmi3_paths, tmp_path):
    env = native_build.sanitizer_environment()
    if env is None:
        pytest.skip("the compiler has no AddressSanitizer runtime")
    env[kernel.FLAGS_VARIABLE] = " ".join(native_build.SANITIZER_FLAGS)
    env["WMR_ISMC_CACHE"] = str(tmp_path / "cache")
    pairs = [str(paths[k]) for paths in (native_fmu_paths, native_fmi3_paths) for k in ("controller", "plant")]
    done = subprocess.run([sys.executable, "-c", SANITIZED_RUN, *pairs], capture_output=True, text=True, env=env,
                          timeout=600, cwd=tmp_path)
    found = [line for line in done.stderr.splitlines() if any(s in line for s in native_build.SANITIZER_REPORTS)]
    assert not found, "\n".join(found[:20])
    assert done.returncode == 0 and done.stdout.startswith("ok "), done.stderr[-3000:]
    assert str(tmp_path / "cache") in done.stdout  # the sanitized build, not the user's
