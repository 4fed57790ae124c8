"""Build the native (C) FMUs of every model folder in MODELS, for FMI 2.0 and 3.0, reproducibly.

The C sources are in ``fmu_src/native/``: the glue both FMI versions share (``src/instance.c``)
behind the entry points of each (``src/fmi2Functions.c``, ``src/fmi3Functions.c``), one model
folder per FMU (``WMRController/``, ``WMRPlant/``) and the standard headers (``include/``). A model
with continuous states (the plant) is Model Exchange too, in the same zip. What the C code must
agree on with the Python tables is generated here, never written by hand: ``config.h`` (the
Inputs, Outputs and Parameters structs, model name, GUID, number of states, log categories) and
``variables.c`` (the variable table: names, value references, types, starts, bounds, units), from
:mod:`fmu_src.description`, which also writes modelDescription.xml for both runtimes (FMI 3.0:
:mod:`fmu_src.fmi3_description`).

Each FMU carries a binary for every platform a compiler is found for (:mod:`fmu_src.platforms`: the
host's with its C compiler, the others with zig's from the ``cross`` extra, win64 also with MinGW-w64)
and ``sources/`` (all files flat, listed in ``<SourceFiles>``; FMI 3.0: ``buildDescription.xml``), so
a tool can compile it for yet another platform. The compile flags keep the arithmetic that of
Python's on every platform: ``-ffp-contract=off`` (no fused multiply-add), no fast-math. The GUID is a
hash of the sources and the description; the zip is written like the python runtime's (sorted
entries, fixed times), and the compilers run on fixed relative paths without debug information, so
two builds are byte-identical.
"""

import hashlib
import logging
import os
import shutil
import subprocess
import tempfile
import uuid
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from wmr_ismc import controller
from wmr_ismc.controller.parameters import CHOICES
from wmr_ismc.controller.sampled import N_MEASURED

from . import description, fmi3_description, platforms
from .archive import write_zip

log = logging.getLogger(__name__)

