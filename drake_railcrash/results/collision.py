"""The results of a collision run (model/collision.py): per vehicle, per end, per interface and per wheelset, the
override metrics and 49 CFR 238.707 checks (results/override.py), the energy per vehicle and per force system,
summary.json and the channels a test is compared with (issue 16; docs/collisions.md).

Everything is SI here; `collision_summary` converts once to the US customary keys of summary.json. Kinematics are
taken from the state log, vectorised over the samples: a vehicle's CG at its body link origin; acceleration by
differentiating the logged velocity, expressed in the vehicle's own frame (x toward its front end); an end's
underframe front centre from the body pose, the end plate's travel and the end's profile (config.collision); a
wheel's rise from its truck's pose. Crush of an end is its end plate's travel into the body (the structural crush);
the colliding coupler's push-back is reported apart.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from drake_railcrash import units as u
from drake_railcrash.config.collision import coupler_strut
from drake_railcrash.io.channels import Channel, channel_code, coupler_code, crush_code, to_iso_sign
from drake_railcrash.model.kinematics import rotations
from drake_railcrash.processing.cfc import cfc_filter
from drake_railcrash.processing.metrics import work_integral
from drake_railcrash.results.en15227 import check_en15227
from drake_railcrash.results.override import InterfaceOverride, WheelsetRise, check_238_707, sawtooth
from drake_railcrash.sim.energy import energy_balance

SAWTOOTH_THRESHOLD = 6.0 * u.IN      # a coupled joint offset this far has buckled (assumed; docs/collisions.md)
COLLISION_END_FORCE = 1.0e3          # N: the colliding interface is in contact above this


@dataclass
class VehicleResult:
    name: str
    role: str
    consist: str
    index: int
    mass: float
    a: np.ndarray                # (n, 3) m/s^2 in the vehicle frame
    v: np.ndarray                # (n, 3) world
    d: np.ndarray                # (n, 3) world displacement of the CG
    pitch: np.ndarray            # (n,) rad, front end up
    ke: np.ndarray               # (n,) J, every body of the vehicle
    yaw: np.ndarray = None       # (n,) rad about the world z from the rest heading

    @property
    def position(self):
        return self.index


@dataclass
class EndResult:
    name: str
    vehicle: str
    side: str
    crush: np.ndarray            # (n,) m
    force: np.ndarray            # (n,) N, compression +
    occupied_volume: float | None

    @property
    def energy(self):
        return work_integral(self.force, self.crush)


@dataclass
class CollisionResults:
    t: np.ndarray
    vehicles: list
    ends: list
    interfaces: list             # (InterfaceInfo, InterfaceOverride, diagnostics dict of arrays)
    wheelsets: list              # WheelsetRise
    couplers: dict
    energy: dict
    run: object
    derailed: dict
    extra: dict = field(default_factory=dict)
    kind: str = "collision"

    @property
    def cars(self):
        return self.vehicles

    @property
    def spring_forces(self):
        """(n_ends, n) end forces: what a recording colours the ends' crush zones by."""
        return np.array([e.force for e in self.ends])

    def end(self, name):
        return next(e for e in self.ends if e.name == name)


def _body_pose(X, nq, body):
    qs = body.floating_positions_start()
    return rotations(X[qs:qs + 4].T), X[qs + 4:qs + 7].T, body.floating_velocities_start_in_v() + nq


def _rel(plant, ctx, body, frame):
    return plant.CalcRelativeTransform(ctx, body.body_frame(), frame)


