"""What the subcommands share: the scenario option, the number options' types, the parser that says a usage
error in one line, the help formatter, the progress bar."""

import argparse
import math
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


class OneLineParser(argparse.ArgumentParser):
    """argparse's parser whose usage errors are one line (exit 2): what is wrong, and where the help is."""

    def error(self, message):
        self.exit(2, f"{self.prog}: {message} (`{self.prog} --help` lists the options)\n")


def number(what, low=0.0, low_included=False, high=math.inf, integer=False):
    """An argparse type for an option that takes a finite number in (low, high] (``low_included``: [low, high]).

    ``what`` says what it takes ("a number of seconds"): "must be a number of seconds > 0, got '0'". 0,
    negative numbers, nan and inf are refused where they are outside the range; argparse names the option.
    """
    bound = " and ".join(text for text in (f"{'>=' if low_included else '>'} {low:g}",
                                          f"<= {high:g}" if math.isfinite(high) else "") if text)

    def convert(text):
        try:
            value = int(text) if integer else float(text)
        except ValueError:
            value = None
        if value is None or not math.isfinite(value) or not (value >= low if low_included else value > low) \
                or value > high:
            raise argparse.ArgumentTypeError(f"must be {what} {bound}, got {text!r}")
        return value

    convert.__name__ = what  # argparse names the type by it in its own messages
    return convert


SECONDS = number("a number of seconds")  # a step, a stop time, an interval, a timeout
PROCESSES = number("a whole number of processes", low=1, low_included=True, integer=True)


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
