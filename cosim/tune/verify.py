"""Tune, verify before and after through an engine, and write the tuned scenario TOML."""

import contextlib
import logging
import math
import multiprocessing
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from ..config import scenario as scenarios
from ..engine.runners import FMU_DIR, engine_runner, resolve_runtime
from . import search
from .region import KINDS, Region
from .step import GAINS_PER_SECOND_SQUARED, RATES, for_step

log = logging.getLogger(__name__)
REGIONS = ("none", *KINDS)


@contextlib.contextmanager
def _mapper(workers):
    """``map``, or the ``map`` of a pool of ``workers`` processes, which share the deadline of the candidates'
    runs with this process (:func:`search.share_deadline`): a run stops as soon as it cannot beat the best ones,
    whichever process found them."""
    if workers <= 1:
        yield map
        return
    # the workers forked from a server that imported this command once (spawn, where there is no forkserver,
    # imports it in each)
    if "forkserver" in multiprocessing.get_all_start_methods():
        context = multiprocessing.get_context("forkserver")
        context.set_forkserver_preload(["__main__", __name__])
    else:
        context = multiprocessing.get_context("spawn")
    shared = context.Value("d", math.inf, lock=False)  # one double: written here, read by the workers
    search.share_deadline(shared)
    try:
        with ProcessPoolExecutor(workers, mp_context=context, initializer=search.share_deadline,
                                 initargs=(shared,)) as pool:
            yield pool.map
    finally:
        search.share_deadline(None)


def tune_and_verify(scenario="paper-circle", out=None, margin=0.05, late_error=0.005, engine="fmpy",
                    fmu_dir=FMU_DIR, progress=None, controller=None, region="lean", workers=1, step=None):
    """Choose the gains of the scenario's kinematic law, verify before and after with ``engine``, write the
    tuned scenario.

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
        Engine that ranks the candidates and verifies before and after (fmpy: through the FMUs, native
        where they can be built, whose runs equal the in-process loop's to 1e-12 and are faster).
    fmu_dir : path
        Where the FMUs are, or are built.
    progress : callable(done, total, stage), optional
        Called after each simulation: the candidates ranked, then the two verifications.
    controller : {'damped', 'paper'}, optional
        The law to tune (default the scenario's); the tuned file runs it.
    region : {'none', 'lean', 'grid'}
        The start poses whose convergence the choice must keep (tune/region.py): none, 36 around the
        reference, or the 200 of the start-poses sweep.
    workers : int
        Processes that rank the candidates and run the starts.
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
    if controller is not None:
        sc = sc.replace(controller={"law": controller})
    original = sc
    if step is not None:
        sc, _ = for_step(sc, step)
        original = sc.replace(controller={name: original.controller[name] for name in RATES + GAINS_PER_SECOND_SQUARED})
    problem = search.Problem(sc, margin)
    starts = None if region == "none" else Region.around(problem, region)
    runner = engine_runner(engine, fmu_dir, runtime=resolve_runtime() if engine != "inprocess" else "native")
    with _mapper(workers) as mapper:
        choice, evaluated = search.tune(sc, margin=margin, late_error_max=late_error, mapper=mapper, region=starts,
                                        runner=runner,
                                        progress=lambda done, total: report(done, total + 2, "ranking candidates"))
    log.info("%d candidates simulated; verifying before and after with the %s engine", len(evaluated), engine)
    total = len(evaluated) + 2
    before = search.evaluate(search.Problem(original, margin), problem.own(), runner)
    report(total - 1, total, f"verified the gains before ({engine})")
    after = search.evaluate(problem, (choice.k1, choice.k2, choice.k3, choice.rates), runner)
    report(total, total, f"verified the gains after ({engine})")
    out = Path(out) if out is not None else Path("results") / "tune" / f"{sc.name}.toml"
    out.parent.mkdir(parents=True, exist_ok=True)
    tuned = sc.replace(controller={"law": sc.controller["law"], **after.gains})
    tuned = scenarios.make(sc.name, tuned_description(sc.description, sc.name, after), tuned.stop_time, tuned.step,
                           tuned.record_interval, {k: tuned.controller[k] for k in tuned.given}, tuned.plant,
                           robot_table=tuned.robot)
    out.write_text(scenarios.dumps(tuned, base_dir=out.parent.resolve()))
    return before, after, out


def tuned_description(description, name, after):
    """The description of the tuned scenario: the original's (or its name), then which gains tune chose."""
    gains = ", ".join(f"{key} = {value:.4g}" for key, value in after.gains.items()) + " chosen by wmr-cosim tune"
    return f"{description.strip().rstrip('.')}; {gains}" if description.strip() else f"{name} with {gains}"
