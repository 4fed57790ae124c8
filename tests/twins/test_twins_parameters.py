"""What controller/parameters.py computes from the table (parameters.c) against its Python, bit for bit: the velocity
loop of each ISMC law, placed at damped.velocity_rate or read from gain.* and observer.gain_*.
"""

import ctypes

from hypothesis import given, settings
from hypothesis import strategies as st

from twin_library import VelocityGains, compares, same
from wmr_ismc.controller import parameters

positive = st.floats(1e-3, 1e3) | st.sampled_from((0.5, 7.0, 20.0))


@compares("velocity_gains")
@settings(max_examples=150, deadline=None)
@given(st.sampled_from(("damped", "paper")), st.floats(0.0, 100.0) | st.sampled_from((0.0, 8.0, 100.0)),
       st.floats(0.0, 1e3) | st.sampled_from((0.0, 0.5)), positive, positive, positive, positive, positive, positive)
def test_the_velocity_gains(twins, law, rate, lambda1, k_tanh, c_v, c_w, lambda2, gain_v, gain_w):
    values = {"law": law, "damped.velocity_rate": rate, "gain.lambda1": lambda1, "gain.k_tanh": k_tanh,
              "gain.c_v": c_v, "gain.c_w": c_w, "gain.lambda2": lambda2, "observer.gain_v": gain_v,
              "observer.gain_w": gain_w}
    p = twins.parameters(values)
    gains = twins.call("velocity_gains", VelocityGains, [ctypes.POINTER(twins.Parameters)], ctypes.byref(p))
    python = parameters.velocity_gains(parameters.resolve(values))
    assert same(tuple(getattr(gains, name) for name, _ in VelocityGains._fields_), python)


def test_the_damped_velocity_loop_is_placed_at_its_rate():
    """By hand, p = 8 1/s, lambda1 = 0.5: c = lambda2 = 8, k = 8 / 0.5 = 16, observer gain 64 (the channel's
    polynomial (s + 8)^3); without the tanh term lambda2 takes the whole slope 2 p = 16; the paper's law: gain.*."""
    placed = parameters.velocity_gains(parameters.resolve({"damped.velocity_rate": 8.0, "gain.lambda1": 0.5}))
    assert placed == (8.0, 8.0, 0.5, 8.0, 16.0, 64.0, 64.0)
    linear = parameters.velocity_gains(parameters.resolve({"damped.velocity_rate": 8.0, "gain.lambda1": 0.0}))
    assert linear[:4] == (8.0, 8.0, 0.0, 16.0) and linear[5:] == (64.0, 64.0)
    paper = parameters.resolve({"law": "paper", "damped.velocity_rate": 8.0})
    assert parameters.velocity_gains(paper) == tuple(paper[name] for name in (
        "gain.c_v", "gain.c_w", "gain.lambda1", "gain.lambda2", "gain.k_tanh", "observer.gain_v", "observer.gain_w"))
