"""Crush springs: five parallel piecewise-linear springs between end plate and car body (thesis 3.2.2, Appendix E).

Loading follows the curve of Table 3-1 (from data files) while the crush is at its running maximum. Below the
maximum the spring is elastic: F = max(-T, f(x_max) - k_e (x_max - x)), down on unloading and back up on reloading
until it rejoins the curve. T is the spring's tension floor: Appendix E's subroutine ends with
VALUE = MAX(FORCE, -70000), and its FORCE (the curve's force at MAXD minus the initial slope times MAXD - DX) goes
negative only for a spring with a non-zero initial slope, the draft sill; so the draft sill can pull the end plate
back with up to 70,000 lb (`crush.draft_sill_tension_lbf`) and the side and roof sills, whose listing force never
falls below f(MAXD) >= 0, never pull (T = 0). Without the floor the end plate is left at the wall when the car
rebounds (nothing holds it to the car body). Ambiguity resolved (the thesis's zero initial slope): Appendix E
unloads "down the initial slope", which is zero for the side and roof sills (their curves start at 0 lb at 0.1 ft),
so taken literally they would never unload. We take each curve's steepest loading slope as its elastic slope k_e:
for the draft sill that is the initial slope (2.6e7 lb/ft, as the text says); for the side and roof sills the
first non-zero slope (3.17e5 and 1.59e5 lb/ft). With that choice the elastic line never rises above the loading
curve, every spring returns to zero force after a finite elastic recovery, and the car's elastic recovery from
5.4 ft is about 1.9 in (test about 4 in, thesis model about 1 in). `crush.unload_stiffness_lbf_per_ft` overrides it.
The running maximum is used (the text), not ADAMS's DIFF of the closing speed.
"""
from __future__ import annotations

import numpy as np

from drake_railcrash.config.parameters import SPRINGS
from drake_railcrash.model.forces.base import ForceLaw, element_columns


RATE_LINEAR = 0.1     # rate / reference below which the rate factor is linear


class CrushSprings(ForceLaw):
    """Five crush springs between end plate and car body, sharing the prismatic crush (thesis 3.2.2).

    Diagnostics: '<spring>.force_N' (compression +) per spring of config.parameters.SPRINGS, then crush_m and
    max_crush_m. Discrete state: the running maximum crush (m), updated every `period` s (the plant step; per step
    for a continuous plant); the force uses max(stored, current), so it is continuous within a step.
    Crush = -s for the end plate's prismatic coordinate s (x forward): positive when the plate moves into the body.
    Optional strain-rate factor (1 + c (rate / rate_ref)^p) on every spring's force while the crush rate is
    positive (params.rate): on the loading curve, and on the elastic line while the plate reloads below the running
    maximum, so the force is continuous where the reloading line rejoins the curve (a factor on the curve alone
    would step there by (g - 1) f(x_max)). Below a tenth of rate_ref it is linear in the rate (for p < 1 the power
    law's slope is infinite at rest, which would make the force jump as the crush stops; p = 1 is unchanged), as
    rate laws of the Cowper-Symonds type are used.
    Optional damping (N s/m) on the end plate's motion while the springs are on their elastic lines (below the running
    maximum crush), never while crushing: held by the draft sill's tension floor, the end plate rings on the draft
    sill's 2.6e7 lb/ft elastic line (97 Hz with the 2,252 lb plate) after the car leaves the wall, undamped in the
    springs' law; the discrete plant's first-order numerical dissipation of that ringing (8% of the kinetic energy in
    0.5 s at 5 mph) trips the energy balance check at low speed. ADAMS's WSTIFF integrator damps such a mode
    numerically; here a structural damping does it, and its work is accounted for.
    """

    def __init__(self, plant, instance, params, period):
        super().__init__(plant, element_columns(SPRINGS, ("force_N",)) + ["crush_m", "max_crush_m"])
        j = plant.GetJointByName("crush_slide", instance)
        self.iq, self.iv = j.position_start(), self.nq + j.velocity_start()
        self.gv = j.velocity_start()
        self.curves = params.curves
        self.n = len(self.curves)
        r = params.rate
        self.rate = (r.coefficient, r.reference, r.exponent, RATE_LINEAR ** r.exponent / RATE_LINEAR) if r else None
        self.c_elastic = float(params.elastic_damping)
        self.DeclareDiscreteState(1)
        if period > 0:
            self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        else:
            self.DeclarePerStepDiscreteUpdateEvent(self._update)

    def _spring_forces(self, crush, xmax, rate):
        f = [c.force_at(crush, xmax) for c in self.curves]
        if self.rate and rate > 0:
            c, ref, p, slope = self.rate
            r = rate / ref
            g = 1.0 + c * (r ** p if r >= RATE_LINEAR else slope * r)
            f = [fi * g for fi in f]
        return f

    def values(self, x, context=None):
        """(tau, spring forces + [crush, max crush]) for the state x (a list of floats); the stored maximum crush
        from the context (zero without one)."""
        stored = context.get_discrete_state_vector().GetAtIndex(0) if context is not None else 0.0
        tau, f, crush, xmax = self.forces_at(x, stored)
        return tau, f + [crush, xmax]

    def forces_at(self, x, xmax_stored):
        """(tau list, spring forces list, crush, max crush) for the state x (a sequence of floats)."""
        crush = -x[self.iq]
        xmax = max(xmax_stored, crush)
        f = self._spring_forces(crush, xmax, -x[self.iv])
        tau = [0.0] * self.nv
        tau[self.gv] = sum(f)
        if self.c_elastic and crush < xmax:
            tau[self.gv] -= self.c_elastic * x[self.iv]
        return tau, f, crush, xmax

    def compute(self, x, xmax_stored):
        tau, f, crush, xmax = self.forces_at(np.asarray(x, float).tolist(), float(xmax_stored))
        return np.array(tau), np.array(f), crush, xmax

    def _update(self, context, discrete_state):
        xm = max(context.get_discrete_state_vector().GetAtIndex(0), -self._state.Eval(context)[self.iq])
        discrete_state.get_mutable_vector().SetAtIndex(0, xm)
