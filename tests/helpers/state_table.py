"""Every (state, call) pair of the FMI 2.0 or 3.0 co-simulation table, tried on one FMU.

For each state a synchronous FMU can be in (:data:`fmi2_states.REACHABLE`, or
:data:`fmi3_states.REACHABLE` for an FMI 3.0 FMU) and each call of the standard's table, a
fresh instance is brought into the state, the call is made with valid arguments, and its status
and the errors it logged are recorded::

    python tests/helpers/state_table.py build/fmus/WMRPlant.fmu --json table.json --markdown

Run as a separate process (:func:`run_in_subprocess`, as the tests do): a crash is an exit code.
"""

import argparse
import ctypes
import json
import subprocess
import sys
import tempfile
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi2 import fmi2Boolean, fmi2Real, fmi2String, fmi2ValueReference

sys.path.insert(0, str(Path(__file__).resolve().parent))
from fmi2_states import (ALLOWED_IN, INITIALIZATION, INSTANTIATED, POLICIES, REACHABLE,  # noqa: E402
                         STATUS_NAMES, STEP_COMPLETE, STEP_FAILED, TERMINATED)
from fuzz_driver import INQUIRIES, Host, inquiry_args  # noqa: E402

TABLE_CALLS = tuple(call for call in ALLOWED_IN)


