"""Result files: CSV with a ``time`` column first, written row by row or block by block as the run goes.

The format is the one ``fmpy.util.read_csv`` reads: a header of names, then one line of
numbers per row. Floats are written with 17 significant digits (``format(x, '.17g')``) so that
a file read back reproduces the run bit for bit. Formatting them costs Python about 1 us a
number, more than a co-simulation step of the native FMUs, so a block writer can be handed a
faster formatter that writes exactly the same text (the engine's compiled one).
"""

import collections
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
    None where it is not available) that :meth:`write_rows` uses instead. The rows written are kept: when the
    writer closes, :func:`read` of its file returns them without parsing the text, which would give the same
    numbers (17 significant digits), in a tenth of a second for a 40 s run recorded every 10 ms.
    """

    def __init__(self, path, names, fast_format=None):
        self.path = path
        self.names = tuple(names)
        self._fast_format = fast_format
        self._file = open(path, "w", newline="")
        self._file.write(",".join(("time",) + self.names) + "\n")
        self._rows = 0
        self._blocks, self._single = [], []  # the rows written, in blocks; rows written one by one since the last

    def write(self, time, values):
        row = [float(v) for v in (time, *values)]
        self._file.write(",".join(format(v, ".17g") for v in row) + "\n")
        self._single.append(row)
        self._rows += 1
        if self._rows % FLUSH_EVERY == 0:
            self._file.flush()

    def write_rows(self, block):
        """Append the rows of a 2-D float array (time first) and flush, so a failed run keeps them."""
        text = self._fast_format(block) if self._fast_format is not None else None
        self._file.write(format_rows(block) if text is None else text)
        self._keep_single()
        self._blocks.append(np.array(block, dtype=float))  # a copy: the master reuses its block
        self._rows += len(block)
        self._file.flush()

    def _keep_single(self):
        if self._single:
            self._blocks.append(np.array(self._single, dtype=object))  # rows of other lengths stay apart
            self._single = []

    def close(self):
        self._file.close()
        self._keep_single()
        blocks, self._blocks = self._blocks, []
        width = len(self.names) + 1
        if all(block.ndim == 2 and block.shape[1] == width for block in blocks):  # else the file is read as text
            rows = np.concatenate(blocks).astype(float) if blocks else np.zeros((0, width))
            _remember(self.path, _table(("time",) + self.names, rows))

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


CACHED = 16  # files whose arrays are kept: a comparison's runs, with room


def read(path):
    """A results CSV as a structured array with ``time`` first (same as fmpy.util.read_csv).

    Parsed once while the file stays the same (path, inode, size, modification time), and not at all when
    this process wrote it (:class:`CsvWriter`): a run reads its results.csv back for its summary, ``compare``
    then for its overlays. Each caller gets its own copy."""
    key = _file_key(path)
    if key not in _arrays:
        with open(path) as f:
            names = f.readline().rstrip("\n").split(",")
        _remember(path, _table(names, np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)), key)
    _arrays.move_to_end(key)
    return _arrays[key].copy()


_arrays = collections.OrderedDict()  # file key -> array, the least recently read first


def _file_key(path):
    stat = os.stat(path)
    return str(Path(path).resolve()), stat.st_ino, stat.st_size, stat.st_mtime_ns


def _remember(path, array, key=None):
    _arrays[key or _file_key(path)] = array
    while len(_arrays) > CACHED:
        _arrays.popitem(last=False)


def _table(names, rows):
    if not rows.size:
        return np.zeros(0, dtype=[(n, float) for n in names])
    return np.rec.fromarrays(rows.T, names=list(names))
