"""The numbers the analysis' figures draw, computed from the loop models, and the figures drawn from them.

:func:`curves` evaluates what the figures need of the models (the loop gains' frequency responses, their
zeros) in the analysing process; the figures of :mod:`.figures` are then drawn from arrays alone by a
painter (:mod:`cosim.records.painter`), whose processes import neither python-control nor the models.
"""

from pathlib import Path

import numpy as np

from ..records.painter import Painter
from .channel import channel_loop_gain
from .loop import CHANNELS
from .merit import freqresp, frequency_grid
from .whole_loop import full_loop_gain

FIGURES = f"{__package__}.figures"
# report name -> function of .figures; the files are <name>.png
NAMES = ("bode", "sensitivity", "nyquist", "pzmap", "steps", "step_size", "gain_sweeps")
NYQUIST_OMEGA = np.logspace(0, 4, 3000)  # rad/s: from 1 rad/s up, near -1


def curves(d, lm):
    """What the figures of the analysis ``d`` need of the loop model ``lm``: channel v's loop gain L(j omega)
    as wired and at the actuator (``wirings``, and on the Nyquist grid), each channel's loop gain as
    measured (``channels``: the whole loop where the reference allows it) and the zeros of L v."""
    omega = frequency_grid(0)
    wired = [channel_loop_gain(lm, 0, aux_path=aux_path) for aux_path in (True, False)]  # figures.WIRINGS' order
    whole = "whole_loop" in d
    channels = {ch: freqresp(full_loop_gain(lm, j, aux_path=True) if whole else channel_loop_gain(lm, j), omega)
                for j, ch in enumerate(CHANNELS) if ch in d["nonlinear"]["frequency"]}
    return {"omega": omega, "wirings": [freqresp(L, omega) for L in wired], "channels": channels,
            "nyquist": [freqresp(L, NYQUIST_OMEGA) for L in wired], "zeros": np.asarray(wired[0].zeros(), complex)}


def draw_figures(d, lm, out, painter=None):
    """Ask ``painter`` (default: this process, at once) for every figure of the analysis ``d`` of the loop model
    ``lm``, into ``out``; returns name -> file name (drawn when the painter finishes)."""
    painter = painter or Painter(workers=1)
    numbers = curves(d, lm)
    for name in NAMES:
        painter.draw(f"{FIGURES}:{name}", d, numbers, Path(out) / f"{name}.png")
    painter.send()
    return {name: f"{name}.png" for name in NAMES}
