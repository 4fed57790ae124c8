"""The native FMUs' binaries for other platforms: what each is, what it exports, and how it computes.

aarch64 Linux runs here under qemu-user: the project's plain C hosts (native_host.c, native_host3.c),
compiled for aarch64 with the same cross compiler, co-simulate paper-circle with the aarch64 binaries and
must give what the x86_64 hosts give with the x86_64 binaries, bit for bit. The Windows and macOS
binaries cannot run here: their headers are read (LIEF) for the architecture and the exported FMI
functions. Without the cross compiler or the emulator these tests skip, saying what installs it.
"""

import logging
import math
import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import lief
import pytest
from fmpy import extract

from wmr_ismc.cosim.config import scenario as scenarios
from wmr_ismc.fmu_src import build, native_build, platforms

from c_hosts import host_arguments
from locations import HELPERS

MODELS = {"controller": "WMRController", "plant": "WMRPlant", "reference": "WMRReference"}
QEMU = "qemu-aarch64"
SYSROOT = Path("/usr/aarch64-linux-gnu")  # Debian's libc6-arm64-cross: the aarch64 glibc qemu-user loads
INSTALL_EMULATOR = "apt-get install qemu-user libc6-arm64-cross"
INSTALL_CROSS = "pip install 'wmr-ismc[cross]'"


def _needs_cross():
    if not platforms.zig_available():
        pytest.skip(f"no cross compiler: {INSTALL_CROSS}")


def _needs_emulator():
    _needs_cross()
    if shutil.which(QEMU) is None or not (SYSROOT / "lib").is_dir():
        pytest.skip(f"no aarch64 emulator with its C library: {INSTALL_EMULATOR}")


def fmi_functions(fmi):
    """The functions the standard's header of FMI version ``fmi`` declares (every FMU must export them)."""
    header = (native_build.NATIVE / "include" / f"fmi{fmi}Functions.h").read_text()
    return set(re.findall(rf"FMI{fmi}_Export\s+fmi{fmi}\w+TYPE\s+(fmi{fmi}\w+);", header))


@pytest.fixture(scope="module")
def native_fmus(native_fmu_paths, native_fmi3_paths):
    """{(FMI version, key): FMU path} of the six native FMUs."""
    return {(fmi, key): paths[key] for fmi, paths in ((2, native_fmu_paths), (3, native_fmi3_paths))
            for key in MODELS}


# -- what each binary is ----------------------------------------------------------------------------------

ARCHITECTURES = {  # LIEF's name of (format, architecture) for the FMI 3.0 tuple's first half
    ("ELF", "x86_64"): lief.ELF.ARCH.X86_64, ("ELF", "aarch64"): lief.ELF.ARCH.AARCH64,
    ("PE", "x86_64"): lief.PE.Header.MACHINE_TYPES.AMD64,
    ("MachO", "x86_64"): lief.MachO.Header.CPU_TYPE.X86_64, ("MachO", "aarch64"): lief.MachO.Header.CPU_TYPE.ARM64,
}
FORMATS = {".so": "ELF", ".dll": "PE", ".dylib": "MachO"}
OLDEST = {"MachO": (11, 0, 0), "ELF": (2, 28)}  # macOS 11, glibc 2.28: the targets of platforms.PLATFORMS


def _inspect(data, extension):
    """(format, architecture, exported names without Mach-O's leading underscore, the oldest system it loads
    on: Mach-O's minimum macOS, ELF's newest glibc symbol version, as tuples of ints) of a shared library."""
    binary = lief.parse(list(data))
    kind = FORMATS[extension]
    assert type(binary).__module__.endswith(kind), (type(binary), extension)
    arch = {"ELF": lambda: binary.header.machine_type, "PE": lambda: binary.header.machine,
            "MachO": lambda: binary.header.cpu_type}[kind]()
    names = {f.name[1:] if kind == "MachO" and f.name.startswith("_") else f.name for f in binary.exported_functions}
    needs = None
    if kind == "MachO":
        needs = tuple(binary.build_version.minos)
    elif kind == "ELF":
        needs = max(tuple(map(int, a.name.split("_")[1].split("."))) for r in binary.symbols_version_requirement
                    for a in r.get_auxiliary_symbols() if a.name.startswith("GLIBC_"))
    return kind, arch, names, needs


