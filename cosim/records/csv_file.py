"""Result files: CSV with a ``time`` column first, written row by row or block by block as the run goes.

The format is the one ``fmpy.util.read_csv`` reads: a header of names, then one line of
numbers per row. Floats are written with 17 significant digits (``format(x, '.17g')``) so that
a file read back reproduces the run bit for bit. Formatting them costs Python about 1 us a
number, more than a co-simulation step of the native FMUs, so a block writer can be handed a
faster formatter that writes exactly the same text (the engine's compiled one).
"""

import functools
import os
from pathlib import Path

import numpy as np

FLUSH_EVERY = 200  # rows; a run that fails keeps what it wrote up to then


def format_rows(block):
    """Rows of floats (time first) as CSV lines, each number ``format(x, '.17g')``."""
    return "".join(",".join(format(v, ".17g") for v in row) + "\n" for row in block.tolist())


class CsvWriter:
    """Append rows of (time, values...) to a CSV file; use as a context manager.

    ``fast_format``, optional, is a function like :func:`format_rows` (returning the same text, or
    None where it is not available) that :meth:`write_rows` uses instead.
    """

    def __init__(self, path, names, fast_format=None):
        self.path = path
        self.names = tuple(names)
        self._fast_format = fast_format
        self._file = open(path, "w", newline="")
        self._file.write(",".join(("time",) + self.names) + "\n")
        self._rows = 0

    def write(self, time, values):
        self._file.write(",".join(format(float(v), ".17g") for v in (time, *values)) + "\n")
        self._rows += 1
        if self._rows % FLUSH_EVERY == 0:
            self._file.flush()

    def write_rows(self, block):
        """Append the rows of a 2-D float array (time first) and flush, so a failed run keeps them."""
        text = self._fast_format(block) if self._fast_format is not None else None
        self._file.write(format_rows(block) if text is None else text)
        self._rows += len(block)
        self._file.flush()

    def close(self):
        self._file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def read(path):
    """A results CSV as a structured array with ``time`` first (same as fmpy.util.read_csv).

    Parsed once while the file stays the same (path, inode, size, modification time): a run reads its
    results.csv back for its summary, ``compare`` then for its overlays. Each caller gets its own copy."""
    stat = os.stat(path)
    return _parsed(str(Path(path).resolve()), stat.st_ino, stat.st_size, stat.st_mtime_ns).copy()


@functools.lru_cache(maxsize=16)
def _parsed(path, inode, size, mtime_ns):
    with open(path) as f:
        names = f.readline().rstrip("\n").split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return np.rec.fromarrays(data.T, names=names) if data.size else np.zeros(0, dtype=[(n, float) for n in names])
