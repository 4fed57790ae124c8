"""Each pure function of the controller's C twins against its Python twin, bit for bit, on hypothesis-generated
inputs with the edge values where the arithmetic turns (angles at and beside +-pi, signed zeros, speeds at rest and at
v_max, torques at and beside the limit, subnormals).

The Python twins are the library's own functions (controller/*.py) and, for pyfloat.c, Python's builtins. A
failure prints the inputs that tell the two apart.
"""

import ctypes
import math
import operator

from hypothesis import example, given, settings
from hypothesis import strategies as st

from twin_library import (ANGLE_EDGES, NUMBER_EDGES, PI, SPEED_EDGES, TAU_MAX, TORQUE_EDGES, KinematicLaw, SampleCheck,
                          compares, same)
from twin_library import NominalModel as NominalModelStruct
from wmr_ismc.controller import check, dynamic, heading, kinematic, lead, speed_limits, step_bound
from wmr_ismc.controller.nominal_model import NominalModel

angles = st.floats(-4 * PI, 4 * PI) | st.sampled_from(ANGLE_EDGES)
numbers = st.floats(-1e3, 1e3) | st.sampled_from(NUMBER_EDGES)
speeds = st.floats(-3.0, 3.0) | st.sampled_from(SPEED_EDGES)
torques = st.floats(-3.0, 3.0) | st.sampled_from(TORQUE_EDGES)
gains = st.floats(1e-3, 1e3) | st.sampled_from((1.0, 0.5, 7.0, 20.0, 1000.0))
rates = st.floats(0.0, 1e3) | st.sampled_from((0.0, 1.0, 2.0, 4.0))
steps = st.floats(1e-6, 1.0) | st.sampled_from((1e-3, 0.02, 0.05, 0.08))
decays = st.floats(0.0, 1.0)
any_float = st.floats(allow_nan=True, allow_infinity=True)
# mass, inertia, wheel radius, half track, wheel friction
model_parameters = st.tuples(st.floats(0.1, 100.0), st.floats(0.1, 50.0), st.floats(0.01, 0.5), st.floats(0.05, 1.0),
                             st.floats(0.0, 1.0) | st.just(0.0))
SETTINGS = settings(max_examples=300, deadline=None)
MODEL = ctypes.POINTER(NominalModelStruct)
DOUBLE_OUT = ctypes.POINTER(ctypes.c_double)


def kinematic_tuple(law):
    return tuple(getattr(law, name) for name, _ in KinematicLaw._fields_)


# -- pyfloat.c: Python's own float operations ------------------------------------------------------------------

@compares("py_min", "py_max")
@SETTINGS
@given(any_float, any_float)
@example(math.nan, 1.0)
@example(1.0, math.nan)
@example(0.0, -0.0)
@example(-0.0, 0.0)
def test_min_and_max_are_pythons(twins, a, b):
    assert same(twins.call("py_min", ctypes.c_double, [ctypes.c_double] * 2, a, b), min(a, b))
    assert same(twins.call("py_max", ctypes.c_double, [ctypes.c_double] * 2, a, b), max(a, b))


@compares("py_mod")
@SETTINGS
@given(st.floats(allow_nan=False, allow_infinity=False) | st.sampled_from(NUMBER_EDGES),
       st.floats(allow_nan=False, allow_infinity=False).filter(lambda x: x != 0.0) | st.sampled_from((2 * PI, -2 * PI)))
@example(-0.0, 2 * PI)
@example(-1e-300, 2 * PI)
@example(2 * PI, 2 * PI)
def test_modulo_is_pythons(twins, a, b):
    assert same(twins.call("py_mod", ctypes.c_double, [ctypes.c_double] * 2, a, b), operator.mod(a, b))


@compares("py_hypot")
@SETTINGS
@given(any_float, any_float)
@example(3.0, 4.0)
@example(5e-324, 5e-324)
@example(1e308, 1e308)
@example(math.inf, math.nan)
@example(math.nan, -math.inf)  # an infinity wins over a NaN in either place
def test_hypot_is_pythons(twins, x, y):
    assert same(twins.call("py_hypot", ctypes.c_double, [ctypes.c_double] * 2, x, y), math.hypot(x, y))