def test_every_binary_is_of_its_platform_and_exports_exactly_the_fmi_functions(native_fmus):
    """Each binaries/<folder>/ holds a library of that folder's format and architecture (the tuple's first
    half; linux64, win64, darwin64 are x86_64) exporting every function of its FMI version's header and,
    on ELF and Mach-O (visibility hidden), nothing else."""
    seen = set()
    for (fmi, key), fmu in native_fmus.items():
        expected = fmi_functions(fmi)
        assert len(expected) == {2: 44, 3: 75}[fmi]  # the headers' counts, as tests/test_native.py has them
        with zipfile.ZipFile(fmu) as archive:
            libraries = [n for n in archive.namelist() if n.startswith("binaries/")]
            for p in platforms.PLATFORMS:
                entry = f"binaries/{platforms.folder(p, fmi)}/{MODELS[key]}{p.extension}"
                if entry not in libraries:
                    continue
                kind, arch, exported, needs = _inspect(archive.read(entry), p.extension)
                assert arch == ARCHITECTURES[kind, p.fmi3.split("-")[0]], entry
                if p.fmi3 != platforms.host_tuple():  # zig's: the oldest systems its target names
                    assert needs is None or needs <= OLDEST[kind], (entry, needs)
                assert expected <= exported, f"{fmu.name}:{entry} lacks {sorted(expected - exported)}"
                if kind != "PE":  # Mach-O's linker adds its two symbols of the image itself
                    assert {n for n in exported if not n.startswith("fmi")} <= {"_mh_dylib_header", "__dso_handle"}
                seen.add(p.fmi3)
            assert len(libraries) == len(platforms.carried(fmu, fmi)[0])  # one library a folder, no strays
    assert platforms.host_tuple() in seen
    print(f"binaries checked for: {', '.join(sorted(seen))}")


def test_with_the_cross_compiler_every_fmu_carries_every_platform(native_fmus):
    _needs_cross()
    for (fmi, key), fmu in native_fmus.items():
        assert platforms.carried(fmu, fmi)[0] == [platforms.folder(p, fmi) for p in platforms.PLATFORMS], fmu.name


def test_the_build_reports_the_platforms_once_per_folder_and_why_one_is_missing(tmp_path, caplog):
    with caplog.at_level(logging.INFO, logger="wmr_ismc.fmu_src.build"):
        built = build.build_runtimes(tmp_path, runtime="native", fmi="all")
    reports = [r.getMessage() for r in caplog.records if "the platforms of each FMU" in r.getMessage()]
    assert len(reports) == 1 and reports[0].startswith(f"{tmp_path / 'native'}: "), reports
    found = platforms.toolchains()
    for (_, fmi), paths in built.items():
        for key in MODELS:
            expected = [platforms.folder(p, fmi) for p in platforms.PLATFORMS if not isinstance(found[p.fmi3], str)]
            assert platforms.carried(paths[key], fmi)[0] == expected
            assert f"{paths[key].name}" in reports[0]
    for p in platforms.PLATFORMS:
        assert (f"no {p.fmi3} binary: {found[p.fmi3]}" in reports[0]) == isinstance(found[p.fmi3], str), reports[0]
    # a command that finds the FMUs up to date builds nothing and says nothing
    from wmr_ismc.cosim.engine import runners
    caplog.clear()
    with caplog.at_level(logging.INFO):
        runners.ensure_fmus(tmp_path, "native", 3)
    assert not [r for r in caplog.records if "platforms" in r.getMessage() or "building" in r.getMessage()]


def test_without_a_cross_compiler_the_reason_names_what_installs_one(monkeypatch):
    monkeypatch.setattr(platforms, "zig_available", lambda: False)
    which = shutil.which
    monkeypatch.setattr(platforms.shutil, "which", lambda name: None if name == platforms.MINGW else which(name))
    reasons = platforms.toolchains()
    assert not isinstance(reasons[platforms.host_tuple()], str)  # the host's compiler
    for p in platforms.PLATFORMS:
        if p.fmi3 != platforms.host_tuple():
            assert INSTALL_CROSS in reasons[p.fmi3], reasons[p.fmi3]
    assert "gcc-mingw-w64-x86-64" in reasons["x86_64-windows"]


