"""Contact between two vehicle ends: the colliding ends of two consists and the ends of coupled vehicles (issue 16;
thesis 3.2.1's contact law, 6.3.2's end contact, 7.3's future work; docs/collisions.md "The interface").

Each end (config.collision.EndParams) is described in its own face frame (x outward from its vehicle, z up from
the rail, on the end plate, so everything here loads the end's crush, model/forces/end_structure.py):
  - the underframe's end: a rounded beam across the width (end sill and anticlimber), a segment from its front
    centre (-r, z_u) back along the deck (length L) with radius r: the front is where two ends meet head on, its
    top (the deck) what an overriding end rides on, its bottom what an underriding end lifts;
  - the end face above it (collision posts, a locomotive's hood front), a vertical segment at x = -setback from the
    underframe's top to the face top;
  - a coupler head, a sphere protruding ahead of the face, on a push-back slider (a colliding end only; coupled
    vehicles are joined by the coupler pin, model/forces/coupler.py).
Contacts, each the ADAMS IMPACT law of the thesis's wall (k pen^e less the STEP-ramped damping, never pulling) with
Coulomb friction mu on the sliding velocity (viscous below mu F / c_lim: a damper stiffer than the end plate's mass
over the time step would chatter in the explicit step), on `slices` stations across the width (a yawed or offset end touches
on one side first):
  1. underframe against underframe: every station's front centre of one end against the other's segment, radius
     r_A + r_B; the normal along the line from the closest point, so a vertical offset between the underframes
     tilts the force (sin theta = dz / (r_A + r_B) head on) and lifts one end and pushes the other down: the
     override mechanism (thesis 2: "vertical motion arises when the longitudinal collision forces are offset
     vertically from the CG ... can lead to override"); an end above the other's front rides on its deck;
  2. underframe front against the other's end face (radius r), and face points against the other's face;
  3. coupler head against coupler head (sphere to sphere, both on their push-back sliders), or against the other's
     face where it has no head (a wall). Push-back: a rigid-plastic slider (model/forces/wall_impact.py's return
     mapping): rigid below the push-back force, pushed back at that force, solid (or sheared off) past the stroke;
  4. anticlimbers: between two ends that both have one (capacity > 0, each end's crush below its limit) the
     underframes' fronts are flat ribbed plates, not rounded: where the plates overlap vertically (|dz| < r_A + r_B)
     the head-on contact is longitudinal (the ribs' faces are vertical), and once they bear on each other a vertical
     interlock, k_v (dz - a) + c_v dz', holds the ends together up to the capacity; past it the anchor a slips
     (rigid-plastic), so the ends can still climb, resisted by the capacity (49 CFR 238.205: 100,000 lb up or down
     for a passenger car end, 200,000 lb for a locomotive's forward end). It disengages when the ends part, an
     anticlimber is lost to crush (the rounded beam then takes over), or the plates no longer overlap;
  5. a rigid coupler head (no push-back) against the other end's underframe (a locomotive's coupler under a car's
     end sill).
The lead/connected perturbations of 49 CFR 238.707 shift an end's features (not its vehicle) by (dy, dz).

Ports: state in; generalized_force out; diagnostics per interface '<name>.': force_N (total normal contact force),
fx_N, fy_N, fz_N (world force on end A: the vertical one is what lifts or holds it), interlock_N (vertical
interlock on A), engaged (0/1), head_force_N, pushback_a_m, pushback_b_m, dz_m (end A's underframe centre above
end B's, in B's frame), mode (0 apart, 1 head on, 2 A above B's front, 3 A below B's front), and the discrete state
as it will be stored (state_*). Discrete state per interface: engaged, anchor, push-back travels of both heads,
sheared flags.
"""
from __future__ import annotations

import math

from drake_railcrash.model.forces.adams import impact
from drake_railcrash.model.forces.base import SteppedForceLaw, element_columns
from drake_railcrash.model.kinematics import PointSet

