/* What controller/parameters.py computes from the table: its C twin (parameters.h), in the same order of operations.
   No FMI call here. */
#include <string.h>

#include "model.h"
#include "parameters.h"

VelocityGains velocity_gains(const Parameters *p)
{
    double rate = strcmp(p->law, "damped") == 0 ? p->damped_velocity_rate : 0.0;
    double lambda1 = p->gain_lambda1;
    VelocityGains g;
    if (rate != 0.0 && lambda1 != 0.0) {
        g.c_v = rate;
        g.c_w = rate;
        g.lambda1 = lambda1;
        g.lambda2 = rate;
        g.k_tanh = rate / lambda1;
    } else if (rate != 0.0) { /* no tanh term: the linear reaching term takes the whole slope */
        g.c_v = rate;
        g.c_w = rate;
        g.lambda1 = 0.0;
        g.lambda2 = 2.0 * rate;
        g.k_tanh = p->gain_k_tanh;
    } else {
        g.c_v = p->gain_c_v;
        g.c_w = p->gain_c_w;
        g.lambda1 = lambda1;
        g.lambda2 = p->gain_lambda2;
        g.k_tanh = p->gain_k_tanh;
        g.gain_v = p->observer_gain_v;
        g.gain_w = p->observer_gain_w;
        return g;
    }
    g.gain_v = rate * rate;
    g.gain_w = rate * rate;
    return g;
}
