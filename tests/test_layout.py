"""The layout of docs/architecture.md holds in the code: rooms, one-way imports, sizes, installed names."""

import ast
import json
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from locations import ROOT

ARCHITECTURE = ROOT / "docs" / "architecture.md"
TOP = ("controller", "plant", "fmu_src", "cosim")
MAX_LINES = 500

# room -> rooms it may import (docs/architecture.md, "Imports flow one way")
ALLOWED = {
    "controller": set(),
    "plant": set(),
    "fmu_src": {"controller", "plant"},
    "cosim.config": {"controller", "plant"},
    "cosim.records": set(),
    "cosim.engine": {"fmu_src", "controller", "plant"},
    "cosim.linear": {"cosim.engine", "cosim.records", "cosim.config", "fmu_src", "controller", "plant"},
    "cosim.sweep": {"cosim.engine", "cosim.records", "cosim.config", "fmu_src", "controller", "plant"},
    "cosim.tune": {"cosim.linear", "cosim.engine", "cosim.records", "cosim.config", "fmu_src", "controller", "plant"},
    "cosim.commands": {"cosim.linear", "cosim.sweep", "cosim.tune", "cosim.engine", "cosim.records", "cosim.config",
                       "fmu_src", "controller", "plant"},
    "cosim": {"cosim.commands"},  # cli.py
}


def modules():
    """(dotted name without wmr_ismc, path) of every Python module of the installed packages."""
    for top in TOP:
        for path in sorted((ROOT / top).rglob("*.py")):
            if "__pycache__" in path.parts:
                continue
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            yield ".".join(parts), path


def room_of(name):
    """The longest key of ALLOWED that is ``name`` or a package above it."""
    candidates = [room for room in ALLOWED if name == room or name.startswith(room + ".")]
    return max(candidates, key=len)


