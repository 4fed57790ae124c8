"""The platforms a native FMU carries a binary for, the compiler that makes each, and the build's report.

Every native FMU carries ``sources/`` and a binary for each platform a compiler is found for: the
host's own with the host's C compiler (``$CC``, cc, gcc or clang), and every other one with zig's C
compiler from PyPI (``pip install 'wmr-ismc[cross]'``, run as ``python -m ziglang cc``), or for
win64 with MinGW-w64 where zig is not installed. The folders are FMI 3.0's platform tuples, and in
FMI 2.0 the standard's names for 64-bit x86 (linux64, win64, darwin64) and, for the others, the FMI
3.0 tuples, as FMI 2.0.4 (section 2.3) says. The compile flags of :data:`native_build.CFLAGS` are the
same for every platform; the link flags here only shape the library (docs/fmu.md, "Platforms").
"""

import importlib.util
import os
import platform as host_machine
import shutil
import sys
import tempfile
import zipfile
from collections import namedtuple
from pathlib import Path

# fmi2, fmi3: the binaries/ folder per FMI version; zig_target: zig's -target; extension of the library
Platform = namedtuple("Platform", "fmi2 fmi3 zig_target extension")

PLATFORMS = (
    # glibc 2.28 (2018): the oldest the aarch64 boards in use run (Debian 10, Ubuntu 18.10, Raspberry Pi OS 10)
    Platform("linux64", "x86_64-linux", "x86_64-linux-gnu.2.28", ".so"),
    Platform("aarch64-linux", "aarch64-linux", "aarch64-linux-gnu.2.28", ".so"),
    Platform("win64", "x86_64-windows", "x86_64-windows-gnu", ".dll"),
    # macOS 11, the oldest zig supports (its default is its newest, which older Macs refuse to load)
    Platform("darwin64", "x86_64-darwin", "x86_64-macos.11.0", ".dylib"),
    Platform("aarch64-darwin", "aarch64-darwin", "aarch64-macos.11.0", ".dylib"),
)
BY_TUPLE = {p.fmi3: p for p in PLATFORMS}

# only the FMI functions exported (the headers mark them), position-independent
ELF_FLAGS = ("-shared", "-fPIC", "-fvisibility=hidden")
# MinGW: no PE timestamp, no symbol table, no image base hashed from the path: reproducible; the gcc runtime
# linked in, so the DLL needs only Windows' own
MINGW_FLAGS = ("-shared", "-static-libgcc", "-s", "-Wl,--no-insert-timestamp", "-Wl,--disable-auto-image-base")
# zig: no debug information and no symbol table, which would hold the build folder's path: reproducible
ZIG_FLAGS = ("-g0", "-s")
LINK_FLAGS = {".so": ELF_FLAGS, ".dylib": ELF_FLAGS, ".dll": ("-shared",)}

MINGW = "x86_64-w64-mingw32-gcc"
CROSS_HINT = "pip install 'wmr-ismc[cross]' (zig's C compiler)"
MINGW_HINT = "apt-get install gcc-mingw-w64-x86-64"

# (command, link flags, what its environment needs besides the process's) of one platform's compiler
Toolchain = namedtuple("Toolchain", "command flags environment")


def host_tuple():
    """The FMI 3.0 platform tuple of this machine, or None if no native FMU is built for it."""
    arch = {"x86_64": "x86_64", "amd64": "x86_64", "aarch64": "aarch64", "arm64": "aarch64"}.get(
        host_machine.machine().lower())
    system = "linux" if sys.platform.startswith("linux") else "darwin" if sys.platform == "darwin" else None
    tuple_ = f"{arch}-{system}"
    return tuple_ if tuple_ in BY_TUPLE else None


def host_compiler():
    """The C compiler for this machine (``$CC``, else cc, gcc or clang), or None."""
    for name in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if name and shutil.which(name):
            return shutil.which(name)
    return None


