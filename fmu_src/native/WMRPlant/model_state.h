/* WMRPlant: what the next step depends on (plant/robot.py, Robot.get_state), as plain data. */
#ifndef MODEL_STATE_H
#define MODEL_STATE_H

typedef struct {
    double time;
    double x, y, theta, v, w;           /* state, in STATE_NAMES order */
    double tau_applied_r, tau_applied_l; /* applied over the last step */
} ModelState;

#endif