def process_collision(run, energy=None):
    """CollisionResults of a collision RunLog (energy: its sim.energy.energy_balance, computed if not given)."""
    m = run.model
    plant = m.plant
    nq = plant.num_positions()
    t, X = run.t, run.x
    ctx = plant.CreateDefaultContext()
    inertia = {b.index(): M for b, M in m.inertias}
    vehicles, poses = [], {}
    for v in m.vehicles:
        R, p, vs = _body_pose(X, nq, v.body)
        vel = X[vs + 3:vs + 6].T
        om = X[vs:vs + 3].T
        acc = np.einsum("nji,nj->ni", R, np.gradient(vel, t, axis=0))
        pitch = np.arcsin(np.clip(R[:, 2, 0], -1.0, 1.0))
        yaw = np.arctan2(R[:, 1, 0], R[:, 0, 0])
        yaw = np.unwrap(yaw) - yaw[0]
        poses[v.name] = (R, p, vel, om)
        ke = _vehicle_ke(plant, ctx, v, X, nq, inertia, R, vel, om)
        vehicles.append(VehicleResult(v.name, v.params.role, v.consist, v.index, v.mass, acc, vel, p - p[0], pitch,
                                      ke, yaw))
    es = run.diagnostics["end_structures"]
    ends = [EndResult(e.name, e.vehicle, e.side, es[f"{e.name}.crush_m"], es[f"{e.name}.force_N"],
                      e.params.occupied_volume_crush) for e in m.ends]
    underframe = {e.name: _underframe(plant, ctx, m, e, X, poses) for e in m.ends}
    it = run.diagnostics["interfaces"]
    interfaces = []
    for info in m.interfaces:
        ea = next(e for e in m.ends if e.name == info.end_a)
        za, ta = underframe[info.end_a]
        if info.end_b == "wall":
            zb, tb, rb = np.zeros_like(za), np.zeros_like(ta), 0.0
        else:
            eb = next(e for e in m.ends if e.name == info.end_b)
            zb, tb = underframe[info.end_b]
            rb = eb.params.underframe_radius
        ov = InterfaceOverride(info.name, info.kind, za - zb, ta, tb, ea.params.underframe_radius + rb if rb else 0.0)
        diag = {q: it[f"{info.name}.{q}"] for q in ("force_N", "fx_N", "fy_N", "fz_N", "interlock_N", "engaged",
                                                     "head_force_N", "pushback_a_m", "pushback_b_m", "mode")}
        interfaces.append((info, ov, diag))
    wheelsets, derailed = _wheels(plant, ctx, m, X, nq, run.diagnostics["wheel_rail"])
    couplers = {}
    if "coupler" in run.diagnostics:
        co = run.diagnostics["coupler"]
        couplers = {"force": co.stack("force_N"), "travel": co.stack("travel_m"),
                    "lateral_offset": co.stack("lateral_offset_m"), "vertical_offset": co.stack("vertical_offset_m")}
        if "joint1.pushback_a_m" in co:
            couplers["pushback"] = co.stack("pushback_a_m") + co.stack("pushback_b_m")
    return CollisionResults(t=t, vehicles=vehicles, ends=ends, interfaces=interfaces, wheelsets=wheelsets,
                            couplers=couplers, energy=energy if energy is not None else energy_balance(run), run=run,
                            derailed=derailed)


def _vehicle_ke(plant, ctx, v, X, nq, inertia, R, vel, om):
    """(n,) kinetic energy of every body of a vehicle: 1/2 m |v_cm|^2 + 1/2 w . I_W w (the bodies' centres of mass
    are their link origins in the packaged models; a body welded or sliding on the car body moves with its
    rotation plus its joint's rate)."""
    ke = np.zeros(len(vel))
    for i in plant.GetBodyIndices(v.instance):
        body = plant.get_body(i)
        M = inertia.get(i, body.default_spatial_inertia())
        m_b = M.get_mass()
        I_B = M.CalcRotationalInertia().CopyToFullMatrix3()
        if body.is_floating_base_body():
            Rb, _, vs = _body_pose(X, nq, body)
            vb, wb = X[vs + 3:vs + 6].T, X[vs:vs + 3].T
        else:
            r = _rel(plant, ctx, v.body, body.body_frame()).translation()
            Rb, wb = R, om
            vb = vel + np.cross(om, np.einsum("nij,j->ni", R, r))
            j = _slide_of(plant, body)
            if j is not None:
                ax = np.einsum("nij,j->ni", R, _rel(plant, ctx, v.body, j.frame_on_parent()).rotation().multiply(
                    j.translation_axis()))
                vb = vb + ax * X[nq + j.velocity_start()][:, None] + np.cross(om, ax * X[j.position_start()][:, None])
        Iw = np.einsum("nij,jk,nlk->nil", Rb, I_B, Rb)
        ke += 0.5 * m_b * np.einsum("ni,ni->n", vb, vb) + 0.5 * np.einsum("ni,nij,nj->n", wb, Iw, wb)
    return ke


def _slide_of(plant, body):
    for i in plant.GetJointIndices(body.model_instance()):
        j = plant.get_joint(i)
        if j.child_body().index() == body.index() and j.type_name() == "prismatic":
            return j
    return None