NATIVE = Path(__file__).resolve().parent / "native"
FMI_VERSIONS = (2, 3)
# the standard headers and the glue of each FMI version: the version's entry points over the shared
# instance code (src/instance.c), which includes no FMI header, as the model does not
STANDARD_HEADERS = {2: ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"),
                    3: ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h")}
GLUE = {fmi: (f"fmi{fmi}Functions.c", "instance.c", "instance.h", "model.h") for fmi in FMI_VERSIONS}
MODEL_FILES = ("model.c", "model_state.h")
# the C twins of controller/ (native/controller/, one file per module of the same name; pyfloat: Python's own
# float operations) that each model compiles: the controller all, the reference generator the trajectories
CONTROLLER = NATIVE / "controller"
TRAJECTORY_FILES = ("pyfloat", "kinematic", "bspline", "trajectories")
CONTROLLER_FILES = TRAJECTORY_FILES + ("nominal_model", "dynamic", "heading", "speed_limits", "lead", "join", "check",
                                       "step_bound", "sampled", "paper_law", "damped_law", "baseline_law")
LIBRARIES = {model: tuple(f"{name}{suffix}" for name in names for suffix in (".c", ".h"))
             for model, names in (("WMRController", CONTROLLER_FILES), ("WMRReference", TRAJECTORY_FILES),
                                  ("WMRPlant", ()))}
# the same on every platform, so that every binary does the same IEEE operations in the same order: no fused
# multiply-add (clang, and so zig, contracts by default; aarch64 has FMA instructions), no fast-math
CFLAGS = ("-std=c99", "-O2", "-ffp-contract=off", "-fno-fast-math", "-Wall", "-Wextra")
MINGW = platforms.MINGW
INSTALL_HINT = ("install a C compiler to build the native FMUs (Debian/Ubuntu: apt-get install gcc; "
                f"or set CC); the other platforms' binaries need {platforms.CROSS_HINT}")

# the parameter that says what a call completed with a warning returns (controller/parameters.py)
WARNING_STATUS = "fmi.warning_status"

MODELS = {
    # FMU name: (its description.Structure for model_exchange = False/True, signal tables whose
    # attributes name the C fields, whether it has continuous states: then it is Model Exchange too)
    "WMRController": (description.controller_structure, controller.INPUTS + controller.OUTPUTS, False),
    "WMRPlant": (description.plant_structure, (), True),
    "WMRReference": (description.reference_structure, tuple(controller.INPUTS[N_MEASURED:]), False),
}


def fmu_name(model_name, fmi=2):
    """The file name of a native FMU: ``WMRPlant.fmu`` (FMI 2.0), ``WMRPlant-fmi3.fmu`` (FMI 3.0)."""
    return f"{model_name}.fmu" if fmi == 2 else f"{model_name}-fmi{fmi}.fmu"


def model_structure(model_name):
    """The description.Structure of the native ``model_name`` (Model Exchange where it has states)."""
    make_structure, _, model_exchange = MODELS[model_name]
    return make_structure(model_exchange)


# AddressSanitizer + UndefinedBehaviorSanitizer builds (extra_cflags of build_fmu), for the tests
# and benchmarks/bench_reliability.py; a host process must preload the runtimes (sanitizer_environment)
SANITIZER_FLAGS = ("-fsanitize=address,undefined", "-fno-sanitize-recover=undefined", "-fno-omit-frame-pointer", "-g")
SANITIZER_REPORTS = ("AddressSanitizer", "runtime error:", "UndefinedBehaviorSanitizer", "LeakSanitizer")


class CompilerMissing(RuntimeError):
    """No C compiler: the native FMUs cannot be built here."""


def c_compiler():
    """The C compiler for this platform (``$CC``, else cc, gcc or clang), or None."""
    return platforms.host_compiler()


def available():
    """Whether the native FMUs can be built on this machine (with a binary for it)."""
    return c_compiler() is not None


def _runtime_library(name):
    compiler = c_compiler()
    if compiler is None:
        return None
    path = subprocess.run([compiler, f"-print-file-name={name}"], capture_output=True, text=True).stdout.strip()
    return path if os.path.isabs(path) and os.path.exists(path) else None


def sanitizer_environment(base=None):
    """``base`` (default os.environ) with the sanitizer runtimes preloaded, so that a Python host
    can load a SANITIZER_FLAGS build; None if the compiler has no AddressSanitizer runtime.
    Leak detection is off: the interpreter keeps memory until exit by design."""
    asan = _runtime_library("libasan.so")
    if asan is None:
        return None
    env = dict(os.environ if base is None else base)
    env["LD_PRELOAD"] = " ".join(filter(None, (asan, _runtime_library("libubsan.so"))))
    env["ASAN_OPTIONS"] = "detect_leaks=0:abort_on_error=1"
    env["UBSAN_OPTIONS"] = "print_stacktrace=1:halt_on_error=1"
    return env


# -- generated C ------------------------------------------------------------------------------

def _c_string(text):
    return '"' + str(text).replace("\\", "\\\\").replace('"', '\\"') + '"'


def _c_double(value):
    if value == float("inf"):
        return "INFINITY"
    if value == float("-inf"):
        return "-INFINITY"
    return float(value).hex()  # exact: the C double is the Python float


def _field(var, attributes):
    return attributes.get(var.name, var.name.replace(".", "_").replace("-", "_"))


def _struct(name, variables, attributes):
    c_types = {"Real": "double", "Integer": "ModelInteger", "Boolean": "ModelBoolean", "String": "const char *"}
    lines = ["typedef struct {"]
    lines += [f"    {c_types[v.type]} {_field(v, attributes)}; /* {v.name} [{v.unit}] */" for v in variables]
    if not variables:
        lines.append("    char unused;")
    return lines + [f"}} {name};", ""]


def generated_sources(model_name, guid):
    """{file name: bytes} of config.h and variables.c for ``model_name``."""
    _, signals, _ = MODELS[model_name]
    variables = model_structure(model_name).variables
    attributes = {s.name: s.attribute for s in signals}
    by_causality = {c: [v for v in variables if v.causality == c] for c in ("input", "output", "parameter")}
    names = [v.name for v in variables]
    states = [names.index(v.derivative) for v in variables if v.derivative is not None]
    header = ["/* generated by fmu_src/native_build.py from the Python parameter and signal tables: do not edit */",
              "#ifndef CONFIG_H", "#define CONFIG_H", "", "#include <stddef.h>", "",
              f"#define MODEL_NAME {_c_string(model_name)}", f"#define INSTANTIATION_TOKEN {_c_string(guid)}",
              f"#define N_VARIABLES {len(variables)}",
              f"#define N_STATES {len(states)} /* continuous states (Model Exchange) */",
              "#define STATE_REFERENCES {" + ", ".join(str(i) for i in states) + "}",
              "#define LOG_CATEGORIES {" + ", ".join(_c_string(name) for name, _ in description.LOG_CATEGORIES) + "}",
              ""]
    # the largest value of each bounded Integer parameter, for what the model sizes by it (a buffer of past values)
    header += [f"#define MAX_{_field(v, attributes).upper()} {int(v.high)}" for v in by_causality["parameter"]
               if v.type == "Integer" and v.high is not None]
    header.append("")
    if WARNING_STATUS in names:  # the glue returns a warning as this parameter says (instance.c, warning_status)
        header += [f"#define WARNING_STATUS_REFERENCE {names.index(WARNING_STATUS)} /* {WARNING_STATUS} */", ""]
    for struct, causality in (("Inputs", "input"), ("Outputs", "output"), ("Parameters", "parameter")):
        header += _struct(struct, by_causality[causality], attributes)
    header += ["extern const VariableInfo VARIABLES[N_VARIABLES];", "", "#endif", ""]

    struct_of = {"input": "Inputs", "output": "Outputs", "parameter": "Parameters"}
    table = ["/* generated by fmu_src/native_build.py from the Python parameter and signal tables: do not edit */",
             "#include <math.h>", "", '#include "model.h"', ""]
    for name, choices in CHOICES.items():
        if any(v.name == name for v in variables):
            table.append(f"static const char *const CHOICES_{_field_name(name)}[] = "
                         "{" + ", ".join(_c_string(c) for c in choices) + ", NULL};")
    table += ["", "const VariableInfo VARIABLES[N_VARIABLES] = {"]
    for reference, v in enumerate(variables):
        numeric = v.type in ("Real", "Integer") and v.start is not None
        start = v.start if numeric else (1.0 if v.type == "Boolean" and v.start else 0.0)
        low = -float("inf") if v.low is None else v.low
        high = float("inf") if v.high is None else v.high
        choices = f"CHOICES_{_field_name(v.name)}" if v.name in CHOICES else "NULL"
        offset = (str(states.index(names.index(v.derivative))) if v.causality == "local"
                  else f"offsetof({struct_of[v.causality]}, {_field(v, attributes)})")
        table.append(f"    /* {reference} */ {{{_c_string(v.name)}, TYPE_{v.type.upper()}, "
                     f"CAUSALITY_{v.causality.upper()}, {offset}, "
                     f"{_c_double(start)}, {_c_string(v.start if v.type == 'String' else '')}, "
                     f"{_c_double(low)}, {_c_double(high)}, {int(bool(v.strict))}, {choices}, {_c_string(v.unit)}}},")
    table += ["};", ""]
    return {"config.h": "\n".join(header).encode(), "variables.c": "\n".join(table).encode()}


def _field_name(name):
    return name.replace(".", "_").replace("-", "_")


def source_files(model_name, fmi=2):
    """The translation units of ``model_name`` (listed in the description, compiled in this order)."""
    return (f"fmi{fmi}Functions.c", "instance.c", "model.c",
            *(name for name in LIBRARIES[model_name] if name.endswith(".c")), "variables.c")


def hand_written_sources(model_name, model_dir=None, fmi=2):
    """{file name: bytes} of the glue, the model, its libraries and the standard headers (flat, as in
    sources/); the model files come from ``model_dir`` if given (e.g. a no-op model for a benchmark)."""
    files = {name: (NATIVE / "include" / name).read_bytes() for name in STANDARD_HEADERS[fmi]}
    files.update({name: (NATIVE / "src" / name).read_bytes() for name in GLUE[fmi]})
    files.update({name: (CONTROLLER / name).read_bytes() for name in LIBRARIES[model_name]})
    files.update({name: (Path(model_dir or NATIVE / model_name) / name).read_bytes() for name in MODEL_FILES})
    return files


def _description(model_name, fmi, units):
    """A function of the GUID giving modelDescription.xml of FMI version ``fmi``."""
    structure = model_structure(model_name)
    model_exchange = MODELS[model_name][2]
    tool = "wmr-ismc native (C99)"
    if fmi == 3:
        return lambda guid: fmi3_description.model_description(model_name, structure, guid,
                                                               f"{tool} + fmu_src/native_build.py", model_exchange)
    skeleton = description.skeleton(model_name, structure.variables, tool, units, model_exchange)
    return lambda guid: description.rewrite(skeleton, structure.variables, structure.initial, guid,
                                            structure.output_dependencies, structure.derivative_dependencies)


# -- compiling ------------------------------------------------------------------------------

def compile_binary(sources_dir, units, output, compiler, flags, extra_flags=(), environment=None):
    """Compile the translation units ``units`` in ``sources_dir`` into the shared library ``sources_dir/output``
    (a bare file name: the linker may hash the path it is given into the binary); ``compiler`` is a path or
    a command (a tuple: ``python -m ziglang cc -target ...``), run with ``environment`` added to the process's."""
    command = [*(compiler if isinstance(compiler, tuple) else (compiler,)), *CFLAGS, *flags, *extra_flags, "-I.",
               *units, "-o", output, "-lm"]
    result = subprocess.run(command, cwd=sources_dir, capture_output=True, text=True,
                            env={**os.environ, **environment} if environment else None)
    if result.returncode != 0:
        raise RuntimeError(f"{' '.join(command)} failed in {sources_dir}:\n{result.stderr.strip()}")
    if result.stderr.strip():
        log.warning("%s: %s", " ".join(command[:len(compiler)] if isinstance(compiler, tuple) else [compiler]),
                    result.stderr.strip())
    return Path(sources_dir) / output


def build_fmu(model_name, out_dir, extra_cflags=(), model_dir=None, fmi=2):
    """Build the native ``model_name`` FMU of FMI version ``fmi`` into ``out_dir``; returns its path
    (:func:`fmu_name`). It carries a binary for every platform of :data:`platforms.PLATFORMS` a compiler is
    found for (:func:`platforms.toolchains`).

    ``extra_cflags`` (e.g. sanitizers) and ``model_dir`` (replacing ``fmu_src/native/<model_name>/``:
    model.c and model_state.h) make a test build: the host's binary only, with these flags.

    Raises
    ------
    CompilerMissing
        If there is no C compiler for this machine.
    """
    if c_compiler() is None or platforms.host_tuple() is None:
        raise CompilerMissing(f"no C compiler found: {INSTALL_HINT}")
    if fmi not in FMI_VERSIONS:
        raise ValueError(f"FMI version {fmi!r}: the native FMUs are built for {', '.join(map(str, FMI_VERSIONS))}")
    units = source_files(model_name, fmi)
    xml = _description(model_name, fmi, units)
    sources = hand_written_sources(model_name, model_dir, fmi)
    if fmi == 3:  # FMI 3.0 lists the sources of a source FMU here, not in the model description
        sources["buildDescription.xml"] = fmi3_description.build_description(model_name, units)
    digest = hashlib.sha256(xml(""))
    for name, data in sorted({**sources, **generated_sources(model_name, "")}.items()):
        digest.update(name.encode() + b"\0" + data + b"\0")
    digest.update(" ".join(CFLAGS + tuple(extra_cflags)).encode())
    guid = "{" + str(uuid.UUID(bytes=digest.digest()[:16], version=5)) + "}"
    sources.update(generated_sources(model_name, guid))

    entries = {"modelDescription.xml": xml(guid)}
    entries.update({f"sources/{name}": data for name, data in sources.items()})
    test_build = bool(extra_cflags) or model_dir is not None
    found = platforms.toolchains()
    with tempfile.TemporaryDirectory(prefix="wmr_native_") as tmp:
        work = Path(tmp) / "sources"
        work.mkdir()
        for name, data in sources.items():
            (work / name).write_bytes(data)
        binaries = {}
        for platform in platforms.PLATFORMS:
            toolchain = found[platform.fmi3]
            if isinstance(toolchain, str) or (test_build and platform.fmi3 != platforms.host_tuple()):
                continue
            library = f"{model_name}{platform.extension}"
            binaries[f"binaries/{platforms.folder(platform, fmi)}/{library}"] = (
                library, toolchain.command, toolchain.flags, extra_cflags, toolchain.environment)
        # each compiler writes its own folder (the same file name for several platforms), all at once
        with ThreadPoolExecutor(len(binaries)) as pool:
            built = {entry: pool.submit(_compile_apart, work, entry, units, *how) for entry, how in binaries.items()}
            entries.update({entry: future.result() for entry, future in built.items()})
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / fmu_name(model_name, fmi)
    write_zip(path, entries)
    log.info("wrote %s (native, FMI %d.0, guid %s)", path, fmi, guid)
    return path


def _compile_apart(work, entry, units, library, compiler, flags, extra_flags, environment):
    """The bytes of one platform's ``library``, compiled in a copy of the sources named after its entry (the
    compilers run at once and their outputs share a name)."""
    apart = work.parent / entry.split("/")[1]
    shutil.copytree(work, apart)
    return compile_binary(apart, units, library, compiler, flags, extra_flags, environment).read_bytes()


def build_twin_library(out_dir, model_name="WMRController", extra_sources=None):
    """A model's C code as one shared library for the tests (tests/twins/), never part of an FMU: its model.c and
    the C files of native/controller/ it uses, without the FMI glue, compiled for this machine with the FMUs'
    CFLAGS and every function visible, with ``extra_sources`` ({file name: bytes}: the tests' own helpers) beside
    them. Returns the path of ``<model_name>_twins.so``.

    Raises
    ------
    CompilerMissing
        If there is no C compiler for this machine.
    """
    compiler = c_compiler()
    if compiler is None:
        raise CompilerMissing(f"no C compiler found: {INSTALL_HINT}")
    sources = {name: data for name, data in hand_written_sources(model_name).items() if name not in GLUE[2]}
    sources.update({"model.h": (NATIVE / "src" / "model.h").read_bytes(),
                    "config.h": generated_sources(model_name, "")["config.h"], **(extra_sources or {})})
    units = ("model.c", *(name for name in sorted(sources) if name.endswith(".c") and name != "model.c"))
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    for name, data in sources.items():
        (out_dir / name).write_bytes(data)
    return compile_binary(out_dir, units, f"{model_name}_twins.so", compiler, ("-shared", "-fPIC"))
