"""sweep.csv: its columns, the formatting of values, reading it back and resuming from it."""

import csv
import logging
import os

from .spec import SweepError, metric_names

log = logging.getLogger(__name__)


def columns(spec):
    """Column names of sweep.csv."""
    return ("index", "case_id", "runtime", *(p.label for p in spec.parameters), "status", "error", *metric_names())


def format_value(value):
    """A value as sweep.csv writes it."""
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)  # shortest text that reads back to the same float
    if isinstance(value, str):
        return " | ".join(value.splitlines())  # one line per case
    return str(value)


def write_rows(path, names, rows):
    """Write sweep.csv atomically: a reader never sees half a file."""
    partial = path.with_name(path.name + ".partial")
    with open(partial, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(names)
        for row in rows:
            writer.writerow([format_value(row.get(n)) for n in names])
    os.replace(partial, path)


def read_rows(path):
    """The rows of a sweep.csv as dicts of strings, and its header."""
    with open(path, newline="") as f:
        reader = csv.reader(f)
        header = next(reader, None)
        if header is None:
            return [], None
        # a row cut short by an interruption has fewer fields; it is dropped and its case rerun
        rows = [dict(zip(header, fields)) for fields in reader if len(fields) == len(header)]
    return rows, tuple(header)


def resume_rows(path, names, by_id, retry_errors):
    """Rows of ``path`` to keep, keyed by case id; the file is rewritten with exactly those."""
    if not path.is_file():
        return {}
    rows, header = read_rows(path)
    if header is not None and header != names:
        raise SweepError(f"{path} has other columns than this sweep; use another --out or remove the file")
    stale = sorted({r["case_id"] for r in rows} - set(by_id))
    if stale:
        raise SweepError(f"{path} holds {len(stale)} case(s) that are not in this sweep (e.g. {stale[0]}: another "
                         "spec, scenario or FMU build); use another --out or remove the file")
    kept = {r["case_id"]: r for r in rows if not (retry_errors and r["status"] == "error")}
    for case_id, row in kept.items():
        row["index"] = str(by_id[case_id].index)
    write_rows(path, names, sorted(kept.values(), key=lambda r: int(r["index"])))
    return kept