def _underframe(plant, ctx, m, end, X, poses):
    """(z (n,) world height of the end's underframe front centre, the end's nose-up tilt (n,) rad)."""
    v = next(v for v in m.vehicles if v.name == end.vehicle)
    R, p, _, _ = poses[v.name]
    face = plant.GetFrameByName(f"end_{end.side}_face", v.instance)
    r = _rel(plant, ctx, v.body, face).translation()
    s = X[end.joint.position_start()]
    ep = end.params
    off = _offset_of(m, end)
    local = np.array([-end.sign * ep.underframe_radius, end.sign * off[0], ep.underframe_height + off[1]])
    pts = r[None, :] + np.outer(s, [1.0, 0.0, 0.0]) + local[None, :]
    z = np.einsum("nij,nj->ni", R, pts)[:, 2] + p[:, 2]
    tilt = end.sign * np.arcsin(np.clip(R[:, 2, 0], -1.0, 1.0))
    return z, tilt


def _offset_of(m, end):
    """The 238.707 perturbation (dy, dz) of an end's features (model/collision.py puts it on the lead end and on the
    front end of the second vehicle of the moving consist)."""
    cp = m.collision
    lead = m.vehicles[0].name
    if end.name == f"{lead}.front":
        return cp.lead_offset
    moving = [v for v in m.vehicles if v.consist == "moving"]
    if len(moving) > 1 and end.name == f"{moving[1].name}.front":
        return cp.connected_offset
    return (0.0, 0.0)


def _wheels(plant, ctx, m, X, nq, wr):
    """Wheelset rises and, per vehicle, whether it derailed (a wheel risen past the flange height, or shifted off
    its rail past the flange clearance plus the flange height)."""
    cp = m.collision
    clear = m.params.wheel_rail.flange_clearance
    out, derailed = [], {}
    for v in m.vehicles:
        bad = False
        for t in ("truck_front", "truck_rear"):
            truck = plant.GetBodyByName(t, v.instance)
            R, p, _ = _body_pose(X, nq, truck)
            for axle in ("lead", "trail"):
                rises = []
                for side in ("left", "right"):
                    r = _rel(plant, ctx, truck, plant.GetFrameByName(f"{t}_wheel_{axle}_{side}", v.instance)
                             ).translation()
                    z = np.einsum("nij,j->ni", R, r)[:, 2] + p[:, 2]
                    rises.append(z - z[0])
                    dy = wr[f"{v.name}_{t}_{axle}_{side}.lateral_offset_m"]
                    bad = bad or bool(np.max(np.abs(dy)) > clear + cp.flange_height)
                rise = np.maximum(rises[0], rises[1])
                bad = bad or bool(rise.max() > cp.flange_height)
                out.append(WheelsetRise(f"{v.name}_{t}_{axle}", v.name, rise))
        derailed[v.name] = bad
    return out, derailed


def _sawtooth(res, coupled, consist):
    """`override.sawtooth` of one consist's coupled joints ("A" moving, "B" standing), from its colliding end."""
    joints = [j for j, (info, _, _) in enumerate(coupled) if info.end_a.startswith(consist)]
    if not joints:
        return {"buckled_joints": [], "sawtooth_run": 0, "pattern": "", "peak_offsets_in": []}
    return sawtooth(res.couplers["lateral_offset"][joints], SAWTOOTH_THRESHOLD)


# ---- summary.json ----------------------------------------------------------------------------------------------