# -- kinematic.c ------------------------------------------------------------------------------------------------

@compares("wrap_angle")
@SETTINGS
@given(angles | st.floats(-1e6, 1e6))
def test_wrap_angle(twins, angle):
    assert same(twins.call("wrap_angle", ctypes.c_double, [ctypes.c_double], angle), kinematic.wrap_angle(angle))


@compares("sigmas", "filter_sigmas")
@SETTINGS
@given(gains, gains, gains, gains, gains)
def test_sigmas(twins, k1, k2, k3, beta1, beta2):
    assert same(twins.outputs("sigmas", (k1, k2, k3), 3), kinematic.sigmas(k1, k2, k3))
    assert same(twins.outputs("filter_sigmas", (k1, k2, k3, beta1, beta2), 3),
                kinematic.filter_sigmas(k1, k2, k3, beta1, beta2))


@compares("tracking_error")
@SETTINGS
@given(numbers, numbers, angles, numbers, numbers, angles)
def test_tracking_error(twins, xd, yd, thd, x, y, theta):
    assert same(twins.outputs("tracking_error", (xd, yd, thd, x, y, theta), 3),
                kinematic.tracking_error(xd, yd, thd, x, y, theta))


@compares("error_rates")
@SETTINGS
@given(numbers, numbers, angles, speeds, speeds, speeds, speeds)
def test_error_rates(twins, xe, ye, theta_e, v, w, vd, wd):
    assert same(twins.outputs("error_rates", (xe, ye, theta_e, v, w, vd, wd), 3),
                kinematic.error_rates(xe, ye, theta_e, v, w, vd, wd))


@compares("kinematic_law", "kinematic_law_rates")
@SETTINGS
@given(numbers, numbers, angles, speeds, speeds, speeds, speeds, numbers, numbers, numbers, numbers, gains, gains,
       gains, gains, gains)
def test_kinematic_law(twins, xe, ye, theta_e, v, w, vd, wd, vd_dot, wd_dot, phi1, phi2, s1, s2, s3, beta1, beta2):
    head = (xe, ye, theta_e, v, w, vd, wd, vd_dot, wd_dot, phi1, phi2, s1, s2, s3)
    c = twins.call("kinematic_law", KinematicLaw, [ctypes.c_double] * 14, *head)
    assert same(kinematic_tuple(c), kinematic.kinematic_law(*head))
    c = twins.call("kinematic_law_rates", KinematicLaw, [ctypes.c_double] * 16, *head, beta1, beta2)
    assert same(kinematic_tuple(c), kinematic.kinematic_law_rates(*head, beta1, beta2))


@compares("lyapunov")
@SETTINGS
@given(numbers, numbers, angles, numbers, numbers, gains, gains, gains)
def test_lyapunov(twins, xe, ye, theta_e, phi1, phi2, k1, k2, k3):
    args = (xe, ye, theta_e, phi1, phi2, k1, k2, k3)
    assert same(twins.call("lyapunov", ctypes.c_double, [ctypes.c_double] * 8, *args), kinematic.lyapunov(*args))


# -- nominal_model.c --------------------------------------------------------------------------------------------

@compares("nominal_model", "nominal_torque", "nominal_acceleration", "nominal_friction")
@SETTINGS
@given(model_parameters, numbers, numbers)
def test_nominal_model(twins, parameters, a, b):
    model = NominalModel(*parameters)
    c_model = twins.call("nominal_model", NominalModelStruct, [ctypes.c_double] * 5, *parameters)
    assert same(tuple(getattr(c_model, name) for name in NominalModel.__slots__),
                tuple(getattr(model, name) for name in NominalModel.__slots__))
    for c_name, method in (("nominal_torque", model.torque), ("nominal_acceleration", model.acceleration),
                           ("nominal_friction", model.friction)):
        out = [ctypes.c_double(), ctypes.c_double()]
        twins.call(c_name, None, [MODEL, ctypes.c_double, ctypes.c_double] + [DOUBLE_OUT] * 2, ctypes.byref(c_model),
                   a, b, *(ctypes.byref(o) for o in out))
        assert same(tuple(o.value for o in out), method(a, b)), c_name


