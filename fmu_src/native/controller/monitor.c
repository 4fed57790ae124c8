/* The tracking monitor: the C twin of controller/monitor.py (monitor.h), function for function and in the same order
   of operations; the messages as Python's f-strings print them (.2f, .3g, .4g, g and .0f are printf's conversions of
   the same names). No FMI call here. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>

#include "model.h"
#include "monitor.h"
#include "pyfloat.h"

double window_average(double average, double value, double decay)
{
    return decay * average + (1.0 - decay) * value;
}

int sign_changed(double tau, double tau_last)
{
    return (tau > 0.0 && 0.0 > tau_last) || (tau < 0.0 && 0.0 < tau_last);
}

void likely_cause(double h, double step_bound, double saturated_fraction, double jitter_rms, double speed_change_rms,
                  double tau_max, char *why, size_t n)
{
    if (h > step_bound)
        snprintf(why, n, "the communication step %.4g s exceeds the step bound %.4g s of these gains: take smaller "
                 "steps", h, step_bound);
    else if (jitter_rms > NOISY_JITTER * tau_max || speed_change_rms > NOISY_SPEEDS)
        snprintf(why, n, "measurement noise: the measured speeds change from one sample to the next %.3g times as "
                 "fast as the torque limit allows (RMS), the command by %.3g N.m RMS (noisy or quantised speeds or "
                 "pose)", speed_change_rms, jitter_rms);
    else if (saturated_fraction > SATURATED_OFTEN)
        snprintf(why, n, "saturation: the command exceeded limit.tau_max at %.0f %% of the samples of the last second "
                 "(a heavier robot, more friction, an actuator lag, or a path faster than the torque allows)",
                 100.0 * saturated_fraction);
    else
        snprintf(why, n, "a disturbance or a model error beyond what the law rejects");
}

/* why[n] continued at used (its length so far) with the formatted text, cut where snprintf cuts; the new length */
static size_t continued(char *why, size_t n, size_t used, const char *format, ...)
{
    va_list arguments;
    int written;
    va_start(arguments, format);
    written = vsnprintf(why + used, n - used, format, arguments);
    va_end(arguments);
    used += written > 0 ? (size_t)written : 0;
    return used < n ? used : n - 1;
}

int monitor_sample(MonitorState *state, double t, double h, double distance, const double tau[2],
                   const double tau_last[2], int saturated, double speed_change, double due, double step_bound,
                   double lost_distance, double converge_time, double tau_max, char *why, size_t n)
{
    double decay = exp(-h / WINDOW);
    int flipped = sign_changed(tau[0], tau_last[0]) || sign_changed(tau[1], tau_last[1]);
    double change = py_max(fabs(tau[0] - tau_last[0]), fabs(tau[1] - tau_last[1]));
    size_t used = 0;
    const char *separator = "";
    char cause[320];
    state->saturated_fraction = window_average(state->saturated_fraction, saturated ? 1.0 : 0.0, decay);
    state->sign_fraction = window_average(state->sign_fraction, flipped ? 1.0 : 0.0, decay);
    state->jitter_square = window_average(state->jitter_square, change * change, decay);
    state->speed_square = window_average(state->speed_square, speed_change * speed_change, decay);
    why[0] = '\0';
    if (distance < BAND) {
        if (state->t_band < 0.0)
            state->t_band = t;
        if (state->status != TRACKING && t - state->t_band >= HOLD)
            state->status = TRACKING;
    } else {
        state->t_band = -1.0;
        if (state->status == TRACKING && distance > lost_distance) {
            state->status = LOST;
            used = continued(why, n, used, "t = %.2f s: the robot is %.3g m from the path after it tracked it within "
                             "%g m", t, distance, BAND);
            separator = "; ";
        } else if (state->status == CONVERGING && t - due > converge_time) {
            state->status = LOST;
            used = continued(why, n, used, "t = %.2f s: the robot has not come within %g m of the path %g s after it "
                             "was due to (%.3g m away)", t, BAND, converge_time, distance);
            separator = "; ";
        }
    }
    if (!state->chatter && state->sign_fraction > CHATTER_ON && state->saturated_fraction > SATURATED_MOSTLY) {
        state->chatter = 1;
        used = continued(why, n, used, "%st = %.2f s: the torque command chatters in saturation, changing sign at "
                         "%.0f %% of the samples", separator, t, 100.0 * state->sign_fraction);
        separator = "; ";
    } else if (state->chatter && state->sign_fraction < CHATTER_OFF) {
        state->chatter = 0;
    }
    if (separator[0] == '\0')
        return 0;
    likely_cause(h, step_bound, state->saturated_fraction, sqrt(state->jitter_square), sqrt(state->speed_square),
                 tau_max, cause, sizeof cause);
    continued(why, n, used, "; likely cause: %s", cause);
    return 1;
}
