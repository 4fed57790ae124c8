"""Where the tests find the repository and their helper files, wherever a test module lives."""

from pathlib import Path

HELPERS = Path(__file__).resolve().parent
ROOT = HELPERS.parent.parent
