/* What controller/parameters.py computes from the table: its C twin (the table itself is generated into config.h's
   Parameters by fmu_src/native_build.py). Needs model.h first. */
#ifndef PARAMETERS_H
#define PARAMETERS_H

/* the velocity loop of an ISMC law (parameters.velocity_gains' tuple) */
typedef struct {
    double c_v, c_w, lambda1, lambda2, k_tanh, gain_v, gain_w;
} VelocityGains;

/* velocity_gains(values): the velocity loop of the law p->law, which is one with a sliding-mode velocity loop
   (paper, damped; its callers never ask for the baseline's, for which Python raises) */
VelocityGains velocity_gains(const Parameters *p);

#endif
