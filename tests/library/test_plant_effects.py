"""The real-robot effects of the plant library against hand-derived expectations, written beside each assertion.

Encoders, the geometry the encoders assume, noise, delay, actuator lag, Coulomb friction: each alone,
against its closed form; and all of them off: the ideal plant, bit for bit.
"""

import math
import statistics

import pytest

from wmr_ismc.plant import Robot
from wmr_ismc.plant.sensors import counts, gaussian, splitmix64, uniform

QUIET = {"disturbance.torque_scale": 0.0, "disturbance.force_scale": 0.0, "initial.x": 0.0, "initial.y": 0.0}
COUNT = 2 * math.pi / 1024  # one count of a 1024-count encoder, rad
EFFECTS = {"sensor.counts_per_rev": 1024, "sensor.wheel_radius": 0.052, "sensor.half_track": 0.145,
           "noise.x": 0.001, "noise.y": 0.002, "noise.theta": 0.005, "noise.v": 0.01, "noise.w": 0.05,
           "noise.seed": 11, "delay.steps": 2, "actuator.time_constant": 0.02, "robot.coulomb_friction": 0.05}


def run(robot, steps, h, tau=(0.0, 0.0), record=lambda r: r.outputs()):
    rows = []
    for k in range(steps):
        robot.step(k * h, h, *tau)
        rows.append(record(robot))
    return rows


# -- encoders -------------------------------------------------------------------------------------

def test_encoder_counts_are_the_floor_of_the_angle_over_one_count():
    # floor rounds towards -inf: a wheel a third of a count behind its start reads count -1, not 0
    assert [counts(a * COUNT, COUNT) for a in (0.0, 0.3, 0.999, 1.001, 2.5, -0.3, -1.0 - 1e-9, -2.7)] == \
        [0.0, 0.0, 0.0, 1.0, 2.0, -1.0, -2.0, -3.0]


@pytest.mark.parametrize("v0", [0.5, -0.5])
def test_encoder_angles_follow_the_wheel_by_whole_counts(v0):
    # straight at v0 with no torque: phi = v0 t / r = +-10 t rad on both wheels; encoder = floor(phi / q) q
    robot = Robot({**QUIET, "sensor.counts_per_rev": 1024, "initial.v": v0})
    rows = run(robot, 6, 0.001)
    for k, row in enumerate(rows, start=1):
        phi = v0 * k * 0.001 / 0.05
        assert row[-2] == row[-1] == math.floor(phi / COUNT) * COUNT, k
    # after 1 ms: phi = 0.01 rad = 1.63 counts -> 1 count; backwards -1.63 -> -2 counts
    assert rows[0][-1] == (1 if v0 > 0 else -2) * COUNT


def test_encoder_speeds_are_the_count_difference_over_the_last_step():
    # v = 0.5 m/s straight: the counts at t_k are floor(10 t_k / q); each wheel's speed over a step is
    # (n_k - n_k-1) q / h, and v_m = r_a (omega_R + omega_L) / 2 = 0.05 (n_k - n_k-1) q / h
    robot = Robot({**QUIET, "sensor.counts_per_rev": 1024, "initial.v": 0.5})
    steps = [0.001, 0.001, 0.002, 0.0005, 0.003]  # a variable step is differenced over its own length
    t, previous = 0.0, 0
    for h in steps:
        robot.step(t, h, 0.0, 0.0)
        t += h
        n = math.floor(10.0 * t / COUNT)
        assert robot.outputs()[3] == pytest.approx(0.05 * (n - previous) * COUNT / h, rel=1e-14)
        assert robot.outputs()[4] == 0.0
        previous = n
    # the mean over the run is the true speed to within one count: sum of differences = the last count
    assert 0.05 * previous * COUNT / t == pytest.approx(0.5, abs=0.05 * COUNT / t)


def test_the_first_speed_is_the_initial_one_and_a_restored_state_differences_against_its_counts():
    robot = Robot({**QUIET, "sensor.counts_per_rev": 1024, "initial.v": 0.5, "initial.w": 0.4})
    # before any step there are no counts to difference: the exact speeds as the encoders read them
    assert robot.outputs()[3:5] == (0.5, 0.4)
    run(robot, 7, 0.001)
    saved = robot.get_state()
    ahead = run(robot, 5, 0.001)
    robot.set_state(saved)
    again = run(robot, 5, 0.001)
    assert again == ahead  # bit for bit: the counts of the saved step are the next step's previous counts


