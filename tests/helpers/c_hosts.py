"""The plain C hosts of tests/helpers/ (native_host.c, native_host3.c): compiled, and given a scenario."""

import subprocess

from locations import HELPERS
from wmr_ismc.fmu_src import native_build


def compile_host(tmp_path):
    """The FMI 2.0 host native_host.c compiled with the machine's C compiler into ``tmp_path``."""
    host = tmp_path / "native_host"
    compiler = native_build.c_compiler()
    subprocess.run([compiler, "-std=c99", "-O2", f"-I{native_build.NATIVE / 'include'}", str(HELPERS / "native_host.c"),
                    "-o", str(host), "-ldl"], check=True, capture_output=True, text=True)
    return host


def host_arguments(scenario):
    """The scenario's parameters as the C hosts take them: ``controller|plant NAME=VALUE`` pairs."""
    args = []
    for role, values in (("controller", scenario.controller), ("plant", scenario.plant)):
        for name, value in values.items():
            text = (("true" if value else "false") if isinstance(value, bool) else value if isinstance(value, str)
                    else str(value) if isinstance(value, int) else repr(float(value)))
            args += [role, f"{name}={text}"]
    return args
