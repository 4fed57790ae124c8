"""How the analysis writes its numbers (4 significant digits) and names its two wirings of the loop: shared
by the report and the figures, which are drawn in processes that never import python-control."""

import math

LOOPS = ("as_wired", "actuator")  # aux_path True / False in cosim.linear.channel


def fmt(x):
    """The one number format of the report (4 significant digits)."""
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, int):
        return str(x)
    if x is None or not math.isfinite(x):
        return "inf" if x == math.inf else ("-inf" if x == -math.inf else "n/a")
    return f"{x:.4g}"


def fmt_pole(p):
    re, im = p
    return fmt(re) if im == 0.0 else f"{fmt(re)} {'+' if im > 0 else '-'} {fmt(abs(im))} j"