def collision_summary(res, wall_time_s=None):
    """summary.json of a collision run (US customary keys)."""
    m = res.run.model
    cp = m.collision
    sc = m.scenario
    t = res.t
    dt = float(np.median(np.diff(t)))
    ke0 = float(res.energy["ke0"])
    colliding_info, colliding, cdiag = res.interfaces[0]
    in_contact = np.flatnonzero(cdiag["force_N"] > COLLISION_END_FORCE)
    first = [i for i in res.interfaces[1:] if i[0].end_a.startswith(m.vehicles[0].name) or
             i[0].end_b.startswith(m.vehicles[0].name)]
    lead = res.end(f"{m.vehicles[0].name}.front")
    other = res.end(colliding_info.end_b) if colliding_info.end_b != "wall" else None
    vehicles = []
    for v in res.vehicles:
        ax60 = cfc_filter(v.a[:, 0], dt, 60)
        sign = 1.0 if v.consist == "moving" else -1.0
        crush_e = sum(e.energy for e in res.ends if e.vehicle == v.name)
        vehicles.append({
            "name": v.name, "role": v.role, "consist": v.consist, "mass_lbm": v.mass / u.LBM,
            "peak_accel_g": float(np.max(np.abs(ax60)) / u.G0),
            "peak_decel_g": float(-ax60.min() / u.G0) if sign > 0 else float(ax60.max() / u.G0),
            "max_pitch_deg": float(np.degrees(np.max(np.abs(v.pitch)))),
            "max_cg_rise_in": float(v.d[:, 2].max() / u.IN),
            "max_lateral_ft": float(np.max(np.abs(v.d[:, 1])) / u.FT),
            "max_yaw_deg": float(np.degrees(v.yaw[np.argmax(np.abs(v.yaw))])),
            "initial_speed_mph": float(sign * v.v[0, 0] / u.MPH), "final_speed_mph": float(sign * v.v[-1, 0] / u.MPH),
            "kinetic_energy_initial_ftlbf": float(v.ke[0] / u.FTLBF),
            "kinetic_energy_final_ftlbf": float(v.ke[-1] / u.FTLBF),
            "crush_energy_ftlbf": float(crush_e / u.FTLBF), "derailed": bool(res.derailed[v.name]),
        })
    ends = []
    for e in res.ends:
        row = {"name": e.name, "max_crush_ft": float(e.crush.max() / u.FT), "final_crush_ft": float(e.crush[-1] / u.FT),
               "peak_force_lbf": float(e.force.max() / u.LBF), "energy_ftlbf": float(e.energy / u.FTLBF)}
        if e.occupied_volume is not None:
            row["occupied_volume_crush_ft"] = e.occupied_volume / u.FT
            row["occupied_volume_margin_ft"] = float((e.occupied_volume - e.crush.max()) / u.FT)
            row["occupied_volume_intact"] = bool(e.crush.max() <= e.occupied_volume)
        ends.append(row)
    interfaces = []
    for info, ov, diag in res.interfaces:
        crush = res.end(info.end_a).crush.max() + (res.end(info.end_b).crush.max() if info.end_b != "wall" else 0.0)
        on = diag["force_N"] > COLLISION_END_FORCE
        row = {"name": info.name, "kind": info.kind, "end_a": info.end_a, "end_b": info.end_b,
               "max_force_lbf": float(diag["force_N"].max() / u.LBF), "crush_ft": float(crush / u.FT),
               "max_vertical_force_lbf": float(np.max(np.abs(diag["fz_N"])) / u.LBF),
               "max_interlock_force_lbf": float(np.max(np.abs(diag["interlock_N"])) / u.LBF),
               "anticlimbers_engaged_fraction": float(diag["engaged"][on].mean()) if on.any() else 0.0,
               "max_pushback_ft": float(max(diag["pushback_a_m"].max(), diag["pushback_b_m"].max()) / u.FT)}
        row.update(ov.summary())
        interfaces.append(row)
    coupled = [i for i in res.interfaces if i[0].kind == "coupled"]
    joints = []
    if res.couplers:
        for j, (info, _, _) in enumerate(coupled):
            off = res.couplers["lateral_offset"][j]
            joints.append({"joint": info.name, "max_force_lbf": float(res.couplers["force"][j].max() / u.LBF),
                           "max_lateral_offset_in": float(np.max(np.abs(off)) / u.IN),
                           "final_lateral_offset_in": float(off[-1] / u.IN),
                           "max_pushback_ft": float(res.couplers["pushback"][j].max() / u.FT)
                           if "pushback" in res.couplers else 0.0})
    saw, saw_standing = (_sawtooth(res, coupled, consist) for consist in ("A", "B"))
    first_wheels = [w for w in res.wheelsets if w.vehicle == m.vehicles[0].name]
    connected = next((ov for info, ov, _ in coupled if info.end_a.startswith("A1.")), None)
    checks = check_238_707(colliding, connected, first_wheels, cp.override_limit, cp.wheel_rise_limit)
    strut = 0.0 if cp.wall else coupler_strut(cp.moving[0].front, cp.standing[0].front)
    warnings = []
    if strut > 0.0:
        warnings.append(f"the colliding coupler heads ({cp.moving[0].front.kind} against {cp.standing[0].front.kind}),"
                        f" pushed back as far as they go, hold the underframes {strut / u.FT:.3g} ft apart: the "
                        "couplers carry the collision as a solid strut and the anticlimbers cannot engage "
                        "(config.collision.coupler_strut; lengthen a pushback_stroke_ft or let a coupler shear)")
    work = {k: float(-w[-1] / ke0) for k, w in res.energy["work_by_system"].items()}
    ke_end = float(res.energy["kinetic"][-1])
    dpe = float(res.energy["potential"][-1] - res.energy["potential"][0])
    crush_total = sum(e.energy for e in res.ends)
    s = {
        "scenario": sc.name, "kind": "collision", "moving": list(sc.collision.moving),
        "standing": list(sc.collision.standing), "moving_speed_mph": sc.collision.moving_speed_mph,
        "standing_speed_mph": sc.collision.standing_speed_mph,
        "closing_speed_mph": sc.collision.moving_speed_mph + sc.collision.standing_speed_mph,
        "lead_offset_in": [cp.lead_offset[0] / u.IN, cp.lead_offset[1] / u.IN],
        "connected_offset_in": [cp.connected_offset[0] / u.IN, cp.connected_offset[1] / u.IN],
        "moving_mass_lbm": sum(v.mass for v in res.vehicles if v.consist == "moving") / u.LBM,
        "standing_mass_lbm": sum(v.mass for v in res.vehicles if v.consist == "standing") / u.LBM,
        "kinetic_energy_ftlbf": ke0 / u.FTLBF,
        "final_kinetic_energy_ftlbf": ke_end / u.FTLBF,
        "lead_crush_ft": float(lead.crush.max() / u.FT), "lead_crush_m": float(lead.crush.max()),
        "struck_end_crush_ft": float(other.crush.max() / u.FT) if other is not None else 0.0,
        "total_crush_ft": float(sum(e.crush.max() for e in res.ends) / u.FT),
        "interfaces_crushed": int(sum(1 for r in interfaces if r["crush_ft"] >= 0.5)),
        "lead_pushback_ft": float(cdiag["pushback_a_m"].max() / u.FT),
        "peak_interface_force_lbf": float(cdiag["force_N"].max() / u.LBF),
        "impact_end_s": float(t[in_contact[-1]]) if in_contact.size else None,
        "override": bool(colliding.overridden), "climber": colliding.climber,
        "underframe_elevation_change_in": colliding.max_elevation_change / u.IN,
        "climb_angle_deg": float(np.degrees(np.max(np.abs(res.vehicles[0].pitch)))),
        "lead_wheel_rise_in": checks["wheel_rise_in"],
        "first_interface_override": bool(first[0][1].overridden) if first else False,
        "fra_238_707": checks,
        "sawtooth": saw, "sawtooth_standing": saw_standing,
        "derailed": [n for n, d in res.derailed.items() if d],
        "energy_balance_max_drift": float(np.max(np.abs(res.energy["drift"]))),
        "energy_balance_final": float(res.energy["drift"][-1]),
        "energy_dissipated_fraction": float((ke0 - ke_end - dpe) / ke0),
        "crush_energy_fraction": float(crush_total / ke0),
        "work_fraction_by_system": work,
        "wall_time_s": float(wall_time_s if wall_time_s is not None else res.run.wall_time_s),
        "vehicles": vehicles, "ends": ends, "interfaces": interfaces, "couplers": joints,
        "wheelsets": [{"name": w.name, "max_rise_in": w.max_rise / u.IN} for w in res.wheelsets],
        "colliding_coupler_strut_ft": strut / u.FT,
        "warnings": warnings,
    }
    if sc.collision.en15227_checks:
        t0 = float(t[in_contact[0]]) if in_contact.size else float(t[0])
        t1 = float(t[in_contact[-1]]) if in_contact.size else float(t[-1])
        s["en_15227"] = check_en15227([(v.name, t, v.v[:, 0]) for v in res.vehicles], t0, t1, ends, interfaces,
                                      sc.collision.mean_deceleration_limit_g * u.G0)
    return s


