"""Whether this tree writes the same results.csv as another git revision, byte for byte.

Run: python benchmarks/same_results.py REV [--rename OLD=NEW ...] [--scenario NAME ...] [--law LAW ...]
                                           [--way WAY ...] [--workers N] [--keep DIR]

The revision is taken from git into a temporary folder and imported from there (:mod:`other_version`,
``PYTHONPATH``); this tree is the installed package, uncommitted changes included. Each side builds its
own FMUs (both runtimes, both FMI versions) and compiles its own stepping kernel, then runs
``wmr-cosim run --no-plot`` for every built-in scenario the two have in common, every law
(``--controller``) and every way of running them:

- ``native-fmi2``, ``native-fmi3``: the native (C) FMUs through the fmpy engine, FMI 2.0 and 3.0;
- ``python-fmi2``: the pythonfmu FMUs (FMI 2.0 only);
- ``inprocess``: the libraries without FMUs.

A pair is the same when both runs write results.csv with the same bytes, or both fail with the same
message (the folders of each side replaced by a placeholder). ``--rename OLD=NEW`` names an output
renamed between the two: the revision's header is read with NEW for OLD, every row must still be the
same bytes. Prints one line per run and the count of identical pairs; exits 1 if any pair differs.
"""

import argparse
import itertools
import os
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from other_version import ROOT, from_git, importable

LAWS = ("damped", "paper", "baseline")
WAYS = {  # how a scenario is run: the run command's options
    "native-fmi2": ("--engine", "fmpy", "--runtime", "native", "--fmi", "2"),
    "native-fmi3": ("--engine", "fmpy", "--runtime", "native", "--fmi", "3"),
    "python-fmi2": ("--engine", "fmpy", "--runtime", "python", "--fmi", "2"),
    "inprocess": ("--engine", "inprocess"),
}


def scenario_names(tree):
    return {path.stem for path in (Path(tree) / "cosim" / "scenarios").glob("*.toml")}


class Side:
    """One version of the code: its PYTHONPATH (empty for this tree), FMU folder, kernel cache and outputs."""

    def __init__(self, name, folder, pythonpath=None):
        self.name, self.folder = name, Path(folder)
        self.env = {**os.environ, "WMR_ISMC_CACHE": str(self.folder / "kernel-cache")}
        if pythonpath is not None:
            self.env["PYTHONPATH"] = pythonpath
        self.fmus = self.folder / "fmus"
        self.folder.mkdir(parents=True, exist_ok=True)

    def cli(self, *args):
        """``wmr-cosim ARGS`` of this side, run in its folder (where no wmr_ismc can be imported from)."""
        return subprocess.run([sys.executable, "-m", "wmr_ismc.cosim.cli", *args], env=self.env, cwd=self.folder,
                              capture_output=True, text=True)

    def build(self, tree, fmus):
        """Build the FMUs if ``fmus``, after checking that this side imports the code of ``tree``."""
        where = subprocess.run([sys.executable, "-c", "import wmr_ismc.controller as c; print(c.__file__)"],
                               env=self.env, cwd=self.folder, capture_output=True, text=True).stdout.strip()
        if not Path(where).resolve().is_relative_to(Path(tree).resolve()):
            raise SystemExit(f"{self.name} imports {where!r}, not the code of {tree}")
        if not fmus:
            return
        result = self.cli("build", "--out", str(self.fmus))
        if result.returncode != 0:
            raise SystemExit(f"{self.name}: wmr-cosim build failed:\n{result.stderr}")

    def run(self, scenario, law, way):
        """(results.csv bytes or None, the error lines with this side's folder replaced)."""
        out = self.folder / "results" / f"{scenario}-{law}-{way}"
        result = self.cli("run", "--scenario", scenario, "--controller", law, *WAYS[way], "--no-plot",
                          "--out", str(out), "--fmu-dir", str(self.fmus))
        csv = out / "results.csv"
        errors = [line.replace(str(self.folder), "<side>") for line in result.stderr.splitlines()
                  if line.startswith(("ERROR", "Traceback"))]
        return (csv.read_bytes() if result.returncode == 0 and csv.is_file() else None), errors


def renamed_header(data, renames):
    """``data`` (results.csv bytes) with the columns of its header renamed by ``renames`` {old: new}."""
    header, newline, rows = data.partition(b"\n")
    columns = [renames.get(name, name) for name in header.decode().split(",")]
    return ",".join(columns).encode() + newline + rows


def difference(base, this):
    """'' if the runs are the same, else what differs first."""
    (base_csv, base_errors), (this_csv, this_errors) = base, this
    if base_csv is None or this_csv is None:
        if base_csv is None and this_csv is None and base_errors == this_errors:
            return ""
        return f"revision: {base_errors[-1:] or 'results.csv'}; this tree: {this_errors[-1:] or 'results.csv'}"
    if base_csv == this_csv:
        return ""
    for number, (a, b) in enumerate(itertools.zip_longest(base_csv.split(b"\n"), this_csv.split(b"\n")), 1):
        if a != b:
            return f"line {number}: revision {a[:120]!r}, this tree {b[:120]!r}"
    return "same lines, different bytes"


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("rev", help="the git revision to compare with, e.g. $(git merge-base HEAD main)")
    parser.add_argument("--rename", action="append", default=[], metavar="OLD=NEW",
                        help="an output column renamed since the revision (repeatable)")
    parser.add_argument("--scenario", action="append", help="a built-in scenario (default: all both have)")
    parser.add_argument("--law", action="append", choices=LAWS, help="a law (default: all)")
    parser.add_argument("--way", action="append", choices=WAYS, help="a way of running (default: all)")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="runs at once (default: cores)")
    parser.add_argument("--keep", type=Path, help="keep both sides' builds and results in this folder")
    args = parser.parse_args()
    renames = dict(item.split("=", 1) for item in args.rename)
    with tempfile.TemporaryDirectory(prefix="wmr-same-results-") as tmp:
        folder = args.keep or Path(tmp)
        tree, commit = from_git(args.rev, folder / "revision-source")
        base = Side(f"revision {commit}", folder / "revision", importable(tree, folder / "revision-path"))
        this = Side("this tree", folder / "this")
        names = sorted(args.scenario or scenario_names(tree) & scenario_names(ROOT))
        runs = list(itertools.product(names, args.law or LAWS, args.way or WAYS))
        with ThreadPoolExecutor(max(1, args.workers)) as pool:
            list(pool.map(Side.build, (base, this), (tree, ROOT), [any(way != "inprocess" for *_, way in runs)] * 2))
            pairs = list(pool.map(lambda run: (base.run(*run), this.run(*run)), runs))
        same = 0
        for (scenario, law, way), (before, after) in zip(runs, pairs):
            if before[0] is not None:
                before = renamed_header(before[0], renames), before[1]
            differs = difference(before, after)
            same += not differs
            state = "failed alike" if not differs and after[0] is None else ("identical" if not differs else differs)
            print(f"{scenario:15s} {law:9s} {way:12s} {state}")
        print(f"{same} of {len(runs)} identical ({commit} against this tree"
              + (f"; renamed: {', '.join(f'{a} -> {b}' for a, b in renames.items())}" if renames else "") + ")")
    return 0 if same == len(runs) else 1


if __name__ == "__main__":
    sys.exit(main())