def test_assumed_geometry_scales_the_exact_speeds_without_encoders():
    # cpr = 0: v_m / v = r_a / r and w_m / w = (r_a b) / (r b_a), here 0.05/0.0525 and (0.05 0.1425)/(0.0525 0.15)
    robot = Robot({**QUIET, "robot.wheel_radius": 0.0525, "robot.half_track": 0.1425, "initial.v": 0.4,
                   "initial.w": 0.3})
    for row in run(robot, 50, 0.001, tau=(0.2, 0.1)):
        measured, true = row[3:5], row[12:14]
        assert measured[0] / true[0] == pytest.approx(0.05 / 0.0525, rel=1e-15)
        assert measured[1] / true[1] == pytest.approx(0.05 * 0.1425 / (0.0525 * 0.15), rel=1e-15)
        assert row[:3] == row[9:12]  # the pose is measured exactly


def test_assumed_geometry_with_encoders_reads_the_true_angles_with_the_wrong_radius():
    # over many steps the count differences add up to the angle: mean v_m = r_a phi / t (both wheels on a line)
    robot = Robot({**QUIET, "robot.wheel_radius": 0.0525, "sensor.counts_per_rev": 1024, "initial.v": 0.5})
    rows = run(robot, 2000, 0.001)
    mean = statistics.fmean(row[3] for row in rows)
    phi = 0.5 * 2.0 / 0.0525  # the true wheel angle after 2 s
    assert mean == pytest.approx(0.05 * math.floor(phi / COUNT) * COUNT / 2.0, rel=1e-12)
    assert mean == pytest.approx(0.5 * 0.05 / 0.0525, abs=0.05 * COUNT / 2.0)


# -- noise ----------------------------------------------------------------------------------------

def test_the_generator_is_splitmix64():
    # the published outputs of splitmix64 (Vigna's reference C code) from the states 1234567 and 0
    state, values = 1234567, []
    for _ in range(5):
        state, value = splitmix64(state)
        values.append(value)
    assert values == [6457827717110365317, 3203168211198807973, 9817491932198370423, 4593380528125082431,
                      16408922859458223821]
    assert splitmix64(0)[1] == 0xE220A8397B1DCDAF
    # the top 53 bits as a fraction: 6457827717110365317 >> 11 = 3153236189995295, over 2^53
    assert uniform(1234567)[1] == 3153236189995295 / 2 ** 53


def test_gaussian_draws_have_zero_mean_unit_variance_and_normal_tails():
    state, draws = 5, []
    for _ in range(40000):
        state, z = gaussian(state)
        draws.append(z)
    n = len(draws)
    # 4-sigma bounds: the mean's standard error is 1/sqrt(n), the variance's sqrt(2/n)
    assert abs(statistics.fmean(draws)) < 4 / math.sqrt(n)
    assert abs(statistics.pvariance(draws) - 1.0) < 4 * math.sqrt(2 / n)
    # P(|z| > 2) = 0.0455 for a normal: its binomial standard error over n draws is 0.00104
    assert abs(sum(abs(z) > 2 for z in draws) / n - 0.0455) < 4 * 0.00104


def test_measurement_noise_has_the_set_standard_deviations_and_follows_the_seed():
    sigmas = {"noise.x": 0.01, "noise.y": 0.02, "noise.theta": 0.005, "noise.v": 0.01, "noise.w": 0.05}

    def noise(seed, **extra):
        robot = Robot({**QUIET, **sigmas, "noise.seed": seed, **extra})
        return [tuple(m - t for m, t in zip(row[:5], row[9:14])) for row in run(robot, 20000, 0.001)]

    errors = noise(3)
    n = len(errors)
    for column, sigma in enumerate(sigmas.values()):
        values = [e[column] for e in errors]
        assert abs(statistics.fmean(values)) < 4 * sigma / math.sqrt(n)
        assert statistics.stdev(values) == pytest.approx(sigma, rel=4 * math.sqrt(1 / (2 * n)))
    assert noise(3)[:200] == errors[:200]  # the same seed, the same noise
    assert all(a != b for a, b in zip(noise(4)[:200], errors[:200]))  # another seed, other noise
    # every channel draws whether or not the others are noisy: pose.x's noise does not depend on noise.v
    assert [e[0] for e in noise(3, **{"noise.v": 0.0})[:200]] == [e[0] for e in errors[:200]]


def test_the_initial_measurement_is_noisy_too_and_noise_off_leaves_the_truth():
    noisy = Robot({**QUIET, "noise.x": 0.01})
    _, z = gaussian(noisy.params["noise.seed"])  # the first draw is pose.x's
    assert noisy.outputs()[0] == 0.0 + 0.01 * z != 0.0
    exact = Robot({"initial.v": 0.3, "initial.w": 0.2})
    for row in run(exact, 100, 0.001, tau=(0.3, -0.2)):
        assert row[:5] == row[9:14] and row[14:] != (0.0, 0.0)


# -- delay ----------------------------------------------------------------------------------------