def format_collision_summary(s, si=False):
    """A printable table of a collision run's main results (US customary; SI with si=True)."""
    def val(v, unit, fac, si_unit):
        return f"{v * fac:.4g} {si_unit}" if si else f"{v:.4g} {unit}"
    c = s["fra_238_707"]
    lines = [f"  {s['scenario']}: {' + '.join(s['moving'])} at {s['moving_speed_mph']:g} mph into "
             f"{' + '.join(s['standing'])}" + (f" at {s['standing_speed_mph']:g} mph" if s['standing_speed_mph']
                                               else " (standing)"),
             f"  kinetic energy                  {val(s['kinetic_energy_ftlbf'], 'ft-lbf', u.FTLBF, 'J')}",
             f"  lead end crush                  {val(s['lead_crush_ft'], 'ft', u.FT, 'm')}",
             f"  struck end crush                {val(s['struck_end_crush_ft'], 'ft', u.FT, 'm')}",
             f"  total crush, all ends           {val(s['total_crush_ft'], 'ft', u.FT, 'm')} "
             f"({s['interfaces_crushed']} interfaces with 0.5 ft or more)",
             f"  peak interface force            {val(s['peak_interface_force_lbf'], 'lbf', u.LBF, 'N')}",
             f"  override at the colliding ends  {'yes (' + s['climber'] + ' climbs)' if s['override'] else 'no'}; "
             f"underframe elevation change {val(s['underframe_elevation_change_in'], 'in', u.IN, 'm')}, "
             f"climb angle {s['climb_angle_deg']:.3g} deg",
             f"  49 CFR 238.707                  {'PASS' if c['pass'] else 'FAIL'}: elevation margin "
             f"{val(c['underframe_elevation_margin_in'], 'in', u.IN, 'm')}, wheel rise margin "
             f"{val(c['wheel_rise_margin_in'], 'in', u.IN, 'm')}",
             f"  saw-tooth joints (moving)       {s['sawtooth']['sawtooth_run']} (buckled: "
             f"{s['sawtooth']['buckled_joints']})",
             f"  derailed                        {', '.join(s['derailed']) or 'none'}",
             f"  energy balance drift            {100 * s['energy_balance_max_drift']:.2f} %",
             f"  wall time                       {s['wall_time_s']:.3g} s"]
    for r in s["interfaces"]:
        lines.append(f"  {r['name']:8s} {r['kind']:9s} crush {val(r['crush_ft'], 'ft', u.FT, 'm'):>10s}, force "
                     f"{val(r['max_force_lbf'], 'lbf', u.LBF, 'N'):>12s}, elevation change "
                     f"{val(r['max_underframe_elevation_change_in'], 'in', u.IN, 'm'):>9s}"
                     f"{', OVERRIDE' if r['override'] else ''}")
    for v in s["vehicles"]:
        lines.append(f"  {v['name']:3s} {v['role']:12s} peak {v['peak_accel_g']:.3g} G, pitch {v['max_pitch_deg']:.2g} "
                     f"deg, crush energy {val(v['crush_energy_ftlbf'], 'ft-lbf', u.FTLBF, 'J')}"
                     f"{', derailed' if v['derailed'] else ''}")
    if "en_15227" in s:
        e = s["en_15227"]
        lines.append(f"  EN 15227 (based on)             {'PASS' if e['pass'] else 'FAIL'}: survival space "
                     f"{'intact' if e['survival_space_pass'] else 'CRUSHED'}, mean deceleration "
                     f"{e['max_mean_deceleration_g']:.3g} G ({e['max_mean_deceleration_vehicle']}; assumed limit "
                     f"{e['mean_deceleration_limit_g']:.3g} G), override "
                     f"{', '.join(e['overridden_interfaces']) or 'none'}")
    for w in s.get("warnings", []):
        lines.append(f"  WARNING: {w}")
    return "\n".join(lines)


