/* The largest sample period the gains tolerate under the torque limit, and when a loop has diverged: the C twin
   of controller/step_bound.py (step_bound.h), function for function and in the same order of operations;
   Python's max is pyfloat.c's. No FMI call here. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "model.h"
#include "pyfloat.h"
#include "step_bound.h"

#define SCAN_LOW 1e-6
#define SCAN_HIGH 10.0
#define SCAN_POINTS 200
#define BISECTIONS 60
#define SPEED_FACTOR 2.0

int circle_criterion(double h, double lambda2, double kappa, double gain)
{
    double p = h * lambda2, r = h * h * gain, q = h * kappa, a, m;
    if (!(r < p && 4.0 - 2.0 * p + r > 0.0))
        return 0;
    if (!(4.0 - 2.0 * p + r - 2.0 * q > 0.0))
        return 0;
    a = 4.0 * (1.0 - p + r) - 2.0 * q;
    m = r * (4.0 + 2.0 * p + q) - 2.0 * p * (p + q);
    if (a > 0.0 && 0.0 < m && m < 4.0 * a && !(4.0 * a * r * r > m * m))
        return 0;
    return 1;
}

/* largest_passing(lambda h: circle_criterion(h, lambda2, kappa, gain)) */
double largest_circle(double lambda2, double kappa, double gain)
{
    double ratio = exp(log(SCAN_HIGH / SCAN_LOW) / (SCAN_POINTS - 1));
    double low = 0.0, high = SCAN_LOW, mid;
    int i, found = 0;
    for (i = 0; i < SCAN_POINTS; i++) {
        if (!circle_criterion(high, lambda2, kappa, gain)) {
            found = 1;
            break;
        }
        low = high;
        high = high * ratio;
    }
    if (!found)
        return INFINITY;
    for (i = 0; i < BISECTIONS; i++) {
        mid = 0.5 * (low + high);
        if (circle_criterion(mid, lambda2, kappa, gain))
            low = mid;
        else
            high = mid;
    }
    return low;
}

double reaching_bound(double lambda2, double kappa, double gain, int use_observer)
{
    if (!use_observer)
        return 2.0 / (lambda2 + kappa);
    return largest_circle(lambda2, kappa, gain);
}

double auxiliary_bound(double k_eps, double k_s)
{
    if (k_s <= k_eps)
        return INFINITY;
    return log((k_s + k_eps) / (k_s - k_eps)) / k_eps;
}

/* sample_period_terms + largest_sample_period: the smallest term so far and its label */
static void take_term(double h, const char *label, double *best, char *best_label)
{
    if (h < *best) {
        *best = h;
        snprintf(best_label, LABEL_SIZE, "%s", label);
    }
}

double largest_sample_period(const Parameters *p, char label[LABEL_SIZE])
{
    double best = INFINITY, kappa = p->gain_lambda1 * p->gain_k_tanh;
    const char *channels[2] = {"v", "w"};
    double cs[2], gains[2];
    char text[LABEL_SIZE];
    int j;
    snprintf(label, LABEL_SIZE, "none");
    if (strcmp(p->law, "baseline") == 0) {
        take_term(2.0 / p->baseline_k_p, "computed-torque velocity loop, 2/k_p", &best, label);
        return best;
    }
    cs[0] = p->gain_c_v;
    cs[1] = p->gain_c_w;
    gains[0] = p->observer_gain_v;
    gains[1] = p->observer_gain_w;
    for (j = 0; j < 2; j++) {
        snprintf(text, sizeof text, "reaching term and observer, channel %s (circle criterion)", channels[j]);
        take_term(reaching_bound(p->gain_lambda2, kappa, gains[j], p->switch_observer), text, &best, label);
        snprintf(text, sizeof text, "integral weight c_%s, 2/c", channels[j]);
        take_term(2.0 / cs[j], text, &best, label);
        snprintf(text, sizeof text, "integrators held under saturation, channel %s, 2/(c + lambda2 + lambda1 k)",
                 channels[j]);
        take_term(2.0 / (cs[j] + p->gain_lambda2 + kappa), text, &best, label);
    }
    if (p->switch_aux)
        take_term(auxiliary_bound(p->aux_k_eps, p->aux_k_s),
                  "auxiliary system in saturation, ln((K_s + K_eps)/(K_s - K_eps))/K_eps", &best, label);
    if (strcmp(p->law, "damped") == 0)
        take_term(1.0 / p->limit_speed_rate, "speed limiter, 1/limit.speed_rate", &best, label);
    return best;
}