def zig_available():
    """Whether the cross compiler of the ``cross`` extra (PyPI's ziglang) is installed."""
    return importlib.util.find_spec("ziglang") is not None


def zig_environment():
    """zig keeps its cache (the targets' C libraries, compiled once: minutes) under $HOME or $XDG_CACHE_HOME,
    and refuses to run without either; a process without them (a service, a bare environment) gets the one
    of the user's home folder from the password database, or else one in the temporary folder."""
    if any(os.environ.get(name) for name in ("ZIG_GLOBAL_CACHE_DIR", "XDG_CACHE_HOME", "HOME")):
        return {}
    try:
        root = Path.home() / ".cache"
    except (KeyError, RuntimeError):  # no home folder at all
        root = Path(tempfile.gettempdir())
    return {"ZIG_GLOBAL_CACHE_DIR": str(root / "zig")}


def toolchains():
    """{FMI 3.0 platform tuple: Toolchain, or the reason there is none (a sentence with the remedy)}."""
    host, cc, zig = host_tuple(), host_compiler(), zig_available()
    found = {}
    for p in PLATFORMS:
        flags = LINK_FLAGS[p.extension]
        if p.fmi3 == host and cc is not None:
            found[p.fmi3] = Toolchain((cc,), flags, {})
        elif zig:
            found[p.fmi3] = Toolchain((sys.executable, "-m", "ziglang", "cc", "-target", p.zig_target), flags + ZIG_FLAGS,
                                      zig_environment())
        elif p.extension == ".dll" and shutil.which(MINGW):
            found[p.fmi3] = Toolchain((shutil.which(MINGW),), MINGW_FLAGS, {})
        elif p.fmi3 == host:
            found[p.fmi3] = f"no C compiler (apt-get install gcc, set CC, or {CROSS_HINT})"
        else:
            found[p.fmi3] = (f"no cross compiler ({CROSS_HINT}"
                             + (f"; or for win64 alone {MINGW_HINT})" if p.extension == ".dll" else ")"))
    return found


def folder(platform, fmi):
    """The binaries/ folder of ``platform`` in an FMU of FMI version ``fmi``."""
    return platform.fmi2 if fmi == 2 else platform.fmi3


def carried(fmu, fmi):
    """The binaries/ folders in the FMU file ``fmu`` of FMI version ``fmi``, in the order of :data:`PLATFORMS`
    (others after them), and whether it has C sources (a native FMU)."""
    with zipfile.ZipFile(fmu) as archive:
        names = archive.namelist()
    found = {name.split("/")[1] for name in names if name.startswith("binaries/") and name.count("/") > 1}
    order = [folder(p, fmi) for p in PLATFORMS]
    ordered = sorted(found, key=lambda name: (order.index(name) if name in order else len(order), name))
    return ordered, any(name.startswith("sources/") and name.endswith(".c") for name in names)


def report(directory, fmus):
    """One message for the build folder ``directory``: which platforms each of the FMU files ``fmus`` got
    (those with the same set on one line) and why any platform of :data:`PLATFORMS` is missing."""
    lines, missing = {}, set()
    for fmu in sorted(fmus, key=lambda path: path.name):
        fmi = 3 if fmu.stem.endswith("-fmi3") else 2
        got, native = carried(fmu, fmi)
        lines.setdefault(", ".join(got) or "no binary", []).append(fmu.name)
        if native:
            missing |= {p.fmi3 for p in PLATFORMS if folder(p, fmi) not in got}
    text = [f"{directory}: the platforms of each FMU"]
    text += [f"  {', '.join(names)}: {platforms}" for platforms, names in lines.items()]
    reasons = toolchains()
    text += [f"  no {p.fmi3} binary: {reasons[p.fmi3]}" for p in PLATFORMS
             if p.fmi3 in missing and isinstance(reasons[p.fmi3], str)]
    return "\n".join(text)