# ---- channels (ISO-MME, time_histories.csv) -------------------------------------------------------------------


def collision_channels(res):
    """The run's time histories as ISO-MME channels: every vehicle (test objects 1..9 in order, the moving consist
    first) CG acceleration, velocity and displacement, and each vehicle's front end crush; coupler forces of the
    moving consist (ISO sign convention: X forward of each vehicle, Y right, Z down)."""
    t = res.t
    dt = float(np.median(np.diff(t)))
    t0 = float(t[0])
    out = []
    for k, v in enumerate(res.vehicles[:9]):
        pos = k + 1
        sign = 1.0 if v.consist == "moving" else -1.0
        for i, d in enumerate("XYZ"):
            out.append(Channel(channel_code(pos, dimension="AC", direction=d), f"{v.name} CG acceleration {d}", "g",
                               t0, dt, to_iso_sign(d, v.a[:, i])))
        out.append(Channel(channel_code(pos, dimension="AC", direction="X", filter_letter="D"),
                           f"{v.name} CG acceleration X CFC60", "g", t0, dt, cfc_filter(v.a[:, 0], dt, 60)))
        vl = v.v * np.array([sign, sign, 1.0])
        dl = v.d * np.array([sign, sign, 1.0])
        for i, d in enumerate("XYZ"):
            out.append(Channel(channel_code(pos, dimension="VE", direction=d), f"{v.name} CG velocity {d}", "m/s", t0,
                               dt, to_iso_sign(d, vl[:, i])))
            out.append(Channel(channel_code(pos, dimension="DS", direction=d), f"{v.name} CG displacement {d}", "m",
                               t0, dt, to_iso_sign(d, dl[:, i])))
        out.append(Channel(crush_code(pos), f"{v.name} front end crush", "m", t0, dt,
                           res.end(f"{v.name}.front").crush))
    coupled = [i for i in res.interfaces if i[0].kind == "coupled"]
    if res.couplers:
        for j, (info, _, _) in enumerate(coupled):
            pos = next(k + 1 for k, v in enumerate(res.vehicles) if info.end_a.startswith(v.name + "."))
            if pos > 9:
                continue
            out.append(Channel(coupler_code(pos, "RE", "FO", "X"), f"coupler {info.name} force (compression +)", "N",
                               t0, dt, res.couplers["force"][j]))
    return out