DivergenceScale divergence_scale(const Parameters *p)
{
    DivergenceScale d;
    if (strcmp(p->law, "baseline") == 0) {
        d.g_v = d.g_w = p->baseline_k_p;
    } else {
        double kappa = p->gain_lambda1 * p->gain_k_tanh;
        d.g_v = p->gain_c_v + p->gain_lambda2 + kappa;
        d.g_w = p->gain_c_w + p->gain_lambda2 + kappa;
    }
    d.v_max = p->limit_v_max;
    d.w_max = p->limit_w_max;
    d.a_v = p->limit_a_v;
    d.a_w = p->limit_a_w;
    return d;
}

void divergence_limits(const DivergenceScale *d, const NominalModel *model, double tau_max, double v0, double w0,
                       double *v_lim, double *w_lim, double *tau)
{
    double a_v, a_w;
    *v_lim = SPEED_FACTOR * py_max(d->v_max, fabs(v0));
    *w_lim = SPEED_FACTOR * py_max(d->w_max, fabs(w0));
    a_v = d->a_v + d->g_v * (*v_lim + d->v_max);
    a_w = d->a_w + d->g_w * (*w_lim + d->w_max);
    *tau = model->m_half_r * a_v + model->ib_half_r * a_w + model->f_over_r * (*v_lim + model->b * *w_lim) + tau_max;
}

/* Python's f"{x:.4g}", rounded down where that passes x: four digits a person can keep to (x > 0) */
void rounded_down(double x, char text[ROUNDED_SIZE])
{
    char scientific[ROUNDED_SIZE];
    int digits, exponent;
    snprintf(text, ROUNDED_SIZE, "%.4g", x);
    if (strtod(text, NULL) <= x)
        return;
    snprintf(scientific, sizeof scientific, "%.3e", x); /* d.ddde+XX */
    digits = (scientific[0] - '0') * 1000 + (scientific[2] - '0') * 100 + (scientific[3] - '0') * 10
             + (scientific[4] - '0') - 1;
    exponent = atoi(scientific + 6) - 3;
    if (digits < 1000) { /* 1000e-5 rounded down is 9999e-6, not 999e-5 */
        digits = 9999;
        exponent -= 1;
    }
    snprintf(scientific, sizeof scientific, "%de%d", digits, exponent);
    snprintf(text, ROUNDED_SIZE, "%.4g", strtod(scientific, NULL));
}

void step_warning(double h, double bound, const char *label, char *why, size_t n)
{
    char limit[ROUNDED_SIZE];
    rounded_down(bound, limit);
    snprintf(why, n, "communication step h = %.4g s exceeds %s s, the largest sample period these gains "
             "tolerate under the torque limit (set by the %s; docs/derivation.md, 'The largest sample "
             "period'): the loop may diverge. Use a step <= %s s, or gains made for this step: "
             "`wmr-cosim tune --step %.4g`", h, limit, label, limit, h);
}

void divergence_reason(double t, const char *what, double value, double limit, int has_h, double h, double bound,
                       char *why, size_t n)
{
    char cause[320], largest[ROUNDED_SIZE];
    if (has_h && h > bound) {
        rounded_down(bound, largest);
        snprintf(cause, sizeof cause, "the communication step h = %.4g s exceeds the largest sample period %s s "
                 "(use a smaller step, or `wmr-cosim tune --step %.4g`)", h, largest, h);
    } else {
        snprintf(cause, sizeof cause, "the plant does not follow the command (wiring, units, tau_applied, or a "
                 "robot far from the controller's model), or gains outside the checked conditions");
    }
    snprintf(why, n, "the loop has diverged at t = %.4g s: %s = %.4g beyond %.4g; likely cause: %s", t, what,
             value, limit, cause);
}
