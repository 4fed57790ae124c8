/* WMRPlant: what the next step depends on (plant/robot.py, Robot.get_state), as plain data. */
#ifndef MODEL_STATE_H
#define MODEL_STATE_H

/* the outputs need no inputs: in initialisation mode they read as the reset values of the parameters set (the
   initial state), so a host that passes values before exitInitializationMode (a Jacobi master) passes these */
#define MODEL_OUTPUTS_IN_INITIALIZATION 1

/* an angle with its cosine and sine */
typedef struct {
    double angle, cos, sin;
} Angle;

typedef struct {
    double time;
    double x, y, theta, v, w;           /* state, in STATE_NAMES order */
    double tau_applied_r, tau_applied_l; /* applied over the last step */
    /* cos and sin of the time and the heading the last step ended at (a cache: the outputs and the
       next step's first stage take them when they need the same angle, bit for bit) */
    Angle end_time, end_theta;
} ModelState;

#endif
