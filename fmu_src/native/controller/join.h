/* A planned start: the C twin of controller/join.py (the design is at the top of that module), function
   for function and in the same order of operations. Needs model.h (JOIN_FIELDS) and trajectories.h first. */
#ifndef JOIN_H
#define JOIN_H

#define JOIN_KNOTS 10 /* join.JOIN_KNOTS: equal intervals of the piecewise-linear accelerations */

/* the positions of join.FIELDS in a plan of JOIN_FIELDS values (model_state.h; 1 + 5 (JOIN_KNOTS + 1)
   + 2 (JOIN_KNOTS + 1)): the duration (0: no plan), the knot states x, y, theta, v, w at the interval ends
   (JOIN_STATES + 5 k), then the knots of v' (JOIN_V_DOT + k) and of w' (JOIN_W_DOT + k) */
enum { JOIN_DURATION, JOIN_STATES, JOIN_V_DOT = JOIN_STATES + 5 * (JOIN_KNOTS + 1),
       JOIN_W_DOT = JOIN_V_DOT + JOIN_KNOTS + 1, JOIN_END = JOIN_W_DOT + JOIN_KNOTS + 1 };

/* join.plan: the join of a run whose first sample at t finds the robot at (x, y, theta) with speeds (v, w),
   duration 0 for none; m_half_r and ib_half_r are the NominalModel's, tau_max and v_max the limits
   (MODEL_DISCARD in problem where the path is undefined, and no plan) */
void join_plan(const Trajectory *tr, double t, double x, double y, double theta, double v, double w,
               double join_max, double m_half_r, double ib_half_r, double tau_max, double v_max,
               double join[JOIN_FIELDS], Problem *problem);
/* join.sample 0 <= tau < duration after the first sample */
void join_sample(const double join[JOIN_FIELDS], double tau, Reference *ref);

#endif
