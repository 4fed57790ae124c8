"""results.csv read back in the process that wrote it: the rows its writer kept, bit for bit what the file's text
parses to (fmpy's reader, independent of cosim/records/csv_file.py), and the file's own text once it changes."""

import numpy as np
import pytest
from fmpy.util import read_csv

from wmr_ismc.cosim.records import csv_file

NAMES = ("a", "b")
# values whose text at 17 significant digits must still give back the same bits
SPECIAL = [[0.0, -0.0, 5e-324], [0.1, 1 / 3, 1.7976931348623157e308], [0.2, np.inf, -np.inf], [0.3, np.nan, -1e-300]]


def _same_bits(kept, parsed):
    assert kept.dtype.names == tuple(parsed.dtype.names)
    for name in kept.dtype.names:
        assert np.asarray(kept[name], dtype=float).tobytes() == np.asarray(parsed[name], dtype=float).tobytes(), name


def test_the_rows_a_writer_kept_are_bit_for_bit_what_its_file_parses_to(tmp_path):
    path = tmp_path / "results.csv"
    rng = np.random.default_rng(7)
    block = np.array(SPECIAL[:2])
    with csv_file.CsvWriter(path, NAMES) as writer:
        writer.write_rows(block)
        block[:] = 99.0  # the master fills the same block again: the writer must have kept a copy
        writer.write_rows(block)
        for row in SPECIAL[2:]:
            writer.write(row[0], row[1:])
        writer.write_rows(rng.standard_normal((50, 3)) * 10.0 ** rng.integers(-200, 200, (50, 3)))
    kept = csv_file.read(path)
    assert len(kept) == 2 + 2 + 2 + 50
    assert np.signbit(kept["a"][0]) and kept["b"][1] == 1.7976931348623157e308  # the first block as written
    assert list(kept["time"][2:4]) == [99.0, 99.0]
    _same_bits(kept, read_csv(str(path)))


def test_a_file_rewritten_after_its_writer_closed_is_read_from_its_new_text(tmp_path):
    path = tmp_path / "results.csv"
    with csv_file.CsvWriter(path, NAMES) as writer:
        writer.write_rows(np.array(SPECIAL[:2]))
    path.write_text("time,a,b\n0,1.5,2.5\n1,3.5,4.5\n4,5,6\n")
    _same_bits(csv_file.read(path), read_csv(str(path)))
    assert list(csv_file.read(path)["b"]) == [2.5, 4.5, 6.0]


def test_a_run_that_fails_leaves_the_rows_it_wrote_and_reads_them_back(tmp_path):
    path = tmp_path / "results.csv"
    with pytest.raises(RuntimeError, match="the step failed"), csv_file.CsvWriter(path, NAMES) as writer:
        writer.write_rows(np.array(SPECIAL[:2]))
        writer.write(0.2, (1.0, 2.0))
        raise RuntimeError("the step failed")
    kept = csv_file.read(path)
    assert list(kept["time"]) == [0.0, 0.1, 0.2]
    _same_bits(kept, read_csv(str(path)))


def test_rows_of_another_width_than_the_header_are_read_from_the_file_as_before(tmp_path):
    path = tmp_path / "results.csv"
    with csv_file.CsvWriter(path, NAMES) as writer:
        writer.write(0.0, (1.0, 2.0))
        writer.write(1.0, (3.0, 4.0, 5.0))  # a broken row: the text is what there is to read
    with pytest.raises(ValueError):
        csv_file.read(path)
