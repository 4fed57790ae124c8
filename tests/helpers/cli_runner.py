"""``wmr-cosim`` as a user runs it: a subprocess of this interpreter, output captured."""

import subprocess
import sys


def run_cli(*args, cwd, timeout=300, env=None):
    """Run ``wmr-cosim ARGS`` in ``cwd``; ``env`` None inherits this process's environment."""
    return subprocess.run([sys.executable, "-m", "wmr_ismc.cosim.cli", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=timeout, env=env)


def markdown_tables(text):
    """The tables of Markdown ``text`` as lists of rows of cells, split at the pipes that are not
    escaped (``\\|`` is a pipe inside a cell); asserts that every row has the header's cell count."""
    import re

    tables, current = [], []
    for line in text.splitlines() + [""]:
        if line.startswith("|"):
            current.append([cell.strip() for cell in re.split(r"(?<!\\)\|", line.strip())[1:-1]])
        elif current:
            tables.append(current)
            current = []
    for table in tables:
        assert all(len(row) == len(table[0]) for row in table), f"a row with another cell count: {table}"
        assert set("".join(table[1])) <= set("-: "), f"no separator row under the header: {table[:2]}"
    return tables