# -- dynamic.c: sliding surfaces, observer, auxiliary system, saturation model -----------------------------------------

@compares("sliding_variable", "reaching_acceleration")
@SETTINGS
@given(numbers, numbers, numbers, gains, gains, gains, gains)
def test_sliding_variable_and_reaching(twins, e, e0, integral, c, lambda1, lambda2, k_tanh):
    assert same(twins.call("sliding_variable", ctypes.c_double, [ctypes.c_double] * 4, e, e0, integral, c),
                dynamic.sliding_variable(e, e0, integral, c))
    args = (e, e0, c, lambda1, lambda2, k_tanh)
    assert same(twins.call("reaching_acceleration", ctypes.c_double, [ctypes.c_double] * 6, *args),
                dynamic.reaching_acceleration(*args))


@compares("commanded_acceleration", "torque_for_acceleration", "commanded_torque")
@SETTINGS
@given(st.lists(numbers, min_size=8, max_size=8), speeds, speeds, torques, torques, gains, gains, gains, gains, gains,
       model_parameters)
def test_commanded_torque(twins, errors, v, w, tauhat_r, tauhat_l, c_v, c_w, lambda1, lambda2, k_tanh, parameters):
    model = NominalModel(*parameters)
    c_model = twins.nominal_model(model)
    gains_ = (c_v, c_w, lambda1, lambda2, k_tanh)
    assert same(twins.outputs("commanded_acceleration", (*errors, *gains_), 2),
                dynamic.commanded_acceleration(*errors, *gains_))
    a_v, a_w = errors[:2]
    out = [ctypes.c_double(), ctypes.c_double()]
    twins.call("torque_for_acceleration", None, [ctypes.c_double] * 6 + [MODEL] + [DOUBLE_OUT] * 2, a_v, a_w, v, w,
               tauhat_r, tauhat_l, ctypes.byref(c_model), *(ctypes.byref(o) for o in out))
    assert same(tuple(o.value for o in out), dynamic.torque_for_acceleration(a_v, a_w, v, w, tauhat_r, tauhat_l, model))
    twins.call("commanded_torque", None, [ctypes.c_double] * 17 + [MODEL] + [DOUBLE_OUT] * 2, *errors, v, w,
               tauhat_r, tauhat_l, *gains_, ctypes.byref(c_model), *(ctypes.byref(o) for o in out))
    assert same(tuple(o.value for o in out),
                dynamic.commanded_torque(*errors, v, w, tauhat_r, tauhat_l, *gains_, model))


@compares("observer_rate")
@SETTINGS
@given(numbers, numbers, gains, gains, model_parameters)
def test_observer_rate(twins, s_v, s_w, gain_v, gain_w, parameters):
    model = NominalModel(*parameters)
    out = [ctypes.c_double(), ctypes.c_double()]
    twins.call("observer_rate", None, [ctypes.c_double] * 4 + [MODEL] + [DOUBLE_OUT] * 2, s_v, s_w, gain_v, gain_w,
               ctypes.byref(twins.nominal_model(model)), *(ctypes.byref(o) for o in out))
    assert same(tuple(o.value for o in out), dynamic.observer_rate(s_v, s_w, gain_v, gain_w, model))


@compares("saturate")
@SETTINGS
@given(torques | any_float, st.sampled_from((TAU_MAX, 0.35)) | gains)
def test_saturate(twins, tau, tau_max):
    assert same(twins.call("saturate", ctypes.c_double, [ctypes.c_double] * 2, tau, tau_max),
                dynamic.saturate(tau, tau_max))


