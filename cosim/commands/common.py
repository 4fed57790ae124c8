"""What the subcommands share: the scenario option, the help formatter, the progress bar."""

import argparse
import sys
import textwrap

from .. import sweep
from ..config import scenario as scenarios


class PlainFormatter(argparse.HelpFormatter):
    """argparse's formatter that does not break words at hyphens (``paper-circle`` stays one word) and
    keeps the lines of a description: each is wrapped on its own, an indented one as a list item."""

    def _split_lines(self, text, width):
        return textwrap.wrap(" ".join(text.split()), width, break_on_hyphens=False)

    def _fill_text(self, text, width, indent):
        lines = []
        for line in text.strip("\n").splitlines():
            item = line[:len(line) - len(line.lstrip())]  # an indented line is a list item: hang its lines
            lines += textwrap.wrap(" ".join(line.split()), width, initial_indent=indent + item,
                                   subsequent_indent=indent + item + "  " * bool(item), break_on_hyphens=False) or [""]
        return "\n".join(lines)


def scenario_help():
    return f"built-in scenario ({', '.join(scenarios.builtin_names())}) or a scenario TOML file (default paper-circle)"


def add_scenario(parser, many=False):
    """The --scenario option; its help lists the built-in scenarios."""
    if many:
        parser.add_argument("--scenario", nargs="+", default=["paper-circle"], metavar="NAME_OR_FILE",
                            help=scenario_help() + "; several: each into its own folder")
    else:
        parser.add_argument("--scenario", default="paper-circle", metavar="NAME_OR_FILE", help=scenario_help())


def builtins_text():
    """The built-in scenarios and sweeps, for the overview help."""
    return (f"Built-in scenarios: {', '.join(scenarios.builtin_names())}.\n"
            f"Built-in sweeps: {', '.join(sweep.builtin_names())}.")


def progress_bar(total=None, desc=None, unit="it", **kwargs):
    """A tqdm bar on stderr when it is a terminal, else None (logs and pipes get no bar)."""
    if not sys.stderr.isatty():
        return None
    from tqdm import tqdm
    return tqdm(total=total, desc=desc, unit=unit, leave=False, **kwargs)
