"""The controller's model of the robot: the matrices of (5) built from nominal parameters.

    Mbar = (r/2) [[m, I/b], [m, -I/b]]       for tau = (tau_right, tau_left), nu = (v, w)
    Mbar^-1 = [[1/(r m), 1/(r m)], [b/(r I), -b/(r I)]]
    Vbar nu = (f/r) (v + b w, v - b w)       viscous wheel friction

The plant integrates the same physics written as Newton-Euler equations (plant/dynamics.py);
the tests check that the two agree. Standard library only.
"""


class NominalModel:
    """Entries of Mbar, Mbar^-1 and Vbar for the nominal m, I, r, b, f."""

    __slots__ = ("m_half_r", "ib_half_r", "inv_rm", "b_over_ri", "f_over_r", "b")

    def __init__(self, mass, inertia, wheel_radius, half_track, wheel_friction=0.0):
        half_r = 0.5 * wheel_radius
        self.m_half_r = half_r * mass
        self.ib_half_r = half_r * inertia / half_track
        self.inv_rm = 1.0 / (wheel_radius * mass)
        self.b_over_ri = half_track / (wheel_radius * inertia)
        self.f_over_r = wheel_friction / wheel_radius
        self.b = half_track

    @classmethod
    def from_parameters(cls, p):
        return cls(p["model.mass"], p["model.inertia"], p["model.wheel_radius"], p["model.half_track"],
                   p["model.wheel_friction"])

    def torque(self, a_v, a_w):
        """Mbar (a_v, a_w): wheel torques (right, left) that produce the accelerations."""
        return self.m_half_r * a_v + self.ib_half_r * a_w, self.m_half_r * a_v - self.ib_half_r * a_w

    def acceleration(self, tau_r, tau_l):
        """Mbar^-1 (tau_r, tau_l): accelerations (v', w') that the torques produce."""
        return (tau_r + tau_l) * self.inv_rm, (tau_r - tau_l) * self.b_over_ri

    def friction(self, v, w):
        """Vbar nu: friction torques (right, left)."""
        bw = self.b * w
        return self.f_over_r * (v + bw), self.f_over_r * (v - bw)