SLIP = 0.01                      # m/s, friction regularisation (and ContactLaw.friction_damping_limit)
FACE_HEIGHTS = 3                 # face points per station: the underframe top, mid face, face top
STATE = ("engaged", "anchor", "u_a", "u_b", "shear_a", "shear_b")
QUANTITIES = ("force_N", "fx_N", "fy_N", "fz_N", "interlock_N", "engaged", "head_force_N", "pushback_a_m",
              "pushback_b_m", "dz_m", "mode") + tuple(f"state_{s}" for s in STATE)
ZERO = (0.0, 0.0, 0.0)


class End:
    """One side of an interface: its EndParams, its face frame (None: fixed in the world at `pose` = (origin, x, y,
    z axes), a wall), its crush coordinate (joint position index and sign, or None), its side (+1 front, -1 rear:
    the face's x and y are sign times the body's) and the perturbation (dy, dz) of its features."""

    def __init__(self, params, frame=None, crush=None, sign=1.0, offset=(0.0, 0.0), pose=None):
        self.p, self.frame, self.crush, self.sign, self.offset, self.pose = params, frame, crush, sign, offset, pose


def _record(e, colliding, ns):
    """The plain-float description of one end, and its feature points in its face frame."""
    p = e.p
    dy, dz = e.offset
    z_lo = p.underframe_height + p.underframe_radius if p.underframe_radius > 0 else -1.0
    rec = dict(r=p.underframe_radius, zu=p.underframe_height + dz, L=p.deck_length, d=p.face_setback,
               flo=z_lo + dz, fhi=p.face_top + dz, hw=p.half_width + 1e-3, dy=dy, stadium=p.underframe_radius > 0.0,
               rho=p.coupler_radius, pb=p.pushback_force, stroke=p.pushback_stroke, shears=p.coupler_shears,
               cap=p.anticlimber_capacity, limit=p.anticlimber_crush_limit, crush=e.crush, sign=e.sign,
               pose=e.pose, body=e.frame is not None, head=None)
    if e.frame is None:
        return rec, []
    ys = [0.0] if ns == 1 else [p.half_width * (2.0 * k / (ns - 1) - 1.0) for k in range(ns)]
    zs = [p.underframe_height + p.underframe_radius + (p.face_top - p.underframe_height - p.underframe_radius) * k /
          (FACE_HEIGHTS - 1) for k in range(FACE_HEIGHTS)]
    pts = [ZERO] + [(-p.underframe_radius, y + dy, p.underframe_height + dz) for y in ys]
    pts += [(-p.face_setback, y + dy, z + dz) for y in ys for z in zs]
    if colliding and p.coupler_protrusion > 0.0:
        rec["head"] = len(pts)
        pts.append((p.coupler_protrusion - p.coupler_radius, dy, p.coupler_height + dz))
    return rec, pts


