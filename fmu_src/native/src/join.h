/* A planned start: the C twin of controller/join.py (the design is at the top of that module), function
   for function and in the same order of operations. Needs model.h (JOIN_FIELDS) and trajectories.h first. */
#ifndef JOIN_H
#define JOIN_H

/* the positions of join.FIELDS in a plan of JOIN_FIELDS values (model_state.h); its duration 0: no plan */
enum { JOIN_X, JOIN_Y, JOIN_THETA, JOIN_TURN, JOIN_TURN_TIME, JOIN_HEADING, JOIN_DURATION, JOIN_CX,
       JOIN_CY = JOIN_CX + 6 };

/* join.plan: the join of a run whose first sample at t finds the robot at (x, y, theta), duration 0 for
   none; m_half_r and ib_half_r are the NominalModel's, tau_max and v_max the limits (MODEL_DISCARD in
   problem where the path is undefined) */
void join_plan(const Trajectory *tr, double t, double x, double y, double theta, double join_max, double m_half_r,
               double ib_half_r, double tau_max, double v_max, double join[JOIN_FIELDS], Problem *problem);
/* join.sample tau < duration after the first sample */
void join_sample(const double join[JOIN_FIELDS], double tau, Reference *ref);

#endif