def test_delayed_outputs_at_step_k_are_the_undelayed_at_k_minus_d():
    d = 3
    params = {**QUIET, "sensor.counts_per_rev": 1024, "noise.x": 0.001, "noise.v": 0.01, "initial.v": 0.2}
    now = run(Robot(params), 40, 0.001, tau=(0.3, 0.1))
    late = run(Robot({**params, "delay.steps": d}), 40, 0.001, tau=(0.3, 0.1))
    initial = Robot(params).outputs()
    measured = [0, 1, 2, 3, 4, 14, 15]  # pose, velocity, encoders
    for k in range(40):
        expected = now[k - d] if k >= d else initial
        assert [late[k][i] for i in measured] == [expected[i] for i in measured], k
        assert late[k][9:14] == now[k][9:14] and late[k][5:7] == now[k][5:7]  # truth and applied torque: not delayed


# -- actuator lag ---------------------------------------------------------------------------------

@pytest.mark.parametrize("h", [0.001, 0.01, 0.05])
def test_the_lagged_torque_is_the_first_order_step_response_at_any_step(h):
    # from rest, a 0.2 N.m step at both wheels through T = 0.05 s: a(t) = 0.2 (1 - exp(-t/T)); tau_applied is its
    # mean over [t_k, t_k + h] = 0.2 (1 - (T/h) (exp(-t_k/T) - exp(-t_k+1/T))); v(t) = 2/(r m) int a
    #   = 0.8 (t - T (1 - exp(-t/T))) m/s
    T = 0.05
    robot = Robot({**QUIET, "actuator.time_constant": T})
    steps = round(0.5 / h)
    for k, row in enumerate(run(robot, steps, h, tau=(0.2, 0.2))):
        t0, t1 = k * h, (k + 1) * h
        mean = 0.2 * (1 - (T / h) * (math.exp(-t0 / T) - math.exp(-t1 / T)))
        assert row[5] == row[6] == pytest.approx(mean, rel=1e-12)
        # RK4 integrates the known torque by Simpson's rule: per 1 ms substep (dt^5/2880) 0.8/T^4 = 4.4e-14,
        # summed over the decay at most 4.4e-14 T/dt = 2.2e-12
        assert row[12] == pytest.approx(0.8 * (t1 - T * (1 - math.exp(-t1 / T))), rel=0.0, abs=2.5e-12)
    assert robot.actuator[0] == pytest.approx(0.2 * (1 - math.exp(-0.5 / T)), rel=1e-12)


def test_without_lag_tau_applied_is_the_saturated_command():
    robot = Robot({"actuator.time_constant": 0.0})
    robot.step(0.0, 0.01, 5.0, -0.3)
    assert robot.tau_applied == (0.7, -0.3)


# -- Coulomb friction ---------------------------------------------------------------------------------

@pytest.mark.parametrize("h, max_step", [(0.001, 0.001), (0.05, 0.001), (0.3, 0.001), (0.05, 0.05)])
def test_a_coasting_robot_decelerates_at_the_coulomb_rate_and_stops_for_good(h, max_step):
    # both wheels turning lose C = 0.1 N.m: v' = -2 C/(r m) = -0.4 m/s2, so from 0.5 m/s it stops at 1.25 s
    # after x = 0.5^2 / (2 0.4) = 0.3125 m, and stays there
    robot = Robot({**QUIET, "robot.coulomb_friction": 0.1, "initial.v": 0.5, "solver.max_step": max_step})
    for k in range(round(3.0 / h)):
        robot.step(k * h, h, 0.0, 0.0)
        t = robot.time
        x, y, th, v, w = robot.state
        assert x == pytest.approx(0.5 * t - 0.2 * t * t if t < 1.25 else 0.3125, abs=1e-12), t
        assert v == pytest.approx(max(0.5 - 0.4 * t, 0.0), abs=1e-12) and (y, th, w) == (0.0, 0.0, 0.0)
    assert robot.state[3] == 0.0  # exactly at rest
    # the wheel angles stopped with it: 0.3125 m / 0.05 m
    assert robot.wheel_angles == pytest.approx((6.25, 6.25), abs=1e-12)


def test_a_wheel_at_rest_under_less_than_the_coulomb_torque_neither_creeps_nor_chatters():
    robot = Robot({**QUIET, "robot.coulomb_friction": 0.1})
    for k in range(3000):
        robot.step(k * 0.001, 0.001, 0.08, -0.05)
        assert robot.state == (0.0, 0.0, 0.0, 0.0, 0.0)
    assert robot.wheel_angles == (0.0, 0.0)


