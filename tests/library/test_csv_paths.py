"""CSV references do not depend on how the path was sampled (the full matrix: benchmarks/bench_csv_paths.py)."""

import math

import numpy as np
import pytest

from wmr_ismc.controller import check, trajectories
from wmr_ismc.controller.trajectories import unicycle_reference
from wmr_ismc.cosim.config import scenario
from wmr_ismc.cosim.engine import inprocess
from wmr_ismc.cosim.records import metrics

STOP = 60.0
END_MARGIN = 5.0  # s, about two knot spacings of the default fit


def exact_derivatives(t):
    """x = 0.4 t + 0.5 sin 0.3t, y = sin 0.15t + 0.3 sin(0.4t + 1) and its derivatives up to the third."""
    return (0.4 * t + 0.5 * math.sin(0.3 * t), math.sin(0.15 * t) + 0.3 * math.sin(0.4 * t + 1.0),
            0.4 + 0.15 * math.cos(0.3 * t), 0.15 * math.cos(0.15 * t) + 0.12 * math.cos(0.4 * t + 1.0),
            -0.045 * math.sin(0.3 * t), -0.0225 * math.sin(0.15 * t) - 0.048 * math.sin(0.4 * t + 1.0),
            -0.0135 * math.cos(0.3 * t), -0.003375 * math.cos(0.15 * t) - 0.0192 * math.cos(0.4 * t + 1.0))


def write_path(path, rate, decimals=None, noise=0.0, seed=0):
    ts = np.arange(round(STOP * rate) + 1) / rate
    xy = np.array([exact_derivatives(t)[:2] for t in ts]) + np.random.default_rng(seed).normal(0.0, noise, (ts.size, 2))
    fmt = "%.17g" if decimals is None else f"%.{decimals}f"
    np.savetxt(path, np.column_stack([ts, xy]), delimiter=",", fmt=["%.17g", fmt, fmt], header="t,x,y", comments="")
    return path


@pytest.mark.parametrize("rate, decimals, noise", [(10, 6, 0.0), (100, None, 1e-3), (1000, 3, 0.0)])
def test_fitted_reference_agrees_with_the_exact_path_whatever_the_sampling(tmp_path, rate, decimals, noise):
    fitted = trajectories.read_csv(write_path(tmp_path / "p.csv", rate, decimals, noise), time_scale=2.0)
    tt = np.linspace(END_MARGIN, STOP - END_MARGIN, 1001)
    fit = np.array([fitted.sample(t) for t in tt])
    exact = np.array([unicycle_reference(*exact_derivatives(t)) for t in tt])
    assert np.max(np.abs(fit[:, 3] / exact[:, 3] - 1.0)) <= 0.01  # v_d to 1 %
    assert np.max(np.abs(fit[:, 4] - exact[:, 4])) <= 0.01 * np.max(np.abs(exact[:, 4]))  # w_d
    assert np.max(np.abs(fit[:, 6] - exact[:, 6])) <= 0.10 * np.max(np.abs(exact[:, 6]))  # w_d' to 10 % of its peak


def test_dense_rounded_samples_pass_the_check_and_track(tmp_path):
    # 100 Hz rounded to 1 mm: the natural cubic spline turned this into v_d that failed (25.2)
    path = write_path(tmp_path / "p.csv", 100, decimals=3)
    x0, y0, dx, dy = exact_derivatives(0.0)[:4]
    sc = scenario.make("csv", "", 40.0, 0.001, 0.01,
                       {"trajectory.kind": "csv", "trajectory.file": str(path), "law": "paper",  # gains tuned for it
                        "paper.k1": 4.0, "paper.k2": 10.0 / 3.0, "paper.k3": 1.4},
                       {"initial.x": x0 - 0.3, "initial.y": y0 + 0.2, "initial.theta": math.atan2(dy, dx) - 0.3})
    rows = check.enforce(sc.controller, sc.stop_time)
    bounds = check.trajectory_bounds(trajectories.from_parameters(sc.controller), 0.0, sc.stop_time)
    exact = check.trajectory_bounds(_Exact(), 0.0, sc.stop_time)
    # the check sees the path's own derivative bounds (the ends of a fit see one side only)
    assert bounds.v_d_max == pytest.approx(exact.v_d_max, rel=1e-3)
    assert bounds.v_d_min == pytest.approx(exact.v_d_min, rel=1e-3)
    assert bounds.a_wd_max == pytest.approx(exact.a_wd_max, rel=0.1)
    assert all(check.margin(c) >= 0 for c in rows if c.enforced)
    recorded = []
    inprocess.run(sc, on_row=lambda t, values: recorded.append((t, *values)))
    data = np.array(recorded, dtype=[("time", float)] + [(name, float) for name in inprocess.RECORDED])
    summary = metrics.summarize(data, sc.plant["limit.tau_max"])
    assert summary["settle_time_1cm_s"] < 30.0  # the late error is over t >= 30 s
    assert summary["pos_err_late_max_m"] <= 0.005


class _Exact:
    def sample(self, t, heading=None):
        return unicycle_reference(*exact_derivatives(t))


def test_the_controller_fmu_fits_the_shipped_path_as_the_library_does(fmu_paths):
    from wmr_ismc.cosim.engine import master

    sc = scenario.load("own-path").replace(stop_time=2.0)
    through_fmus, in_process = [], []
    master.run(sc, fmus={"controller": fmu_paths["controller"], "plant": fmu_paths["plant"]},
               on_row=lambda t, values: through_fmus.append((t, *values)))
    inprocess.run(sc, on_row=lambda t, values: in_process.append((t, *values)))
    columns = [1 + inprocess.RECORDED.index(f"reference.{k}") for k in ("x", "y", "v", "w")]
    fmu, lib = np.array(through_fmus), np.array(in_process)
    assert fmu[:, columns] == pytest.approx(lib[:, columns], abs=1e-12)
    fitted = trajectories.from_parameters(sc.controller)  # the path (the reference is the planned join until it ends)
    path = [1 + inprocess.RECORDED.index(f"path.{k}") for k in ("x", "y")]
    assert fmu[-1, path] == pytest.approx(fitted.sample(2.0)[:2], abs=1e-12)