def run_in_subprocess(fmu, folder):
    """The table of ``fmu`` from this script run in its own process (in ``folder``): a crash fails the assertion."""
    out = Path(folder) / f"{Path(fmu).stem}.json"
    run = subprocess.run([sys.executable, __file__, str(fmu), "--json", str(out), "--markdown"],
                         cwd=folder, capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, f"the host crashed (rc {run.returncode}): {run.stderr[-2000:]}"
    print(run.stdout)  # every (state, call) pair with its status and log line (pytest -s)
    return json.loads(out.read_text())


def _into(host, state):
    """A new instance in ``state`` and the FMU's time there (None before initialisation)."""
    c = host.instantiate("table")
    if state == "error":  # a bad value: what would have been fmi2Error
        vr = next(v.valueReference for v in host.md.modelVariables if v.causality == "input")
        host.call(c, "fmi2SetReal", (fmi2ValueReference * 1)(vr), ctypes.c_size_t(1), (fmi2Real * 1)(float("nan")))
        return c, None
    if state == INSTANTIATED:
        return c, None
    host.call(c, "fmi2SetupExperiment", fmi2Boolean(0), fmi2Real(0.0), fmi2Real(0.0), fmi2Boolean(0), fmi2Real(0.0))
    host.call(c, "fmi2EnterInitializationMode")
    if state == INITIALIZATION:
        return c, None
    host.call(c, "fmi2ExitInitializationMode")
    host.call(c, "fmi2DoStep", fmi2Real(0.0), fmi2Real(1e-3), fmi2Boolean(1))
    if state == STEP_COMPLETE:
        return c, 1e-3
    if state == STEP_FAILED:
        host.call(c, "fmi2DoStep", fmi2Real(1.0), fmi2Real(1e-3), fmi2Boolean(1))  # wrong communication point
        return c, 1e-3
    if state == TERMINATED:
        host.call(c, "fmi2Terminate")
        return c, 1e-3
    raise ValueError(state)


def _arguments(host, c, call, time):
    """Valid arguments of ``call`` for instance ``c`` (no value references for types the FMU lacks)."""
    real_in = next(v.valueReference for v in host.md.modelVariables if v.causality == "input")
    real_out = host.outputs[0].valueReference
    if call == "fmi2SetupExperiment":
        return fmi2Boolean(0), fmi2Real(0.0), fmi2Real(0.0), fmi2Boolean(0), fmi2Real(0.0)
    if call == "fmi2DoStep":
        return fmi2Real(time or 0.0), fmi2Real(1e-3), fmi2Boolean(1)
    if call in ("fmi2GetReal", "fmi2SetReal"):
        vr = real_out if call == "fmi2GetReal" else real_in
        return (fmi2ValueReference * 1)(vr), ctypes.c_size_t(1), (fmi2Real * 1)(0.5)
    if call.startswith(("fmi2Get", "fmi2Set")) and call[7:] in ("Integer", "Boolean", "String"):
        ctype = fmi2String if call.endswith("String") else ctypes.c_int
        return (fmi2ValueReference * 1)(), ctypes.c_size_t(0), (ctype * 1)()
    if call in INQUIRIES:
        return inquiry_args(call)
    state = ctypes.c_void_p()
    if call == "fmi2GetFMUstate":
        return (ctypes.byref(state),)
    host.call(c, "fmi2GetFMUstate", ctypes.byref(state))
    if call in ("fmi2SetFMUstate",):
        return (state,)
    if call == "fmi2FreeFMUstate":
        return (ctypes.byref(state),)
    if call == "fmi2SerializedFMUstateSize":
        return state, ctypes.byref(ctypes.c_size_t())
    data = host.serialize(c, state)
    if call == "fmi2SerializeFMUstate":
        return state, (ctypes.c_char * len(data))(), ctypes.c_size_t(len(data))
    if call == "fmi2DeSerializeFMUstate":
        return (ctypes.c_char * len(data)).from_buffer_copy(data), ctypes.c_size_t(len(data)), ctypes.byref(state)
    return ()  # the life-cycle calls


def state_table(fmu_path):
    """Rows (state, call, allowed, status, errors logged by the call) for every pair."""
    if read_model_description(str(fmu_path)).fmiVersion.startswith("3"):
        from fmi3_table import state_table as fmi3_table
        return fmi3_table(fmu_path)
    rows = []
    with tempfile.TemporaryDirectory(prefix="wmr-table-") as tmp:
        host = Host(fmu_path, extract(str(fmu_path), unzipdir=tmp))
        for state in REACHABLE:
            for call in TABLE_CALLS:
                c, time = _into(host, state)
                args = _arguments(host, c, call, time)
                mark = len(host.messages)
                status = host.call(c, call, *args)
                rows.append({"state": state, "call": call, "allowed": state in ALLOWED_IN[call],
                             "status": STATUS_NAMES[status], "errors": host.errors_since(mark)})
                host.fn["fmi2FreeInstance"](c)
        policy = host.policy.name
        host.slave.freeLibrary()
    return {"fmu": host.md.modelName, "runtime": policy, "rows": rows}


def markdown(table):
    """The table as markdown: a row per call, a column per state; ✗ where FMI forbids the call,
    'refused' where it logged an error; * marks calls the runtime answers without the FMU's code."""
    cells = {(r["state"], r["call"]): r for r in table["rows"]}
    by_runtime = POLICIES[table["runtime"]].answered_by_runtime if table.get("fmi", 2) == 2 else {}
    states = list(dict.fromkeys(r["state"] for r in table["rows"]))
    lines = ["| call | " + " | ".join(states) + " |", "|---|" + "---|" * len(states)]
    for call in dict.fromkeys(r["call"] for r in table["rows"]):
        out = []
        for state in states:
            r = cells[state, call]
            mark = "" if r["allowed"] else "✗ "
            out.append(f"{mark}{r['status']}{', refused' if r['errors'] else ''}")
        lines.append(f"| `{call}`{' *' if call in by_runtime else ''} | " + " | ".join(out) + " |")
    return "\n".join(lines)


def main(argv=None):
    parser = argparse.ArgumentParser(description="Try every (state, call) pair of the FMI 2.0 or 3.0 CS table on an FMU.")
    parser.add_argument("fmu")
    parser.add_argument("--json", help="write the rows here")
    parser.add_argument("--markdown", action="store_true", help="print the table as markdown")
    args = parser.parse_args(argv)
    table = state_table(args.fmu)
    if args.json:
        Path(args.json).write_text(json.dumps(table, indent=1))
    if args.markdown:
        print(markdown(table))
    for r in table["rows"]:
        print(f"{r['state']:>18} {r['call']:<30} {r['status']:<8} {r['errors'][0] if r['errors'] else ''}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
