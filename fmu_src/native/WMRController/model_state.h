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
    double join[JOIN_FIELDS]; /* the join planned at the first sample (join.h; its duration 0: none) */
    double lead;              /* the start-up lead chosen there, where no join is planned */
    /* the speed estimate (speed_estimate.h): per channel (innovation, acceleration bias); the calibration's sums
       D_v, U_v, D_w, U_w; the last sample's measured pose (x, y, theta) */
    double tracked_v[2], tracked_w[2], calibration_sums[4], pose_last[3];
    /* the tracker gains and the calibration decay of the last sample interval (a cache: recomputed when dt changes) */
    double gains_h, gains[3], calibration_decay;
} DampedState;

/* the tracking monitor's state, monitor.START (monitor.h): the status (CONVERGING, TRACKING, LOST), the time the
   distance last entered the band (< 0: outside), the window averages of the saturated samples, of the sign changes
   and of the square command change, whether a chatter episode is on, and the window average of the square speed
   change (over the most the torque limit allows) */
typedef struct {
    int status;
    double t_band, saturated_fraction, sign_fraction, jitter_square;
    int chatter;
    double speed_square;
} MonitorState;

typedef struct {
    int has_prev;   /* t_prev is not None */
    double t_prev;
    int excursions; /* the conditions of (25) the last reference input broke (trajectory.kind = 'input') */
    Outputs out;    /* the OUTPUTS attributes of SampledController */
    /* the divergence limits (set at the first sample) and whether the step was reported */
    double v_div, w_div, tau_div;
    int step_warned;
    double t_start;           /* the first sample's time */
    MonitorState monitor;     /* the tracking monitor's */
    double measured_last[2];  /* the speeds (v, w) the last sample measured */
    PaperState paper;   /* law = 'paper' or 'damped' */
    DampedState damped; /* law = 'damped' */
} ModelState;

#endif
