/* The default law: the paper's law with pole-placed filter rates and named parts, the C twin of
   controller/damped_law.py (the parts are listed at the top of that module). DAMPED_LAW is PAPER_LAW with its
   parts in the slots they hook into (sampled.h, struct Law). Needs what paper_law.h needs; sampled.h includes it. */
#ifndef DAMPED_LAW_H
#define DAMPED_LAW_H

/* what DampedLaw.__init__ sets beyond PaperLaw's */
typedef struct {
    double hysteresis, bumpless_rate, v_max, speed_rate, speed_band, estimate_limit;
    double join_max, lead_max; /* 0 where the reference comes from the inputs */
} DampedConstants;

extern const struct Law DAMPED_LAW;

void damped_build(const Parameters *p, ModelConstants *c, Problem *problem);
/* start plan: join, lead */
void damped_start(const ModelConstants *c, ModelState *s, double t, const Inputs *u, Problem *problem);
void damped_tracked(const ModelConstants *c, const ModelState *s, double t, double t_read, int has_held, double held,
                    const Reference *on_path, Reference *ref, Problem *problem);
/* heading continuation and hysteresis, bumpless transfer */
void damped_heading(const ModelConstants *c, const ModelState *s, double theta_e, double *theta_c, double *theta);
void damped_angular_command(const ModelConstants *c, ModelState *s, double theta_c, double theta, double wr,
                            double wr_dot, const Motion *motion, double *w_c, double *w_c_dot);
void damped_advance_parts(const ModelConstants *c, ModelState *s, double dt);
/* speed limiter, linear-first allocation */
double damped_limit_acceleration(const ModelConstants *c, double a_v, double v);
void damped_allocate(const ModelConstants *c, const ModelState *s, double v, double vd, double *tau_r,
                     double *tau_l);
/* estimate bound */
void damped_limit_estimate(const ModelConstants *c, ModelState *s);

#endif
