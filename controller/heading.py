"""Heading continuation and hysteresis for the +-pi crossing, and bumpless transfer of its jump:
parts of the damped law (controller/damped_law.py; docs/derivation.md section 8, change 2).

The kinematic law (13) uses theta_e/2, which is 4 pi-periodic: wrapped to (-pi, pi], the
term sin(theta_e/2) jumps from +1 to -1 where theta_e crosses +-pi, and so does w_r (by
2 sigma3 v_d |x_e| / Gamma). Hysteresis in the manner of Mayhew, Sanfelice and Teel (IEEE TAC
2011) keeps a memory of the side instead of wrapping at +-pi (this was called the hybrid heading):

State    theta_h in [-pi - delta, pi + delta], the heading error the law uses (output heading.continued);
         o, o' the bumpless offset of the angular command (output bumpless.w) and its rate
Inputs   theta_e wrapped to (-pi, pi], the virtual angular command w_r and w_r' before and
         after a jump
Params   delta (rad, heading.hysteresis), the hysteresis half-width; a (1/s, heading.bumpless_rate),
         the decay rate of the offset

Equations as implemented::

    theta_c = theta_h(k-1) + wrap(theta_e - theta_h(k-1))       continuation: theta_h follows theta_e continuously
    theta_h = theta_c - 2 pi sign(theta_c)  if |theta_c| > pi + delta,  else theta_c     jump
    at a jump:  o += w_r(theta_c) - w_r(theta_h),   o' += w_r'(theta_c) - w_r'(theta_h)
    between samples: o'' = -2 a o' - a^2 o    (critically damped, solved exactly)
    command tracked by the velocity loop: w_c = w_r + o,  w_c' = w_r' + o'

V of (17) drops by 2 k1 sin(delta/2) at each jump (1 - cos((pi + delta)/2) -> 1 - cos((pi - delta)/2)),
so jumps are separated and finitely many; the offset keeps w_c and w_c' (hence the torque command)
continuous across a jump and then fades, a vanishing input to the velocity loop. Standard library only;
``fmu_src/native/controller/heading.c`` is its C twin.
"""

from math import exp, pi

from .kinematic import wrap_angle

TWO_PI = 2.0 * pi


def continued_heading(theta_e, theta_h_prev):
    """theta_e represented next to the previous heading error theta_h: continuous in time."""
    return theta_h_prev + wrap_angle(theta_e - theta_h_prev)


def hysteresis_jump(theta_c, delta):
    """theta_c moved by 2 pi towards zero once it leaves [-pi - delta, pi + delta]."""
    if theta_c > pi + delta:
        return theta_c - TWO_PI
    if theta_c < -pi - delta:
        return theta_c + TWO_PI
    return theta_c


def offset_step(offset, offset_dot, rate, dt):
    """(o, o') after dt of o'' = -2 a o' - a^2 o: o(t) = (o0 + (o0' + a o0) t) e^(-a t)."""
    decay = exp(-rate * dt)
    slope = offset_dot + rate * offset
    return (offset + slope * dt) * decay, (offset_dot - rate * slope * dt) * decay
