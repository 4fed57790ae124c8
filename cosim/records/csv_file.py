"""Result files: CSV with a ``time`` column first, written row by row as the run goes.

The format is the one ``fmpy.util.read_csv`` reads: a header of names, then one line of
numbers per row. Floats are written with 17 significant digits so that a file read back
reproduces the run bit for bit.
"""

import numpy as np

FLUSH_EVERY = 200  # rows; a run that fails keeps what it wrote up to then


class CsvWriter:
    """Append rows of (time, values...) to a CSV file; use as a context manager."""

    def __init__(self, path, names):
        self.path = path
        self.names = tuple(names)
        self._file = open(path, "w", newline="")
        self._file.write(",".join(("time",) + self.names) + "\n")
        self._rows = 0

    def write(self, time, values):
        self._file.write(",".join(format(float(v), ".17g") for v in (time, *values)) + "\n")
        self._rows += 1
        if self._rows % FLUSH_EVERY == 0:
            self._file.flush()

    def close(self):
        self._file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def read(path):
    """A results CSV as a structured array with ``time`` first (same as fmpy.util.read_csv)."""
    with open(path) as f:
        names = f.readline().rstrip("\n").split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return np.rec.fromarrays(data.T, names=names) if data.size else np.zeros(0, dtype=[(n, float) for n in names])
