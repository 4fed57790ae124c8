"""Each law's C unit against its Python unit, sample for sample: the model entry (WMRController/model.c, without the
FMI glue) and make_controller driven through the same hypothesis-generated parameter sets and sequences of inputs.

The inputs are drawn, not a closed loop: poses and speeds jump from sample to sample, so that the heading error
passes +-pi and its hysteresis jumps, the command saturates and leaves the limit, the step exceeds the step bound,
references from the inputs break (25) or are refused, and loops are refused as diverged. After every sample every
output is compared bit for bit, and so are what each reports: a warning's text, a divergence's reason, a refusal.
"""

from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from twin_library import ANGLE_EDGES, SPEED_EDGES, TORQUE_EDGES
from twin_library import MODEL_DISCARD, MODEL_ERROR, MODEL_OK, MODEL_WARNING, WHY_SIZE, compares, same
from wmr_ismc.controller import INPUTS, make_controller
from wmr_ismc.controller.step_bound import Diverged

LAW_UNITS = ("model_build", "model_free", "model_reset", "model_start", "model_step", "model_outputs",
             "sampled_build", "sampled_sample", "sampled_speeds", "sampled_start", "sampled_tracked", "sampled_due",
             "sampled_check_reference",
             "paper_gains_build", "paper_build", "paper_check_reference", "paper_advance", "paper_kinematic",
             "paper_law", "paper_advance_parts", "paper_limit_estimate", "paper_heading", "paper_angular_command",
             "paper_limit_acceleration", "paper_allocate",
             "damped_build", "damped_speeds", "damped_start", "damped_tracked", "damped_due", "damped_heading",
             "damped_angular_command",
             "damped_advance_parts", "damped_limit_acceleration", "damped_allocate", "damped_limit_estimate",
             "baseline_build", "baseline_advance", "baseline_law",
             "largest_sample_period", "divergence_scale", "divergence_limits")

positions = st.floats(-4.0, 4.0) | st.sampled_from((0.0, -0.0, 2.0, 1.5, -0.5))
angles = st.floats(-7.0, 7.0) | st.sampled_from(ANGLE_EDGES)
speeds = st.floats(-1.2, 1.2) | st.sampled_from(SPEED_EDGES + (2.5, -2.5))  # 2.5 m/s: beyond the divergence limit
turns = st.floats(-3.0, 3.0) | st.sampled_from((0.0, -0.0, 0.3, -0.3))
torques = st.floats(-1.0, 1.0) | st.sampled_from(TORQUE_EDGES)
measured = st.tuples(positions, positions, angles, speeds, turns, torques, torques)
references = st.tuples(positions, positions, angles, st.floats(0.0, 1.0) | st.sampled_from((0.0, 0.6, 0.005, -1.0)),
                       turns, st.floats(-3.0, 3.0), st.floats(-40.0, 40.0))
STEPS = (0.001, 0.01, 0.02, 0.05)


@st.composite
def runs(draw):
    """(parameters, step, [inputs of each sample], message buffer size) of one run."""
    law = draw(st.sampled_from(("damped", "paper", "baseline")))
    kind = draw(st.sampled_from(("circle", "figure-eight", "line", "input")))
    params = {"law": law, "trajectory.kind": kind,
              "start.join_max": draw(st.sampled_from((0.0,) * 7 + (20.0,))),
              "start.lead_max": draw(st.sampled_from((0.0, 4.0))),
              "switch.observer": draw(st.booleans()), "switch.aux": draw(st.booleans()),
              "switch.anti_windup": draw(st.booleans()),
              "aux.applied_torque": draw(st.sampled_from(("model", "input"))),
              "heading.hysteresis": draw(st.sampled_from((0.5, 0.0, 3.0))),
              "limit.speed_band": draw(st.sampled_from((0.25, 1.0))),
              "observer.limit": draw(st.sampled_from((0.35, 0.05))),
              # the speed estimate and the velocity loop off and on; a calibration fast enough to move in 30 samples
              "speed_estimate.bandwidth": draw(st.sampled_from((40.0, 0.0, 400.0))),
              "speed_estimate.calibration_time": draw(st.sampled_from((5.0, 0.0, 0.05))),
              "damped.velocity_rate": draw(st.sampled_from((8.0, 0.0))),
              "gain.lambda1": draw(st.sampled_from((0.5, 0.0))),
              # the monitor quick to warn: lost as soon as it leaves the band, not converged once due
              "monitor.lost_distance": draw(st.sampled_from((0.05, 0.01))),
              "monitor.converge_time": draw(st.sampled_from((20.0, 1e-3, 0.1)))}
    if kind == "input":
        params["start.join_max"] = 0.0  # no join on a reference from the inputs: nothing to plan (the same either way)
    samples = draw(st.lists(st.tuples(measured, references), min_size=2, max_size=30))
    # the size of the message buffer: the glue's 2048 bytes, and shorter ones that cut the longest
    why_size = draw(st.sampled_from((WHY_SIZE, 2048, 512, 100)))
    return params, draw(st.sampled_from(STEPS)), [m + r for m, r in samples], why_size


def python_sample(ctrl, t, values):
    """(status, text) of the Python unit's sample at t, as the C unit reports it."""
    try:
        ctrl.sample(t, *values)
    except Diverged as refused:
        return MODEL_DISCARD, str(refused)
    except ValueError as refused:
        return MODEL_ERROR, str(refused)
    warnings, ctrl.warnings = ctrl.warnings, []
    return (MODEL_WARNING, "; ".join(warnings)) if warnings else (MODEL_OK, "")


def assert_same_outputs(c_outputs, ctrl, where):
    for field, variable in type(c_outputs).variables:
        python = getattr(ctrl, field)
        c_value = getattr(c_outputs, field)
        assert same(c_value, float(python)) if isinstance(c_value, float) else c_value == python, (variable, where)


@compares(*LAW_UNITS)
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(runs())
def test_each_law_sample_for_sample(twins, run):
    params, h, samples, why_size = run
    names = [s.name for s in INPUTS]
    c_law = twins.model(params, why_size)
    try:
        ctrl = make_controller(params)
    except ValueError:
        assert c_law.status == MODEL_ERROR  # a parameter set one refuses, the other refuses
        return
    assert c_law.status == MODEL_OK, c_law.why.value
    try:
        t = 0.0
        for k, values in enumerate(samples):
            inputs = twins.inputs(dict(zip(names, values)))
            status = c_law.start(t, inputs) if k == 0 else c_law.step(t, h, inputs)
            if k > 0:
                t = t + h  # the C unit samples at t + h, computed there as here
            python_status, text = python_sample(ctrl, t, values)
            event(f"{params['law']} law: status {python_status}")
            if k == 0 and python_status == MODEL_DISCARD:
                python_status = MODEL_ERROR  # the first sample's refusals are errors (model_start)
            assert status == python_status, (k, c_law.why.value, text)
            if status in (MODEL_WARNING, MODEL_DISCARD):
                assert c_law.why.value.decode() == text[:why_size - 1], k  # what fits, as snprintf cuts it
            if status in (MODEL_DISCARD, MODEL_ERROR):
                return  # both refused: the host stops here
            assert_same_outputs(c_law.outputs(), ctrl, k)
            if getattr(ctrl, "theta_h", 0.0) != ctrl.theta_e:
                event("the heading error continued past +-pi")
            for episode in ("from the path after", "has not come within", "chatters in saturation"):
                if episode in text:
                    event(f"the monitor warned: {episode}")
    finally:
        c_law.free()