@compares("filter_step", "auxiliary_step")
@SETTINGS
@given(numbers, numbers, decays, torques, torques, torques, torques, gains, model_parameters)
@example(1e-300, -1e-300, 0.5, 0.7, 0.7, 0.7, 0.7, 5.0, (10.0, 7.884, 0.05, 0.15, 0.0))  # flushed to zero
def test_filter_and_auxiliary_steps(twins, eps_v, eps_w, decay, applied_r, applied_l, cmd_r, cmd_l, k_eps, parameters):
    assert same(twins.call("filter_step", ctypes.c_double, [ctypes.c_double] * 3, eps_v, eps_w, decay),
                dynamic.filter_step(eps_v, eps_w, decay))
    model = NominalModel(*parameters)
    state = [ctypes.c_double(eps_v), ctypes.c_double(eps_w)]
    twins.call("auxiliary_step", None, [DOUBLE_OUT] * 2 + [ctypes.c_double] * 6 + [MODEL],
               *(ctypes.byref(x) for x in state), applied_r, applied_l, cmd_r, cmd_l, k_eps, decay,
               ctypes.byref(twins.nominal_model(model)))
    assert same(tuple(x.value for x in state),
                dynamic.auxiliary_step(eps_v, eps_w, applied_r, applied_l, cmd_r, cmd_l, k_eps, decay, model))


# -- heading.c: heading continuation and hysteresis, bumpless transfer ---------------------------------------------

@compares("continued_heading", "hysteresis_jump")
@SETTINGS
@given(angles, angles | st.floats(-PI - 3.0, PI + 3.0), st.floats(0.0, 3.0) | st.sampled_from((0.0, 0.5, 3.0)))
@example(-PI + 0.1, PI - 0.05, 0.5)
@example(PI + 0.5, PI + 0.5, 0.5)
def test_heading(twins, theta_e, previous, delta):
    assert same(twins.call("continued_heading", ctypes.c_double, [ctypes.c_double] * 2, theta_e, previous),
                heading.continued_heading(theta_e, previous))
    assert same(twins.call("hysteresis_jump", ctypes.c_double, [ctypes.c_double] * 2, previous, delta),
                heading.hysteresis_jump(previous, delta))


@compares("offset_step")
@SETTINGS
@given(numbers, numbers, rates, steps)
def test_offset_step(twins, offset, offset_dot, rate, dt):
    state = [ctypes.c_double(offset), ctypes.c_double(offset_dot)]
    twins.call("offset_step", None, [DOUBLE_OUT] * 2 + [ctypes.c_double] * 2, *(ctypes.byref(x) for x in state), rate,
               dt)
    assert same(tuple(x.value for x in state), heading.offset_step(offset, offset_dot, rate, dt))


# -- speed_limits.c: speed limiter, linear-first allocation ------------------------------------------------------

@compares("speed_limited")
@SETTINGS
@given(numbers, speeds, st.sampled_from((1.0, 0.5)) | gains, rates)
def test_speed_limited(twins, a_v, v, v_max, rate):
    assert same(twins.call("speed_limited", ctypes.c_double, [ctypes.c_double] * 4, a_v, v, v_max, rate),
                speed_limits.speed_limited(a_v, v, v_max, rate))


@compares("linear_first", "linear_first_weight", "linear_first_blend")
@SETTINGS
@given(torques, torques, st.sampled_from((TAU_MAX,)) | gains, speeds, speeds | st.sampled_from((0.005, 0.0099999)),
       st.sampled_from((1.0,)) | gains, st.sampled_from((0.25,)) | gains, st.floats(0.0, 1.0))
def test_linear_first(twins, tau_r, tau_l, tau_max, v, vd, v_max, band, weight):
    assert same(twins.outputs("linear_first", (tau_r, tau_l, tau_max), 2),
                speed_limits.linear_first(tau_r, tau_l, tau_max))
    assert same(twins.call("linear_first_weight", ctypes.c_double, [ctypes.c_double] * 4, v, vd, v_max, band),
                speed_limits.linear_first_weight(v, vd, v_max, band))
    state = [ctypes.c_double(tau_r), ctypes.c_double(tau_l)]
    twins.call("linear_first_blend", None, [DOUBLE_OUT] * 2 + [ctypes.c_double] * 2,
               *(ctypes.byref(x) for x in state), weight, tau_max)
    assert same(tuple(x.value for x in state), speed_limits.linear_first_blend(tau_r, tau_l, weight, tau_max))


