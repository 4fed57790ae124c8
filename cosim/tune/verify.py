"""Tune, verify before and after through an engine, and write the tuned scenario TOML."""

import logging
from pathlib import Path

from ..config import scenario as scenarios
from ..engine.runners import FMU_DIR, engine_runner
from . import search
from .step import GAINS_PER_SECOND_SQUARED, RATES, for_step

log = logging.getLogger(__name__)


def tune_and_verify(scenario="paper-circle", out=None, margin=0.05, late_error=0.005, engine="fmpy",
                    fmu_dir=FMU_DIR, progress=None, step=None):
    """Choose (k1, k2, k3) for ``scenario``, verify before and after with ``engine``, write the tuned scenario.

    Parameters
    ----------
    scenario : str or Scenario
        Built-in name or path of a TOML file.
    out : path, optional
        The tuned scenario TOML (default ``results/tune/<scenario>.toml``).
    margin : float
        Every row of (25) must hold by this fraction of its bound.
    late_error : float
        Largest acceptable late position error (m).
    engine : {'fmpy', 'libcosim', 'inprocess'}
        Engine of the before/after verification (the candidates are ranked in process).
    fmu_dir : path
        Where the FMUs are, or are built.
    progress : callable(done, total, stage), optional
        Called after each simulation: the candidates ranked in process, then the two verifications.
    step : float, optional
        The host's communication step H (s): the velocity loop is slowed until H is within its
        sample-period bound (:func:`cosim.tune.step.for_step`) and every run is at H; "before" is
        the scenario's own gains at H.

    Returns
    -------
    (Candidate, Candidate, Path)
        Before and after, as verified, and the file written.
    """
    report = progress or (lambda done, total, stage: None)
    sc = scenario if isinstance(scenario, scenarios.Scenario) else scenarios.load(scenario)
    original = sc
    if step is not None:
        sc, _ = for_step(sc, step)
        original = sc.replace(controller={name: original.controller[name] for name in RATES + GAINS_PER_SECOND_SQUARED})
    choice, evaluated = search.tune(sc, margin=margin, late_error_max=late_error,
                                    progress=lambda done, total: report(done, total + 2, "ranking candidates"))
    log.info("%d candidates simulated; verifying before and after with the %s engine", len(evaluated), engine)
    runner = engine_runner(engine, fmu_dir)
    problem = search.Problem(sc, margin)
    p = sc.controller
    total = len(evaluated) + 2
    before = search.evaluate(search.Problem(original, margin), (p["gain.k1"], p["gain.k2"], p["gain.k3"]), runner)
    report(total - 1, total, f"verified the gains before ({engine})")
    after = search.evaluate(problem, (choice.k1, choice.k2, choice.k3), runner)
    report(total, total, f"verified the gains after ({engine})")
    out = Path(out) if out is not None else Path("results") / "tune" / f"{sc.name}.toml"
    out.parent.mkdir(parents=True, exist_ok=True)
    tuned = sc.replace(controller=after.gains)
    tuned = scenarios.make(sc.name, tuned_description(sc.description, sc.name, after), tuned.stop_time, tuned.step,
                           tuned.record_interval, tuned.controller, tuned.plant)
    out.write_text(scenarios.dumps(tuned, base_dir=out.parent.resolve()))
    return before, after, out


def tuned_description(description, name, after):
    """The description of the tuned scenario: the original's (or its name), then which gains tune chose."""
    gains = f"k1 = {after.k1:.4g}, k2 = {after.k2:.4g}, k3 = {after.k3:.4g} chosen by wmr-cosim tune"
    return f"{description.strip().rstrip('.')}; {gains}" if description.strip() else f"{name} with {gains}"