class EndInterfaces(SteppedForceLaw):
    """All end-to-end interfaces of a collision model. interfaces: list of (name, End A, End B, colliding): A is the
    moving side (the colliding end of the moving consist's lead vehicle, or the rear end of a coupled vehicle), B
    the other; law: config.collision.ContactLaw; period: the plant step (0: every step)."""

    def __init__(self, plant, interfaces, law, period):
        self.names = [i[0] for i in interfaces]
        super().__init__(plant, element_columns(self.names, QUANTITIES))
        self.n = len(interfaces)
        self.law = law
        ns = law.slices
        self.ns = ns
        origin_frames, self._ifaces = [], []
        for name, a, b, colliding in interfaces:
            frames, offsets, recs = [], [], []
            for e in (a, b):
                rec, pts = _record(e, colliding, ns)
                if pts:
                    base = len(frames)
                    rec.update(o=base, st=base + 1, fc=base + 1 + ns,
                               head=None if rec["head"] is None else base + rec["head"], oi=len(origin_frames))
                    origin_frames.append(e.frame)
                    frames += [e.frame] * len(pts)
                    offsets += pts
                recs.append(rec)
            self._ifaces.append((recs[0], recs[1], colliding, PointSet(plant, frames, offsets)))
        self.origins = PointSet(plant, origin_frames)
        self.DeclareDiscreteState(len(STATE) * self.n)
        if period > 0:
            self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        else:
            self.DeclarePerStepDiscreteUpdateEvent(self._update)

    def num_discrete_states(self):
        return len(STATE) * self.n

    def _frame(self, rec, Po, Vo, Ro, x):
        """(origin, x axis, y axis, z axis, origin velocity, angular velocity, crush) of an end's face frame."""
        if not rec["body"]:
            O, ex, ey, ez = rec["pose"]
            return tuple(O), ex, ey, ez, ZERO, ZERO, 0.0
        i = rec["oi"]
        r = Ro[i]
        s = rec["sign"]
        gw = self.origins.angular_velocity_index(i)
        crush = 0.0
        if rec["crush"] is not None:
            iq, sg = rec["crush"]
            crush = -sg * x[iq]
        return (Po[i], (s * r[0], s * r[3], s * r[6]), (s * r[1], s * r[4], s * r[7]), (r[2], r[5], r[8]), Vo[i],
                (x[gw], x[gw + 1], x[gw + 2]), crush)

    def evaluate(self, x, stored):
        """(tau, diagnostics) for the state x (list of floats) and the stored discrete state (list)."""
        Po, Vo, Ro = self.origins.kinematics(x)
        tau = [0.0] * self.nv
        rows = []
        ks = len(STATE)
        for j, (A, B, colliding, pts) in enumerate(self._ifaces):
            st = stored[ks * j: ks * (j + 1)]
            fa = self._frame(A, Po, Vo, Ro, x)
            fb = self._frame(B, Po, Vo, Ro, x)
            if not colliding and _apart(A, B, fa, fb):
                _, anchor, u_a, u_b, sh_a, sh_b = st
                rows += (0.0,) * 7 + (u_a, u_b, 0.0, 0.0, 0.0, anchor, u_a, u_b, sh_a, sh_b)
                continue
            out, t = self._interface(A, B, colliding, pts, fa, fb, st, x)
            rows += out
            for i, v in t:
                tau[i] += v
        return tau, rows

    def _interface(self, A, B, colliding, pts, fa, fb, st, x):
        law, ns = self.law, self.ns
        engaged, anchor, u_a, u_b, sh_a, sh_b = st
        P, V, _ = pts.kinematics(x)
        F = [None] * len(P)
        extra = []
        kk, e, cc, dd, mu = law.stiffness / ns, law.exponent, law.damping / ns, law.penetration, law.friction
        c_lim = law.friction_damping_limit / ns
        cap = min(A["cap"], B["cap"])
        can_lock = cap > 0.0 and fa[6] < A["limit"] and fb[6] < B["limit"] and A["stadium"] and B["stadium"]
        acc = [0.0, 0.0, 0.0, 0.0]               # normal force, Fx, Fy, Fz on A

        def add(pt, f, fo_other, rec_other, on_a):
            a = F[pt]
            F[pt] = f if a is None else (a[0] + f[0], a[1] + f[1], a[2] + f[2])
            if rec_other["body"]:
                p, O = P[pt], fo_other[0]
                extra.append((rec_other["o"], (p[0] - O[0], p[1] - O[1], p[2] - O[2]), (-f[0], -f[1], -f[2])))
            sg = 1.0 if on_a else -1.0
            acc[1] += sg * f[0]
            acc[2] += sg * f[1]
            acc[3] += sg * f[2]

        def rel_velocity(pt, fo):
            O, VO, w = fo[0], fo[4], fo[5]
            p, v = P[pt], V[pt]
            dx, dy, dz = p[0] - O[0], p[1] - O[1], p[2] - O[2]
            return (v[0] - VO[0] - w[1] * dz + w[2] * dy, v[1] - VO[1] - w[2] * dx + w[0] * dz,
                    v[2] - VO[2] - w[0] * dy + w[1] * dx)

        def local(pt, fo):
            O, ex, ey, ez = fo[0], fo[1], fo[2], fo[3]
            p = P[pt]
            dx, dy, dz = p[0] - O[0], p[1] - O[1], p[2] - O[2]
            return (dx * ex[0] + dy * ex[1] + dz * ex[2], dx * ey[0] + dy * ey[1] + dz * ey[2],
                    dx * ez[0] + dy * ez[1] + dz * ez[2])

        def against(pt, fo, rec, radius, kind, on_a, flat=False):
            """Point pt of one end against the other end (frame fo, record rec): its underframe segment ('seg')
            or its face ('face'). Returns (normal force, clipped at the front)."""
            lx, ly, lz = local(pt, fo)
            if abs(ly - rec["dy"]) > rec["hw"]:
                return 0.0, False
            ex, ez = fo[1], fo[3]
            if kind == "seg":
                r0 = rec["r"]
                x_hi, x_lo = -r0, -r0 - rec["L"]
                clipped = lx >= x_hi
                xc = x_hi if clipped else x_lo if lx < x_lo else lx
                x1 = radius + r0
                if flat and clipped and abs(lz - rec["zu"]) < x1:
                    nx, nz, dist = 1.0, 0.0, lx - xc
                    if dist >= x1:
                        return 0.0, True
                else:
                    nx, nz = lx - xc, lz - rec["zu"]
                    dist = math.sqrt(nx * nx + nz * nz)
                    if dist >= x1 or dist < 1e-9:
                        return 0.0, clipped
                    nx, nz = nx / dist, nz / dist
            else:
                if lz < rec["flo"] or lz > rec["fhi"]:
                    return 0.0, False
                dist = lx + rec["d"]
                x1 = radius
                if dist >= x1 or dist < radius - 0.5:
                    return 0.0, False
                nx, nz, clipped = 1.0, 0.0, False
            n = (nx * ex[0] + nz * ez[0], nx * ex[1] + nz * ez[1], nx * ex[2] + nz * ez[2])
            vr = rel_velocity(pt, fo)
            rate = vr[0] * n[0] + vr[1] * n[1] + vr[2] * n[2]
            fn = impact(dist, rate, x1, kk, e, cc, dd)
            if fn <= 0.0:
                return 0.0, clipped
            f = (fn * n[0], fn * n[1], fn * n[2])
            if mu:
                tx, ty, tz = vr[0] - rate * n[0], vr[1] - rate * n[1], vr[2] - rate * n[2]
                g = mu * fn / max(math.sqrt(tx * tx + ty * ty + tz * tz), SLIP, mu * fn / c_lim)
                f = (f[0] - g * tx, f[1] - g * ty, f[2] - g * tz)
            add(pt, f, fo, rec, on_a)
            acc[0] += fn
            return fn, clipped

        head_on, seg, dz_c, lock_pt = 0.0, 0.0, 0.0, None
        if A["stadium"] and B["stadium"] and A["body"]:
            lock_pt = A["st"] + ns // 2
            dz_c = local(lock_pt, fb)[2] - B["zu"]
            for k in range(ns):
                fn, clipped = against(A["st"] + k, fb, B, A["r"], "seg", True, flat=can_lock)
                if clipped:
                    head_on += fn
                else:
                    seg += fn
            if B["body"]:
                for k in range(ns):
                    pt = B["st"] + k
                    if local(pt, fa)[0] < -A["r"]:
                        seg += against(pt, fa, A, B["r"], "seg", False)[0]
        for own, fo_oth, oth, on_a in ((A, fb, B, True), (B, fa, A, False)):
            if not own["body"]:
                continue
            if own["stadium"]:
                for k in range(ns):
                    against(own["st"] + k, fo_oth, oth, own["r"], "face", on_a)
            for k in range(ns * FACE_HEIGHTS):
                against(own["fc"] + k, fo_oth, oth, 0.0, "face", on_a)
        for own, fo_oth, oth, on_a, sheared in ((A, fb, B, True, sh_a), (B, fa, A, False, sh_b)):
            if own["head"] is not None and not sheared and own["pb"] <= 0.0 and oth["stadium"]:
                against(own["head"], fo_oth, oth, own["rho"], "seg", on_a)
        head_force = 0.0
        if colliding:
            head_force, u_a, u_b, sh_a, sh_b = self._heads(A, B, fa, fb, P, V, F, extra, acc, (u_a, u_b, sh_a, sh_b),
                                                           pts)
        interlock = 0.0
        if can_lock and head_on > 0.0 and abs(dz_c) < A["r"] + B["r"]:
            if not engaged:
                engaged, anchor = 1.0, dz_c
            ez = fb[3]
            vr = rel_velocity(lock_pt, fb)
            rate = vr[0] * ez[0] + vr[1] * ez[1] + vr[2] * ez[2]
            k_v = law.interlock_stiffness
            elastic = k_v * (dz_c - anchor)
            if elastic > cap:
                anchor = dz_c - cap / k_v
            elif elastic < -cap:
                anchor = dz_c + cap / k_v
            fv = -(k_v * (dz_c - anchor) + law.interlock_damping * rate)
            fv = cap if fv > cap else -cap if fv < -cap else fv
            add(lock_pt, (fv * ez[0], fv * ez[1], fv * ez[2]), fb, B, True)
            interlock = fv
        else:
            engaged = 0.0
        mode = 1.0 if head_on > 0.0 else (2.0 if dz_c > 0.0 else 3.0) if seg > 0.0 else 0.0
        out = (acc[0], acc[1], acc[2], acc[3], interlock, engaged, head_force, u_a, u_b, dz_c, mode,
               engaged, anchor, u_a, u_b, sh_a, sh_b)
        t = pts.forces([f if f is not None else ZERO for f in F])
        pts.add_offset_forces(t, extra)
        return out, [(i, v) for i, v in enumerate(t) if v]

    def _heads(self, A, B, fa, fb, P, V, F, extra, acc, state, pts):
        """The coupler heads: A's against B's (both on their push-back sliders), or the one left against the other
        end's face (a wall, an end without a head, a head sheared off). Returns (force, u_a, u_b, shear_a,
        shear_b)."""
        law = self.law
        k, e, c, d = law.stiffness, law.exponent, law.damping, law.penetration
        u = [state[0], state[1]]
        sheared = [state[2], state[3]]
        live = [A["head"] is not None and not sheared[0], B["head"] is not None and not sheared[1]]
        if not any(live):
            return 0.0, u[0], u[1], sheared[0], sheared[1]
        recs, frames = (A, B), (fa, fb)
        centre = []
        for s in (0, 1):
            if live[s]:
                p, ax = P[recs[s]["head"]], frames[s][1]
                centre.append((p[0] - u[s] * ax[0], p[1] - u[s] * ax[1], p[2] - u[s] * ax[2]))
            else:
                centre.append(None)
        if live[0] and live[1]:
            x1 = A["rho"] + B["rho"]

            def geometry(ca, cb):
                r = (ca[0] - cb[0], ca[1] - cb[1], ca[2] - cb[2])
                dist = math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
                return dist, (r[0] / dist, r[1] / dist, r[2] / dist)
        else:
            s = 0 if live[0] else 1
            other, fo = recs[1 - s], frames[1 - s]
            O, ex, ez = fo[0], fo[1], fo[3]
            cp = centre[s]
            lz = (cp[0] - O[0]) * ez[0] + (cp[1] - O[1]) * ez[1] + (cp[2] - O[2]) * ez[2]
            if lz < other["flo"] or lz > other["fhi"]:
                return 0.0, u[0], u[1], sheared[0], sheared[1]
            x1 = recs[s]["rho"]
            sgn = 1.0 if s == 0 else -1.0

            def geometry(ca, cb):
                c_ = ca if s == 0 else cb
                dist = (c_[0] - O[0]) * ex[0] + (c_[1] - O[1]) * ex[1] + (c_[2] - O[2]) * ex[2] + other["d"]
                return dist, (sgn * ex[0], sgn * ex[1], sgn * ex[2])
        dist, n = geometry(centre[0], centre[1])
        if dist >= x1:
            return 0.0, u[0], u[1], sheared[0], sheared[1]
        ia, ib = A["head"] if live[0] else None, B["head"] if live[1] else None
        va = V[ia] if ia is not None else rel_velocity_at(fa, centre[1])
        vb = V[ib] if ib is not None else rel_velocity_at(fb, centre[0])
        vr = (va[0] - vb[0], va[1] - vb[1], va[2] - vb[2])
        rate = vr[0] * n[0] + vr[1] * n[1] + vr[2] * n[2]
        fn = impact(dist, rate, x1, k, e, c, d)
        order = sorted((s for s in (0, 1) if live[s] and recs[s]["pb"] > 0.0), key=lambda s: recs[s]["pb"])
        for s in order:
            rec, axis = recs[s], frames[s][1]
            if fn <= rec["pb"] or u[s] >= rec["stroke"]:
                continue
            cos = (-1.0 if s == 0 else 1.0) * (n[0] * axis[0] + n[1] * axis[1] + n[2] * axis[2])
            pen_y = (rec["pb"] / k) ** (1.0 / e)
            du = ((x1 - dist) - pen_y) / max(cos, 1e-3)
            u_new = min(u[s] + max(du, 0.0), rec["stroke"])
            shift = u_new - u[s]
            c_ = centre[s]
            centre[s] = (c_[0] - shift * axis[0], c_[1] - shift * axis[1], c_[2] - shift * axis[2])
            u[s] = u_new
            dist, n = geometry(centre[0], centre[1])
            if u_new < rec["stroke"]:
                fn = rec["pb"]
            elif rec["shears"]:
                sheared[s] = 1.0
                fn = 0.0
            else:
                rate = vr[0] * n[0] + vr[1] * n[1] + vr[2] * n[2]
                fn = impact(dist, rate, x1, k, e, c, d) if dist < x1 else 0.0
            break
        if fn <= 0.0:
            return 0.0, u[0], u[1], sheared[0], sheared[1]
        f = (fn * n[0], fn * n[1], fn * n[2])
        for s, idx, sg in ((0, ia, 1.0), (1, ib, -1.0)):
            if idx is None:
                continue
            ax = frames[s][1]
            pts.shift_arm(idx, (-u[s] * ax[0], -u[s] * ax[1], -u[s] * ax[2]))
            a = F[idx]
            g = (sg * f[0], sg * f[1], sg * f[2])
            F[idx] = g if a is None else (a[0] + g[0], a[1] + g[1], a[2] + g[2])
        if ia is None or ib is None:
            s_on = 0 if ia is not None else 1
            other = recs[1 - s_on]
            if other["body"]:
                O = frames[1 - s_on][0]
                cp = centre[s_on]
                g = (f[0], f[1], f[2]) if s_on == 1 else (-f[0], -f[1], -f[2])
                extra.append((other["o"], (cp[0] - O[0], cp[1] - O[1], cp[2] - O[2]), g))
        acc[0] += fn
        acc[1] += f[0]
        acc[2] += f[1]
        acc[3] += f[2]
        return fn, u[0], u[1], sheared[0], sheared[1]

    def next_state(self, out):
        nq, ks = len(QUANTITIES), len(STATE)
        vals = []
        for j in range(self.n):
            base = self.nv + nq * j + (nq - ks)
            vals += out[base: base + ks]
        return vals