def project_imports(name, path):
    """Dotted names (without wmr_ismc) of the project modules that ``path`` imports, anywhere in it."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - (node.level - 1)] if node.level > 1 else base
                target = ".".join(base + ([node.module] if node.module else []))
                found.update(f"{target}.{a.name}" if not node.module else target for a in node.names)
            elif node.module and node.module.startswith("wmr_ismc."):
                found.add(node.module.removeprefix("wmr_ismc."))
            elif node.module == "wmr_ismc":
                found.update(a.name for a in node.names)
        elif isinstance(node, ast.Import):
            found.update(a.name.removeprefix("wmr_ismc.") for a in node.names if a.name.startswith("wmr_ismc."))
    return found


def bundled_runtime(path):
    """The pythonfmu adapters import only inside their FMU bundle, where ``.`` is the library."""
    return path.parent.name == "python" and path.parent.parent.name == "fmu_src"


def test_no_module_imports_a_room_it_may_not():
    wrong = []
    for name, path in modules():
        if bundled_runtime(path):
            continue
        own = room_of(name)
        for target in project_imports(name, path):
            other = room_of(target)
            if other != own and other not in ALLOWED[own]:
                wrong.append(f"{name} imports {target} ({own} -> {other})")
    assert not wrong, "\n".join(wrong)


def test_there_is_no_import_circle():
    known = {name for name, _ in modules()}
    graph = {}
    for name, path in modules():
        if bundled_runtime(path):
            continue
        targets = set()
        for target in project_imports(name, path):
            while target and target not in known:  # `from .x import name` -> module x
                target = target.rpartition(".")[0]
            if target and target != name:
                targets.add(target)
        graph[name] = targets
    # a package's __init__ importing its own submodules is how a package exposes them
    for name in graph:
        graph[name] = {t for t in graph[name] if not t.startswith(name + ".")}
    state = {}

    def visit(node, trail):
        state[node] = "open"
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == "open":
                cycle = trail[trail.index(nxt):] + [nxt] if nxt in trail else [node, nxt]
                pytest.fail("import circle: " + " -> ".join(cycle))
            if nxt not in state:
                visit(nxt, trail + [nxt])
        state[node] = "done"

    for node in sorted(graph):
        if node not in state:
            visit(node, [node])


def test_modules_of_cosim_and_fmu_src_stay_short():
    long = [f"{path.relative_to(ROOT)}: {n} lines" for name, path in modules()
            if name.split(".")[0] in ("cosim", "fmu_src") and (n := len(path.read_text().splitlines())) > MAX_LINES]
    assert not long, "\n".join(long)


def test_every_package_has_a_docstring_and_every_named_package_exists():
    packages = [path.parent for _, path in modules() if path.name == "__init__.py"]
    missing = [str(p.relative_to(ROOT)) for p in packages if not ast.get_docstring(ast.parse((p / "__init__.py").read_text()))]
    assert not missing, f"packages without a docstring: {missing}"
    named = set(re.findall(r"`((?:cosim|fmu_src|controller|plant)(?:/[a-z_]+)*)/`", ARCHITECTURE.read_text()))
    assert {"cosim/engine", "cosim/linear", "cosim/sweep", "cosim/records", "cosim/commands", "cosim/config"} <= named
    absent = [n for n in named if not (ROOT / n / "__init__.py").is_file()]
    assert not absent, f"docs/architecture.md names packages that do not exist: {absent}"
    rooms = {p.relative_to(ROOT).as_posix() for p in packages if p.parent.name == "cosim"} - {"cosim/scenarios",
                                                                                            "cosim/sweeps"}
    assert rooms <= named, f"packages of cosim/ that docs/architecture.md does not describe: {rooms - named}"


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    # from a copy of the repository without build/: setuptools would otherwise reuse what an
    # older build left in build/lib, and the test would judge that instead of the sources
    source = tmp_path_factory.mktemp("source") / "wmr-ismc"
    def ignore(folder, names):
        generated = {"build", "results", "dist", ".git", ".hypothesis", ".pytest_cache"} if Path(folder) == ROOT else set()
        return [n for n in names if n in generated or n == "__pycache__" or n.endswith(".egg-info")]

    shutil.copytree(ROOT, source, ignore=ignore)
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "--quiet",
                    "-w", str(out), str(source)], check=True, capture_output=True, text=True)
    (path,) = out.glob("wmr_ismc-*.whl")
    return path


def test_the_wheel_installs_only_its_own_top_level_name(wheel):
    with zipfile.ZipFile(wheel) as zf:
        names = zf.namelist()
    top = {n.split("/")[0] for n in names if not n.split("/")[0].endswith((".dist-info", ".data"))}
    assert top == {"wmr_ismc"}
    # what a run needs beyond the Python modules: packaged data and the bundled adapters
    data = [p for folder, patterns in (("cosim/scenarios", ("*.toml", "*.csv")), ("cosim/sweeps", ("*.toml",)),
                                       ("fmu_src/python", ("*.py",)), ("fmu_src/native/src", ("*.c", "*.h")),
                                       ("fmu_src/native/controller", ("*.c", "*.h")),
                                       ("fmu_src/native/WMRController", ("*.c", "*.h")),
                                       ("cosim/engine", ("*.c",)))
            for pattern in patterns for p in (ROOT / folder).glob(pattern)]
    assert len(data) > 10
    missing = [p for p in data if f"wmr_ismc/{p.relative_to(ROOT).as_posix()}" not in names]
    assert not missing, f"the wheel lacks {missing}"


def _see_the_dependencies_of_this_interpreter(venv_python):
    """Put this interpreter's site directories on the new venv's path, after its own.

    ``--system-site-packages`` would give the *base* interpreter's site-packages, which inside a
    virtual environment is not where the dependencies are. A ``.pth`` file lists the directories
    themselves, so their own ``.pth`` files (an editable install of this project among them) are
    not run: wmr_ismc can only come from the wheel.
    """
    import site

    ours = [*site.getsitepackages(), *([site.getusersitepackages()] if site.ENABLE_USER_SITE else [])]
    theirs = subprocess.run([venv_python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                            check=True, capture_output=True, text=True).stdout.strip()
    (Path(theirs) / "_wmr_test_dependencies.pth").write_text("".join(f"{d}\n" for d in ours if Path(d).is_dir()))


def test_pip_install_of_the_wheel_then_wmr_cosim_run_works(wheel, tmp_path):
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    bin_dir = venv / ("Scripts" if sys.platform == "win32" else "bin")
    # the wheel first: with this interpreter's site directories in view, pip would find a non-editable
    # install of this project there and call the wheel already satisfied
    subprocess.run([bin_dir / "python", "-m", "pip", "install", "--no-deps", "--quiet", str(wheel)], check=True,
                   capture_output=True)
    _see_the_dependencies_of_this_interpreter(bin_dir / "python")
    where = subprocess.run([bin_dir / "python", "-c", "import wmr_ismc.controller as c; print(c.__file__)"],
                           check=True, capture_output=True, text=True, cwd=tmp_path).stdout.strip()
    assert Path(where).is_relative_to(venv), f"wmr_ismc came from {where}, not from the installed wheel"
    done = subprocess.run([bin_dir / "wmr-cosim", "run", "--stop", "1", "--out", "out"], cwd=tmp_path,
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "out" / "results.csv").is_file() and (tmp_path / "out" / "summary.json").is_file()
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    # built from the installed copy (the native FMUs from the C files the wheel ships)
    assert (tmp_path / "build" / "fmus" / summary["runtime"] / "WMRController.fmu").is_file()
    # and the stepping kernel from the C files the wheel ships (the Python loop if they were missing)
    from wmr_ismc.fmu_src import native_build
    assert summary["master_loop"] == ("kernel" if native_build.available() else "python")