def collision_station_acceleration(res, position, x_m, height_m=None):
    """Acceleration (n, 3), m/s^2, in vehicle `position`'s frame (1-based, collision_channels' order; x forward,
    z up) at the point x_m forward of its CG, on the body's axis or (height_m) that height above the top of rail at
    rest: the rigid body's a + alpha x r + omega x (omega x r), as results.channels.station_acceleration for the
    wall model's cars."""
    m = res.run.model
    if not 1 <= position <= len(m.vehicles):
        raise ValueError(f"vehicle position {position} outside 1..{len(m.vehicles)}")
    X, t = res.run.x, res.run.t
    R, p, vs = _body_pose(X, m.plant.num_positions(), m.vehicles[position - 1].body)
    w, v = X[vs:vs + 3].T, X[vs + 3:vs + 6].T
    r = np.array([x_m, 0.0, 0.0 if height_m is None else height_m - p[0, 2]])
    vp = v + np.cross(w, np.einsum("nij,j->ni", R, r))
    return np.einsum("nji,nj->ni", R, np.gradient(vp, t, axis=0))


def collision_iso_info(res):
    m = res.run.model
    vs = res.vehicles[:9]
    return {"title": f"drake_railcrash simulation: {m.scenario.name}", "laboratory": "drake_railcrash",
            "test_type": "rail vehicle collision (simulation)", "n_test_objects": len(vs),
            "impact_speed": float(abs(res.vehicles[0].v[0, 0])), "masses": [float(v.mass) for v in vs],
            "names": [f"{v.name} {v.role}" for v in vs]}


def collision_derived(res):
    """{column: array} of the model's own quantities (SI) for derived.csv."""
    cols = {"time_s": res.t}
    for e in res.ends:
        cols[f"{e.name}_crush_m"] = e.crush
        cols[f"{e.name}_force_N"] = e.force
    for info, ov, diag in res.interfaces:
        cols[f"{info.name}_force_N"] = diag["force_N"]
        cols[f"{info.name}_vertical_force_N"] = diag["fz_N"]
        cols[f"{info.name}_underframe_elevation_change_m"] = ov.elevation_change
    for v in res.vehicles:
        cols[f"{v.name}_cg_z_m"] = v.d[:, 2]
        cols[f"{v.name}_pitch_rad"] = v.pitch
        cols[f"{v.name}_kinetic_energy_J"] = v.ke
    for w in res.wheelsets:
        cols[f"{w.name}_wheel_rise_m"] = w.rise
    cols["energy_balance_drift"] = res.energy["drift"]
    return cols
