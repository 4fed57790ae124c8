/* The start-up lead, a part of the damped law's start plan: the C twin of controller/lead.py (the equations are
   at the top of that module). Needs model.h and trajectories.h first. */
#ifndef LEAD_H
#define LEAD_H

#define LEAD_STEP 0.05 /* s: the lead is the first multiple of this at which the path point has passed the robot */
#define LEAD_MERGE 3.0 /* s: the shortest time over which the read-ahead path merges with the path */

/* how long after the first sample the read-ahead path of lead merges with the path */
double lead_merge_time(double lead);
/* whether a robot heading theta faces against a path heading thd (|theta_e| > pi/2) */
int faces_against(double thd, double theta);
/* whether the path point (xd, yd) with heading thd lies at or beyond the robot at (x, y) along that heading */
int passed(double xd, double yd, double thd, double x, double y);
/* the lead of a run whose first sample at t finds the robot at (x, y, theta), at most lead_max (MODEL_DISCARD in
   problem where the path is undefined) */
double start_lead(const Trajectory *tr, double t, double x, double y, double theta, double lead_max,
                  Problem *problem);
/* trajectory_sample(tr, t) read ahead by the lead's T at since_start after the first sample */
void read_ahead(const Trajectory *tr, double t, double since_start, double lead, int has_heading, double heading,
                Reference *ref, Problem *problem);

#endif
