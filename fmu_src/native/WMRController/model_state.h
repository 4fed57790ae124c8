/* WMRController: what the next sample depends on (the STATE of controller/sampled.py, paper_law.py and
   damped_law.py), as plain data. */
#ifndef MODEL_STATE_H
#define MODEL_STATE_H

#define JOIN_FIELDS 78 /* the values of a planned join, join.FIELDS */

/* PaperLaw.STATE beyond SampledController's */
typedef struct {
    double phi1, phi2, int_v, int_w, e0_v, e0_w;
    double held_u1, held_u2; /* _held: the filter inputs of the last sample */
    /* the exponentials of the last sample interval (a cache: recomputed when dt changes) */
    double dt, aux_decay, decay1, decay2;
} PaperState;

/* DampedLaw.STATE beyond PaperLaw's */
typedef struct {
    double off_w_dot;         /* o', the rate of the bumpless offset (o is the output bumpless.w) */
    double t_start;           /* the first sample's time */
    double join[JOIN_FIELDS]; /* the join planned there (join.h; its duration 0: none) */
    double lead;              /* the start-up lead chosen there, where no join is planned */
} DampedState;

typedef struct {
    int has_prev;   /* t_prev is not None */
    double t_prev;
    int excursions; /* the conditions of (25) the last reference input broke (trajectory.kind = 'input') */
    Outputs out;    /* the OUTPUTS attributes of SampledController */
    /* the divergence limits (set at the first sample) and whether the step was reported */
    double v_div, w_div, tau_div;
    int step_warned;
    PaperState paper;   /* law = 'paper' or 'damped' */
    DampedState damped; /* law = 'damped' */
} ModelState;

#endif
