"""Kinematic modes: closed forms on a line, the whole loop's slow modes on the paper circle."""

import numpy as np
import pytest

from wmr_ismc.controller import trajectories
from wmr_ismc.controller.kinematic import sigmas
from wmr_ismc.controller.parameters import kinematic_gains, resolve
from wmr_ismc.cosim.linear import full_closed_loop, kinematic_modes, loop_model


def test_paper_gains_leave_a_lightly_damped_mode_on_the_paper_circle():
    slowest = kinematic_modes.kinematic_modes(0.9, 5 / 3, 1.4, 0.6, 0.3)[0]
    assert slowest.real == pytest.approx(-0.01732, abs=1e-5)
    assert abs(slowest.imag) == pytest.approx(1.32259, abs=1e-5)
    assert kinematic_modes.damping(slowest) == pytest.approx(0.0131, abs=1e-4)


@pytest.mark.parametrize("k1, k2, k3", [(0.9, 5 / 3, 1.4), (4.0, 10 / 3, 0.7), (8.0, 1.3, 3.0)])
def test_on_a_line_the_modes_are_the_roots_of_the_two_hand_derived_polynomials(k1, k2, k3):
    s1, s2, s3 = sigmas(k1, k2, k3)
    v = 0.6
    along = np.roots([1.0, 1.0, s1])
    across = np.roots([1.0, 1.0, s2 / 2 + s3 * v * v, s3 * v * v])
    expected = np.sort_complex(np.concatenate([along, across]))
    assert np.sort_complex(kinematic_modes.kinematic_modes(k1, k2, k3, v, 0.0)) == pytest.approx(expected, abs=1e-9)
    # the trace bound: five decay rates that sum to 2
    assert -kinematic_modes.kinematic_modes(k1, k2, k3, v, 0.0).real.sum() == pytest.approx(2.0)


def test_the_whole_loops_slowest_modes_are_the_kinematic_modes():
    lm = loop_model("paper-circle")
    whole = np.linalg.eigvals(full_closed_loop(lm).A)
    whole = whole[np.argsort(-whole.real)][:5]
    kin = kinematic_modes.kinematic_modes(0.9, 5 / 3, 1.4, *lm.nu_op)
    assert np.sort_complex(whole) == pytest.approx(np.sort_complex(kin), abs=1e-5)


def test_modes_of_a_figure_eight_are_frozen_at_its_slowest_point():
    params = resolve({"trajectory.kind": "figure-eight", "trajectory.radius": 1.5, "trajectory.rate": 0.25})
    d = kinematic_modes.modes_of(params, 60.0)
    assert d["frozen"]
    slowest = max(d["modes"], key=lambda m: m["real"])["real"]
    # no frozen point has a slower mode than the one reported
    points = kinematic_modes.reference_points(trajectories.from_parameters(params), 0.0, 60.0)
    k1, k2, k3, beta1, beta2 = kinematic_gains(params)
    worst = kinematic_modes.slowest_mode(k1, k2, k3, points, (beta1, beta2))
    assert slowest == pytest.approx(worst.real)


def test_filter_rates_scale_the_trace_and_the_decay_bound():
    # the damped law's filters (14) of rates beta1, beta2: trace -(beta1 + beta2) whatever the gains
    rates = (2.0, 3.75)
    poles = kinematic_modes.kinematic_modes(3.0, 2 / 3, 0.1, 0.6, 0.3, rates)
    assert -poles.real.sum() == pytest.approx(sum(rates))
    assert kinematic_modes.decay_bound(rates) == pytest.approx(5.75 / 5)
    assert -poles[0].real <= kinematic_modes.decay_bound(rates) + 1e-12