def test_a_torque_above_the_coulomb_level_at_one_wheel_turns_it_about_the_held_other():
    # tau_R = 0.15 > C = 0.1 at rest, tau_L = 0: the right wheel breaks away with net_R = 0.05; the left one is
    # held if it needs at most C: net_L = kappa net_R, kappa = (b^2/(r I) - 1/(r m)) / (b^2/(r I) + 1/(r m))
    #   = (0.057078 - 2) / (0.057078 + 2) = -0.94451, so its friction is G_L - net_L = 0.0472 < 0.1: held.
    # v' = (net_R + net_L)/(r m) = 2 (0.05) (1 + kappa) = 0.0055495 m/s2, and the left wheel stays at zero speed
    robot = Robot({**QUIET, "robot.coulomb_friction": 0.1})
    yaw = 0.15 ** 2 / (0.05 * 7.884)
    kappa = (yaw - 2.0) / (yaw + 2.0)
    for k in range(1000):
        robot.step(k * 0.001, 0.001, 0.15, 0.0)
        _, _, _, v, w = robot.state
        assert v - 0.15 * w == 0.0  # the left wheel's speed, exactly
    assert robot.state[3] == pytest.approx(2 * 0.05 * (1 + kappa) * 1.0, rel=1e-12)
    assert robot.wheel_angles[1] == 0.0


def test_both_wheels_above_the_coulomb_level_lose_it_while_they_turn():
    # 0.3 N.m at the right wheel drags the left one forward too (it would need 0.189 N.m to hold it): both
    # turn, net = (0.2, -0.1): v' = (0.2 - 0.1) 2 = 0.2 m/s2, w' = (0.2 + 0.1) b/(r I) = 0.11416 rad/s2
    robot = Robot({**QUIET, "robot.coulomb_friction": 0.1})
    run(robot, 1000, 0.001, tau=(0.3, 0.0))
    assert robot.state[3] == pytest.approx(0.2, rel=1e-12)
    assert robot.state[4] == pytest.approx(0.3 * 0.15 / (0.05 * 7.884), rel=1e-12)


def test_coulomb_friction_is_as_accurate_as_rk4_at_any_step():
    # a turn that reverses both wheels, then a torque below the Coulomb level under which the robot pivots about
    # its right wheel held at rest, then one that breaks it away; commands held over 50 ms blocks. The stops are
    # located within the substeps, so 50 ms substeps and 1 ms ones agree with 0.1 ms ones to RK4's truncation
    # error, as without friction (measured: 1.2e-8 and 1.5e-12; the friction-free plant: 6e-9 and 2e-14)
    def command(t):
        block = math.floor(t / 0.05 + 1e-9) * 0.05
        return (0.3 * math.cos(3 * block), -0.2) if block < 1.0 else (0.05, -0.05) if block < 2.5 else (0.4, 0.35)

    def states(h, max_step):
        robot = Robot({**QUIET, "robot.coulomb_friction": 0.1, "initial.v": 0.3, "initial.w": 1.0,
                       "solver.max_step": max_step})
        rows = []
        for k in range(round(3.5 / h)):
            robot.step(k * h, h, *command(k * h))
            if (k + 1) % round(0.05 / h) == 0:
                rows.append(robot.state)
        return rows

    reference = states(0.001, 0.0001)
    for h, max_step, bound in ((0.001, 0.001, 1e-11), (0.05, 0.05, 1e-7)):
        assert max(abs(a - b) for row, ref in zip(states(h, max_step), reference) for a, b in zip(row, ref)) < bound
    right, left = ([row[3] + s * 0.15 * row[4] for row in reference] for s in (1, -1))  # the wheel speeds times r
    # the left wheel turned backwards and forwards again, the right one backwards, then was held at rest (at
    # exactly zero speed from 1.1 s until the torque of 2.5 s broke it away)
    assert left[0] > 0.0 > min(left) and left[-1] > 0.0 and right[0] > 0.0 > min(right)
    assert [k for k, speed in enumerate(right) if speed == 0.0] == list(range(21, 50))

# -- everything off, everything on ----------------------------------------------------------------

def test_every_effect_restores_and_repeats_bit_for_bit():
    robot = Robot({**EFFECTS, "initial.v": 0.2})
    run(robot, 30, 0.002, tau=(0.4, 0.1))
    saved = robot.get_state()
    ahead = run(robot, 30, 0.002, tau=(-0.2, 0.5))
    other = Robot({**EFFECTS, "initial.v": 0.2})
    other.set_state(saved)
    assert run(other, 30, 0.002, tau=(-0.2, 0.5)) == ahead


def test_a_state_of_another_delay_is_refused():
    saved = Robot({"delay.steps": 2}).get_state()
    with pytest.raises(ValueError, match="2 measurements"):
        Robot({"delay.steps": 1}).set_state(saved)