# -- lead.c: the start-up lead's geometry (its reads of a path: test_twins_references.py) --------------------------

@compares("lead_merge_time", "faces_against", "passed")
@SETTINGS
@given(st.floats(0.0, 20.0) | st.sampled_from((0.0, 1.0, math.nextafter(1.0, 0.0))), numbers, numbers, angles,
       numbers, numbers, angles)
def test_lead_geometry(twins, lead_time, xd, yd, thd, x, y, theta):
    assert same(twins.call("lead_merge_time", ctypes.c_double, [ctypes.c_double], lead_time),
                lead.lead_merge_time(lead_time))
    faces = twins.call("faces_against", ctypes.c_int, [ctypes.c_double] * 2, thd, theta)
    assert faces == lead.faces_against(thd, theta)
    ahead = twins.call("passed", ctypes.c_int, [ctypes.c_double] * 5, xd, yd, thd, x, y)
    assert ahead == lead.passed(xd, yd, thd, x, y)


# -- check.c: (25) sample by sample --------------------------------------------------------------------------------

limits = st.tuples(st.floats(0.1, 3.0), st.floats(0.0, 0.5), st.floats(0.1, 5.0), st.floats(0.1, 5.0),
                   st.floats(0.1, 40.0))


@compares("condition_values", "sample_check", "check_sample")
@SETTINGS
@given(st.lists(st.floats(0.0, 5.0), min_size=5, max_size=5), limits, st.tuples(gains, gains, gains, gains, gains),
       st.floats(0.0, 100.0), speeds, speeds, numbers, numbers, st.integers(0, 31))
def test_the_sample_check(twins, bounds, limits_, gains_, t, vd, wd, vd_dot, wd_dot, excursions):
    values = (ctypes.c_double * 5)()
    twins.call("condition_values", None, [ctypes.c_double] * 10 + [ctypes.c_double * 5], *bounds, *gains_[:3],
               *gains_[3:], values)
    sigmas = gains_[:3]  # any three numbers: condition_values takes the sigmas themselves
    assert same(tuple(values), check.condition_values(check.TrajectoryBounds(*bounds), *sigmas, *gains_[3:]))
    v_max, v_min, w_max, a_v, a_w = limits_
    p = {"limit.v_max": v_max, "limit.v_min": v_min, "limit.w_max": w_max, "limit.a_v": a_v, "limit.a_w": a_w,
         "law": "damped", **dict(zip(("damped.k1", "damped.k2", "damped.k3", "damped.beta1", "damped.beta2"), gains_))}
    c_check = twins.call("sample_check", SampleCheck, [ctypes.c_double] * 10, *limits_, *gains_)
    python = check.SampleCheck(p)
    assert same((tuple(c_check.bounds), c_check.sigma1, c_check.sigma2, c_check.sigma3, c_check.beta1, c_check.beta2),
                (python.bounds, *python.sigmas, *python.rates))
    state, why = ctypes.c_int(excursions), ctypes.create_string_buffer(4096)
    begun = twins.call("check_sample", ctypes.c_int, [ctypes.POINTER(SampleCheck)] + [ctypes.c_double] * 5
                       + [ctypes.POINTER(ctypes.c_int), ctypes.c_char_p, ctypes.c_size_t], ctypes.byref(c_check), t, vd,
                       wd, vd_dot, wd_dot, ctypes.byref(state), why, 4096)
    broken, message = python(t, vd, wd, vd_dot, wd_dot, excursions)
    assert state.value == broken and bool(begun) == (message is not None)
    assert message is None or why.value.decode() == message


# -- step_bound.c: the largest sample period, the divergence limits, the messages ------------------------------------

