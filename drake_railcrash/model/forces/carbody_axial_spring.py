"""Axial spring-dampers between a car body's neighbouring segments (model.flexibility; thesis 5.3, 7.2)."""
from __future__ import annotations

from drake_railcrash.model.forces.base import ForceLaw, element_columns


class AxialChains(ForceLaw):
    """Each flexible car body's chain of segments: the front one the body link, every other one on a prismatic
    joint from it along the body's x axis (its coordinate u_i, m, forward). Link i joins segments i and i+1 with
    tension T = k e + c de/dt, e = u_i - u_(i+1) its extension (u_0 = 0); it pulls segment i back and i+1 forward.

    Diagnostics per car and link 'car<i>.link<j>.': force_N (tension +), extension_m. joints: per car the
    prismatic joints of its segments behind the front one, front to rear; constants: per car [(k N/m, c N s/m)]
    per link; names: one per car."""

    def __init__(self, plant, joints, constants, names):
        rows = [f"{name}.link{j + 1}" for name, links in zip(names, constants) for j in range(len(links))]
        super().__init__(plant, element_columns(rows, ("force_N", "extension_m")))
        self.chains = [([None] + [(j.position_start(), j.velocity_start()) for j in js],
                        [(float(k), float(c)) for k, c in links]) for js, links in zip(joints, constants)]

    def values(self, x, context=None):
        tau = [0.0] * self.nv
        rows = []
        nq = self.nq
        for idx, links in self.chains:
            u = [0.0] + [x[iq] for iq, _ in idx[1:]]
            ud = [0.0] + [x[nq + iv] for _, iv in idx[1:]]
            for i, (k, c) in enumerate(links):
                e, ed = u[i] - u[i + 1], ud[i] - ud[i + 1]
                tension = k * e + c * ed
                if idx[i] is not None:
                    tau[idx[i][1]] -= tension
                tau[idx[i + 1][1]] += tension
                rows += (tension, e)
        return tau, rows