def rel_velocity_at(fo, p):
    """Velocity of the point of an end's frame fo at world point p (the end moving rigidly with its frame)."""
    if p is None:
        return ZERO
    O, VO, w = fo[0], fo[4], fo[5]
    dx, dy, dz = p[0] - O[0], p[1] - O[1], p[2] - O[2]
    return (VO[0] + w[1] * dz - w[2] * dy, VO[1] + w[2] * dx - w[0] * dz, VO[2] + w[0] * dy - w[1] * dx)


def _apart(A, B, fa, fb):
    """A cheap bound (coupled interfaces): True while no feature of either end can reach the other. A point of an
    end lies at x <= 0 of its frame, |y| <= hw, 0 <= z <= the face top; its x in the other end's frame is then at
    least s_o - hw |y . x'| - z_top |z . x'| (s_o: the origin's), and the other end's features lie at x' <= 0."""
    for fo, rec, ft in ((fa, A, fb), (fb, B, fa)):
        O, ey, ez = fo[0], fo[2], fo[3]
        Ot, xt = ft[0], ft[1]
        s_o = (O[0] - Ot[0]) * xt[0] + (O[1] - Ot[1]) * xt[1] + (O[2] - Ot[2]) * xt[2]
        reach = rec["hw"] * abs(ey[0] * xt[0] + ey[1] * xt[1] + ey[2] * xt[2]) + \
            max(rec["fhi"], 0.0) * abs(ez[0] * xt[0] + ez[1] * xt[1] + ez[2] * xt[2])
        if s_o - reach < 0.02:
            return False
    return True