@compares("circle_criterion", "largest_circle", "reaching_bound", "auxiliary_bound")
@settings(max_examples=60, deadline=None)
@given(steps, gains, gains, st.floats(0.0, 1e4), st.booleans(), gains, gains)
@example(0.0197, 20.0, 10.0, 1000.0, True, 5.0, 45.0)
def test_the_step_bound_terms(twins, h, lambda2, kappa, gain, observer, k_eps, k_s):
    assert twins.call("circle_criterion", ctypes.c_int, [ctypes.c_double] * 4, h, lambda2, kappa, gain) == \
        step_bound.circle_criterion(h, lambda2, kappa, gain)
    assert same(twins.call("largest_circle", ctypes.c_double, [ctypes.c_double] * 3, lambda2, kappa, gain),
                step_bound.largest_passing(lambda step: step_bound.circle_criterion(step, lambda2, kappa, gain)))
    assert same(twins.call("reaching_bound", ctypes.c_double, [ctypes.c_double] * 3 + [ctypes.c_int], lambda2, kappa,
                           gain, observer), step_bound.reaching_bound(lambda2, kappa, gain, observer))
    assert same(twins.call("auxiliary_bound", ctypes.c_double, [ctypes.c_double] * 2, k_eps, k_s),
                step_bound.auxiliary_bound(k_eps, k_s))


@compares("rounded_down")
@SETTINGS
@given(st.floats(1e-300, 1e300) | st.sampled_from((0.0197218, 0.019725, 0.05, 9.9996, 0.0099996, 1e-5, math.inf,
                                                   0.050000000000000003, 123456.0)))
def test_rounded_down(twins, x):
    text = ctypes.create_string_buffer(32)
    twins.call("rounded_down", None, [ctypes.c_double, ctypes.c_char_p], x, text)
    assert text.value.decode() == step_bound.rounded_down(x)
    assert float(step_bound.rounded_down(x)) <= x  # never past the bound it shows


@compares("step_warning", "divergence_reason")
@SETTINGS
@given(steps, steps, st.floats(0.0, 1e4), st.floats(0.0, 1e4), st.floats(0.0, 1e4), st.booleans(),
       st.sampled_from(("|velocity.v| (m/s)", "commanded |tau| (N.m)")))
def test_the_messages(twins, h, bound, t, value, limit, has_h, what):
    label = b"reaching term and observer, channel v (circle criterion)"
    why = ctypes.create_string_buffer(4096)
    twins.call("step_warning", None, [ctypes.c_double] * 2 + [ctypes.c_char_p] * 2 + [ctypes.c_size_t], h, bound,
               label, why, 4096)
    assert why.value.decode() == step_bound.step_warning(h, bound, label.decode())
    twins.call("divergence_reason", None, [ctypes.c_double, ctypes.c_char_p] + [ctypes.c_double] * 2
               + [ctypes.c_int] + [ctypes.c_double] * 2 + [ctypes.c_char_p, ctypes.c_size_t], t, what.encode(), value,
               limit, has_h, h, bound, why, 4096)
    assert why.value.decode() == step_bound.divergence_reason(t, what, value, limit, h if has_h else None, bound)


def test_the_messages_round_for_people():
    """By hand: the host's h = 0.05 s arrives as 0.05000000000000000277 (t - t_prev), the bound 0.0197218 s reads
    0.01972 s; a bound of 0.019725 s (rounded to the nearest, 0.01973 s, beyond it) reads 0.01972 s too."""
    text = step_bound.step_warning(0.1 - 0.05, 0.0197218, "speed limiter, 1/limit.speed_rate")
    assert "h = 0.05 s exceeds 0.01972 s" in text and "Use a step <= 0.01972 s" in text and "--step 0.05`" in text
    assert step_bound.rounded_down(0.019725) == "0.01972" and step_bound.rounded_down(9.9996) == "9.999"
    reason = step_bound.divergence_reason(1.6000000000000001, "commanded |tau| (N.m)", 628.897, 578.859, 0.05, 0.0197)
    assert reason.startswith("the loop has diverged at t = 1.6 s: commanded |tau| (N.m) = 628.9 beyond 578.9;")
