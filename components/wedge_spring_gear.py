"""WedgeSpringGear: the wedge-spring draft gear model (Lei et al. 2019, eqs 6-8).

A main spring ``F_s(x)`` (table) and a wedge of angle ``theta`` with friction
``mu(v) = h1 + h2 exp(-h3 |v|)`` (eq 8, v the stroke rate) give the loading and
unloading forces of eq 7, ``F = F_s tan(theta) / (tan(theta) -/+ mu)``, the solution
of the force balance of eq 6.  These are the two bounds of the friction envelope
(components.friction_gear): while the stroke grows the force follows the loading
force, while it shrinks the unloading force, and in between (near v = 0) the gear
is stuck and elastic with the transitional stiffness ``k``.  Because ``mu`` rises to
its static value ``h1 + h2`` as the stroke rate falls, the loading force rises at the
end of loading: the spike the paper reports, bounded by ``k`` times the remaining
stroke rather than by a viscous law.
"""

import casadi as ca
import numpy as np

from ltdmodel.component import value_of
from ltdmodel.errors import ModelError
from ltdmodel.smooth import smooth_abs

from .friction_gear import FrictionGear, check_curve, mirrored


def friction_coefficient(v, h1, h2, h3, velocity_width):
    """Eq 8: ``mu = h1 + h2 exp(-h3 |v|)``; v (m/s), h3 (s/m)."""
    return h1 + h2 * ca.exp(-h3 * smooth_abs(v, velocity_width))


def wedge_forces(Fs, mu, theta):
    """Eq 7: (loading, unloading) force for spring force Fs >= 0."""
    t = ca.tan(theta)
    return Fs * t / (t - mu), Fs * t / (t + mu)


class WedgeSpringGear(FrictionGear):
    """spring: (stroke m, force N) table of the main spring, from (0, 0);
    theta: wedge angle (rad); h1, h2 (-), h3 (s/m): eq 8; spring_scale (-) scales
    F_s (for identification).  Other parameters: FrictionGear (SI)."""

    def __init__(self, name, *, spring, theta, h1, h2, h3, spring_scale=1.0, **kw):
        tan_t = np.tan(value_of(theta))
        mu_max = value_of(h1) + value_of(h2)
        pre = type(self).__name__ + f" '{name}'"
        if not 0 < value_of(theta) < np.pi / 2:
            raise ModelError(f"{pre}: parameter 'theta' must lie in (0, pi/2) rad, got "
                             f"{value_of(theta)}")
        if value_of(h1) < 0 or value_of(h2) < 0 or value_of(h3) < 0:
            raise ModelError(f"{pre}: parameters 'h1', 'h2', 'h3' must be non-negative")
        if tan_t <= mu_max:
            raise ModelError(
                f"{pre}: parameter 'theta' = {np.degrees(value_of(theta)):.2f} deg is "
                f"self-locking: tan(theta) = {tan_t:.4f} <= mu_max = h1 + h2 = {mu_max:.4f}, "
                "and the loading force of eq 7 would be unbounded"
            )
        self._spring = spring
        self._friction = (theta, h1, h2, h3, spring_scale)
        super().__init__(name, **kw)

    def bounds(self, s, v):
        ss, fs = check_curve(self, "spring", *self._spring)
        theta, h1, h2, h3, scale = self._friction
        theta = self.parameter("theta", theta, "rad", "wedge angle (eqs 6-7)")
        h1 = self.parameter("h1", h1, "-", "dynamic friction coefficient (eq 8)", lower=0.0)
        h2 = self.parameter("h2", h2, "-", "static minus dynamic friction (eq 8)", lower=0.0)
        h3 = self.parameter("h3", h3, "s/m", "static-to-dynamic rate (eq 8)", lower=0.0)
        scale = self.parameter("spring_scale", scale, "-", "scale of the main spring",
                               lower=0.0)
        w = self.smoothing
        Fs = scale * self.interp(s, *mirrored(ss, fs, fs), w["stroke"])  # odd in s
        mu = friction_coefficient(v, h1, h2, h3, w["velocity"])
        self.output("mu", mu, "-", "friction coefficient (eq 8)")
        self.output("spring_force", Fs, "N", "main spring force F_s")
        a_load, a_unload = wedge_forces(1.0, mu, theta)
        mean, half = (a_load + a_unload) / 2, (a_load - a_unload) / 2
        # |Fs| as Fs tanh(Fs / w): exact beyond a few widths and 0 at Fs = 0, so that the
        # band closes at zero stroke (the unit carries no force through its slack)
        Fs_abs = Fs * ca.tanh(Fs / w["force"])
        return Fs * mean + Fs_abs * half, Fs * mean - Fs_abs * half

    @classmethod
    def from_data(cls, name, data, **kw):
        """From a catalogue DraftGearData with wedge data (one gear)."""
        if data.wedge is None:
            raise ValueError(f"{cls.__name__} '{name}': draft gear '{data.name}' has no "
                             "wedge-spring data in the catalogue")
        wd = data.wedge
        kw.setdefault("transition_stiffness", data.transition_stiffness)
        kw.setdefault("travel", data.travel)
        kw.setdefault("solid_stiffness", data.solid_stiffness)
        for key in ("theta", "h1", "h2", "h3"):
            kw.setdefault(key, getattr(wd, key))
        return cls(name, spring=(wd.spring_stroke, wd.spring_force), **kw)
