"""Parameter sweeps and Monte Carlo runs on Dask, one FMU co-simulation per case.

``spec`` reads and checks a sweep file; ``cases`` expands it into resolved scenarios;
``worker`` runs one case on a Dask worker; ``table`` writes, reads and resumes sweep.csv;
``execute`` runs the sweep on a cluster; ``report`` writes sweep.md from sweep.csv alone.
The sweep file format: the docstring of ``spec`` and docs/sweeps.md.

May import: dask.distributed, numpy, scipy, matplotlib, ``engine``, ``results``, ``config``,
``controller``, ``plant``.
"""

from .cases import cases, draw
from .execute import CASE_TIMEOUT_S, client_for, plan, run
from .spec import FMU_NAMES, STATUSES, SweepError, builtin_names, load_spec, parse_spec
from .table import read_rows
from .worker import run_case

__all__ = ["CASE_TIMEOUT_S", "FMU_NAMES", "STATUSES", "SweepError", "builtin_names", "cases", "client_for", "draw", "load_spec",
           "parse_spec", "plan", "read_rows", "run", "run_case"]
