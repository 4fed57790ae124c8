/* WMRPlant: what the next step depends on (plant/robot.py, Robot.get_state), as plain data. */
#ifndef MODEL_STATE_H
#define MODEL_STATE_H

#include <stdint.h>

/* the outputs need no inputs: in initialisation mode they read as the reset values of the parameters set (the
   initial state), so a host that passes values before exitInitializationMode (a Jacobi master) passes these */
#define MODEL_OUTPUTS_IN_INITIALIZATION 1

/* a measurement: pose (3), speeds (2), encoder angles (2), as plant/robot.py MEASUREMENT */
#define MEASUREMENT 7

/* an angle with its cosine and sine */
typedef struct {
    double angle, cos, sin;
} Angle;

typedef struct {
    double time;
    double x, y, theta, v, w;           /* state, in STATE_NAMES order */
    double tau_applied_r, tau_applied_l; /* mean over the last step */
    double actuator_r, actuator_l;       /* the lag's torque now */
    double wheel_r, wheel_l;             /* wheel angles from where the encoders started */
    double count_r, count_l;             /* encoder counts at the end of the last step */
    uint64_t rng;                        /* the noise generator's (splitmix64) state */
    unsigned head;                       /* index of the newest measurement in line */
    /* the measurements of the last delay.steps + 1 steps (a ring: the oldest is delayed output) */
    double line[MAX_DELAY_STEPS + 1][MEASUREMENT];
    /* cos and sin of the time and the heading the last step ended at (a cache: the outputs and the
       next step's first stage take them when they need the same angle, bit for bit) */
    Angle end_time, end_theta;
} ModelState;

#endif
