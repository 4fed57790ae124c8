/* Heading continuation and hysteresis for the +-pi crossing, and bumpless transfer of its jump (parts of the
   damped law): the C twin of controller/heading.py (the equations are at the top of that module). */
#ifndef HEADING_H
#define HEADING_H

/* theta_e represented next to the previous heading error theta_h: continuous in time */
double continued_heading(double theta_e, double theta_h_prev);
/* theta_c moved by 2 pi towards zero once it leaves [-pi - delta, pi + delta] */
double hysteresis_jump(double theta_c, double delta);
/* (o, o') after dt of o'' = -2 a o' - a^2 o, in place */
void offset_step(double *offset, double *offset_dot, double rate, double dt);

#endif
