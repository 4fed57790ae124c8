"""``wmr-cosim`` as a user runs it: a subprocess of this interpreter, output captured."""

import subprocess
import sys


def run_cli(*args, cwd, timeout=300, env=None):
    """Run ``wmr-cosim ARGS`` in ``cwd``; ``env`` None inherits this process's environment."""
    return subprocess.run([sys.executable, "-m", "wmr_ismc.cosim.cli", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=timeout, env=env)