# -- aarch64 under qemu-user ---------------------------------------------------------------------------

def _hosts(tmp_path, source, libraries):
    """The plain C host ``source`` compiled for this machine and for aarch64 (same flags)."""
    flags = ["-std=c99", "-O2", "-ffp-contract=off", f"-I{native_build.NATIVE / 'include'}", str(HELPERS / source)]
    x86 = tmp_path / f"{source}.x86_64"
    arm = tmp_path / f"{source}.aarch64"
    subprocess.run([native_build.c_compiler(), *flags, "-o", str(x86), *libraries], check=True)
    zig = [sys.executable, "-m", "ziglang", "cc", "-target", platforms.BY_TUPLE["aarch64-linux"].zig_target]
    subprocess.run([*zig, *flags, "-o", str(arm), *libraries], check=True, cwd=tmp_path)
    return x86, arm


def _run(command, arm):
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "LD_PRELOAD"))}
    if arm:
        command = [QEMU, "-L", str(SYSROOT), *command]
    done = subprocess.run(command, capture_output=True, text=True, env=env, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    return done.stdout


def _on_the_circle(x, y):
    """The distance of (x, y) from paper-circle's reference (radius 2 m about the origin)."""
    return abs(math.hypot(x, y) - 2.0)


@pytest.mark.parametrize("fmi", (2, 3))
def test_aarch64_binaries_cosimulate_paper_circle_as_the_x86_64_ones_bit_for_bit(fmi, native_fmus, tmp_path):
    """paper-circle from the paper's start, 40 s at 1 ms (40,000 steps): the aarch64 controller and plant in
    the aarch64 host under qemu-user against the x86_64 pair in the x86_64 host, the same numbers to the last
    bit (17 digits round-trip a double): FMI 3.0 every 0.1 s (pose, speeds, torques commanded and applied),
    FMI 2.0 the final pose and torques. The run tracks the circle, so two broken runs cannot agree by chance."""
    _needs_emulator()
    scenario = scenarios.load("paper-circle")
    unzipped = {key: extract(str(native_fmus[fmi, key]), unzipdir=str(tmp_path / key)) for key in ("controller", "plant")}
    args = [unzipped["controller"], unzipped["plant"], repr(scenario.stop_time), repr(scenario.step),
            *host_arguments(scenario)]
    if fmi == 2:
        x86, arm = _hosts(tmp_path, "native_host.c", ["-ldl"])
        results = {name: _run([str(host), *args], name == "aarch64") for name, host in (("x86_64", x86), ("aarch64", arm))}
        x, y, _, tau_r, tau_l = map(float, results["x86_64"].split())
    else:
        x86, arm = _hosts(tmp_path, "native_host3.c", ["-ldl", "-lm"])
        recorded = [a for name in ("pose.x", "pose.y", "pose.theta", "velocity.v", "velocity.w", "tau.right",
                                   "tau.left", "tau_applied.right", "tau_applied.left") for a in ("record", name)]
        results = {}
        for name, host in (("x86_64", x86), ("aarch64", arm)):
            csv = tmp_path / f"{name}.csv"
            final = _run([str(host), *args, "csv", str(csv), "every", "100", *recorded], name == "aarch64")
            results[name] = final + csv.read_text()
        rows = results["x86_64"].splitlines()
        assert len(rows) == 1 + 1 + 401  # the final pose, the header, t = 0, 0.1, ..., 40 s
        x, y, *_, tau_r, tau_l = map(float, rows[-1].split(",")[1:8])
    print(f"FMI {fmi}.0, x86_64 and aarch64: final x = {x!r}, y = {y!r}, tau = ({tau_r!r}, {tau_l!r})")
    assert _on_the_circle(x, y) < 0.01 and max(abs(tau_r), abs(tau_l)) <= 0.7
    assert results["aarch64"] == results["x86_64"]
