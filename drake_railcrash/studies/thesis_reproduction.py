"""The thesis reproduced point by point: every quantitative result Severson gives for the ADAMS model and for the
full-scale tests (Tables 4-1 and 4-2, Figures 4-1 to 4-3, the statements of Sections 4.1 to 4.5, Chapter 5's
single-car results, Chapter 6's two-car results and Section 6.1's perturbations), this model beside it, the
difference, the bound it is checked against and, where the two disagree, the cause.

`measure(jobs)` runs every scenario and named study case the rows need (the studies' own definitions, so the numbers
are those of `railcrash study NAME`); `evaluate(measurements)` gives each row's value and verdict; `markdown(...)`
the page `docs/thesis_reproduction.md` (written by `benchmarks/thesis_tables.py`).

A row's bound is either the thesis's own statement read at its precision ("about 2.8 million" within 15%, "within
1%", Table 4-2 within 1.5 points), or, for a row marked `differs`, the band in which this model is known to sit for
the stated cause: the test then fails if the disagreement changes, so the page cannot silently go stale.
"""
from __future__ import annotations

import math
import sys
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from multiprocessing import get_context
from typing import Callable

import numpy as np

INF = math.inf

# ----------------------------------------------------------------------------- what is run

RUNS = {
    "single": ("single-car", {}),
    "single_face": ("single-car", {"front_face.enabled": True}),
    "single_face_shake": ("single-car", {"front_face.enabled": True, "car.body_cg_shift_in": 3.84,
                                         **{f"car.body_{a}_inertia_scale": 1.5 for a in ("roll", "pitch", "yaw")}}),
    "single_fe": ("single-car", {"crush.draft_sill": "crush_fe_pretest.csv", "crush.side_sill_scale": 0.0,
                                 "crush.roof_sill_scale": 0.0}),
    "two": ("two-car", {}),
    "two_1s": ("two-car", {"simulation.duration_s": 1.0}),
    "two_lateral_0.25": ("two-car", {"impact.sphere_lateral_ft": 0.25, "simulation.duration_s": 0.8}),
    "two_lateral_0.5": ("two-car", {"impact.sphere_lateral_ft": 0.5, "simulation.duration_s": 0.8}),
    "two_vertical_0.05": ("two-car", {"perturbation.vertical_force_factor": 0.05}),
    "two_vertical_0.075": ("two-car", {"perturbation.vertical_force_factor": 0.075}),
}
STUDIES = ("impact-k", "impact-c", "impact-m", "sphere-height", "springs", "velocity")
TABLE_4_2 = ((5.0, 6.204e4, 3.465e4, 0.4414), (15.0, 5.583e5, 5.073e5, 0.0914), (25.0, 1.551e6, 1.530e6, 0.0136),
             (35.1, 3.057e6, 3.064e6, -0.0023), (45.0, 5.025e6, 5.025e6, -0.0033), (55.0, 7.506e6, 7.506e6, -0.0032),
             (65.0, 1.048e7, 1.048e7, -0.0056))
FIG_4_1 = ((9.96e3, 8.83e3), (2.34e6, 2.39e6), (3.06e6, 3.10e6), (3.09e6, 3.13e6))     # (M*A, F on wall), ft-lb
FIG_4_2 = ((3.10e6, 3.15e6), (3.06e6, 3.10e6), (3.00e6, 3.03e6), (3.03e6, 3.08e6))
FIG_4_3 = ((3.03e6, 3.06e6), (3.06e6, 3.10e6), (3.09e6, 3.14e6))
KE_SINGLE = 3.06e6                     # Figures 4-1 to 4-3's 1/2 m v^2, ft-lb


def vertical_acceleration(res, car=0, after_s=0.15):
    """(dominant frequency Hz, half peak-to-peak G) of a car body's vertical acceleration (CFC 60) after `after_s`:
    the reading of Section 6.3.2 ("a sinusoidal pattern at about 6 Hertz with an amplitude of 2-3 Gs")."""
    from drake_railcrash import units as u
    from drake_railcrash.processing.cfc import cfc_filter

    t = res.t
    dt = float(t[1] - t[0])
    az = cfc_filter(res.cars[car].a[:, 2], dt, 60)
    x = az[t > after_s]
    x = x - x.mean()
    spectrum = np.abs(np.fft.rfft(x))
    f = np.fft.rfftfreq(x.size, dt)
    return float(f[1 + int(np.argmax(spectrum[1:]))]), float(np.ptp(x) / 2 / u.G0)


def run_scenario(base, overrides):
    """One scenario run: its summary (plain values, `cars`, `couplers`) and the vertical acceleration reading."""
    import os

    os.environ.setdefault("TQDM_DISABLE", "1")
    from drake_railcrash.config.scenario import load_scenario
    from drake_railcrash.model.builder import release_model
    from drake_railcrash.pipeline import run

    res, s = run(load_scenario(base, overrides))
    out = dict(s)
    out["vertical_accel"] = [vertical_acceleration(res, i) for i in range(len(res.cars))]
    model = res.run.model
    del res
    release_model(model)
    return out


def _study_case(name, index):
    from drake_railcrash.studies.named import case_runner, load_named_study

    study = load_named_study(name)
    case = study.cases()[index]
    return case_runner(study.runner_base, case.overrides, case.case_id, None)


def jobs_list():
    """[(key, function, args)]: every run the rows need; study cases keyed (study, case index)."""
    from drake_railcrash.studies.named import load_named_study

    out = [(name, run_scenario, spec) for name, spec in RUNS.items()]
    for name in STUDIES:
        for i, _ in enumerate(load_named_study(name).cases()):
            out.append(((name, i), _study_case, (name, i)))
    return out


def measure(jobs=1, progress=True):
    """Run everything: {run name: summary, study name: [case summaries in the study's order]}. jobs > 1: that many
    worker processes (spawned; each builds its own diagrams)."""
    todo = jobs_list()
    done = {}
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=len(todo), desc="thesis reproduction", unit="run", file=sys.stderr)
    if jobs <= 1:
        for key, fn, args in todo:
            done[key] = fn(*args)
            if bar:
                bar.update(1)
    else:
        with ProcessPoolExecutor(max_workers=jobs, mp_context=get_context("spawn")) as pool:
            futures = {pool.submit(fn, *args): key for key, fn, args in todo}
            for fut in as_completed(futures):
                done[futures[fut]] = fut.result()
                if bar:
                    bar.update(1)
    if bar:
        bar.close()
    m = {name: done[name] for name in RUNS}
    for name in STUDIES:
        m[name] = [done[k] for k in sorted((k for k in done if isinstance(k, tuple) and k[0] == name),
                                           key=lambda k: k[1])]
    return m


# ----------------------------------------------------------------------------- the rows


@dataclass(frozen=True)
class Bound:
    """lo <= value <= hi, or, with `ref`, |value - ref| <= tol (rel: tol x |ref|)."""
    lo: float = -INF
    hi: float = INF
    ref: float | None = None
    tol: float | None = None
    rel: bool = False

    def ok(self, v):
        if v is None or not math.isfinite(v):
            return False
        if self.ref is not None:
            return abs(v - self.ref) <= self.tol * (abs(self.ref) if self.rel else 1.0)
        return self.lo <= v <= self.hi

    def text(self, fmt):
        if self.ref is not None:
            return f"within {self.tol:.0%} of {fmt(self.ref)}" if self.rel else f"within {fmt(self.tol)} of {fmt(self.ref)}"
        if self.lo == -INF:
            return f"at most {fmt(self.hi)}"
        if self.hi == INF:
            return f"at least {fmt(self.lo)}"
        return f"{fmt(self.lo)} to {fmt(self.hi)}"


def within(ref, tol, rel=False):
    return Bound(ref=ref, tol=tol, rel=rel)


@dataclass(frozen=True)
class Row:
    key: str
    section: str
    quantity: str
    who: str                    # "model": the thesis's ADAMS model; "test": the full-scale test
    thesis: str                 # the thesis's statement, its words and number
    measure: Callable = field(repr=False)
    bound: Bound = Bound()
    unit: str = ""
    digits: int = 3
    source: str = ""            # what this model's value comes from (the run and the summary key)
    differs: str = ""           # empty: agrees; else the cause of the disagreement


def _cars(m, run, car, key):
    return m[run]["cars"][car][key]


def _rows():
    R = []

    def add(*a, **k):
        R.append(Row(*a, **k))

    # 4.1, Table 4-1, Figures 4-1 to 4-3: energy absorbed, int F d(spring crush) to maximum crush
    for study, fig, labels, title in (("impact-k", FIG_4_1, ("6e5", "6e6", "6e7", "6e8"), "k, lb/ft^1.2"),
                                      ("impact-c", FIG_4_2, ("2e3", "2e4", "2e5", "2e6"), "c, lb-s/ft"),
                                      ("impact-m", FIG_4_3, ("1000", "2252", "3000"), "m, lb")):
        figure = {"impact-k": "4-1", "impact-c": "4-2", "impact-m": "4-3"}[study]
        for i, ((ma, wall), lab) in enumerate(zip(fig, labels)):
            for what, val, key in (("M*A", ma, "crush_work_ma_ftlbf"), ("F on wall", wall, "crush_work_wall_ftlbf")):
                add(f"fig{figure}.case{i + 1}.{'ma' if what == 'M*A' else 'wall'}", f"4.1, Fig. {figure}",
                    f"energy absorbed, {what}, {title} = {lab}", "model", f"{val:.3g} ft-lb",
                    lambda m, s=study, i=i, k=key: m[s][i][k], within(val, 0.05 * KE_SINGLE), "ft-lb",
                    source=f"`railcrash study {study}` case {i + 1}, `{key}`")
    add("4.1.k1.penetration", "4.1", "sphere penetration at k = 6e5 lb/ft^1.2", "model",
        "\"penetrate one another by over 2 feet\"", lambda m: m["impact-k"][0]["max_penetration_ft"], Bound(lo=2.0),
        "ft", source="impact-k case 1, `max_penetration_ft`")
    add("4.1.crush_c_m", "4.1", "crush variation over the c and m cases, (max - min) / min", "model",
        "\"less than 7% variation\"",
        lambda m: _spread([r["max_crush_ft"] for r in m["impact-c"] + m["impact-m"]]), Bound(lo=0.0, hi=0.07),
        "", 3, source="impact-c and impact-m, `max_crush_ft`")
    add("4.1.crush_k", "4.1", "crush variation over the k cases, (max - min) / max", "model",
        "\"nearly 100% variation\"", lambda m: _spread([r["max_crush_ft"] for r in m["impact-k"]], of_max=True),
        Bound(lo=0.9, hi=1.0), "", 3, source="impact-k, `max_crush_ft`")

    # 4.2: sphere height
    add("4.2.rise_nominal", "4.2", "lead end rise, sphere at the coupler (3.725 ft)", "model",
        "\"raised by almost an inch\"", lambda m: m["sphere-height"][0]["front_end_rise_in"], Bound(hi=0.5), "in",
        source="sphere-height case 1, `front_end_rise_in`",
        differs="the wall force is level and 2.05 ft below the body CG, so it pitches the nose down (it dips 0.8 in); "
                "no wall geometry the listing supports gives +1 in without contradicting the +4 ft run "
                "(docs/thesis_corrections.md, item 2)")
    add("4.2.rise_plus4", "4.2", "lead end rise, sphere raised 4 ft", "model", "\"raised by nearly 10 inches\"",
        lambda m: m["sphere-height"][2]["front_end_rise_in"], within(10.0, 2.0), "in",
        source="sphere-height case 3, `front_end_rise_in`")
    add("4.2.rise_test", "4.2, 5.3.2", "lead end rise in the single-car test", "test",
        "\"rose about 6 inches\"", lambda m: m["single"]["front_end_rise_in"], Bound(hi=0.5), "in",
        source="single-car, `front_end_rise_in`",
        differs="the baseline has the thesis model's one contact at the coupler; the tests' rise came as the contact "
                "moved to the front face (`front_face.enabled`, next row)")
    add("4.2.rise_face", "4.2, 7.2", "lead end rise with coupler push-back and face contact", "test",
        "\"rose about 6 inches\"", lambda m: m["single_face"]["front_end_rise_in"], Bound(lo=6.0, hi=10.0), "in",
        source="single-car `--set front_face.enabled=true`, `front_end_rise_in`",
        differs="8.3 in: the sourced push-back force (350,000 lb, the draft sill's force past buckling) leaves the "
                "face carrying the plateau at 7.7 ft, 1.9 ft above the CG; 500,000 lb would give 7.3 in but is not "
                "sourced; the thesis model's CG and inertias are not the test car's (next row; "
                "docs/thesis_corrections.md, item 1)")
    add("4.2.rise_face_shake", "4.2, 3.2.4, 7.2", "lead end rise with face contact, the test car's measured CG and "
        "inertias", "test", "\"rose about 6 inches\"; the shake test: CG 69.7 to 76.7 in (model 69.36), roll, pitch "
        "and yaw inertias ~50% larger than the model's", lambda m: m["single_face_shake"]["front_end_rise_in"],
        Bound(lo=4.0, hi=8.0), "in",
        source="single-car `--set front_face.enabled=true car.body_cg_shift_in=3.84` and each "
               "`car.body_{roll,pitch,yaw}_inertia_scale=1.5`, `front_end_rise_in`",
        differs="the CG at the middle of the measured range (73.2 in); 7.7 in at 69.7 in, 6.7 in at 76.7 in "
                "(docs/thesis_corrections.md, item 1)")
    add("4.2.face_peak", "4.2, 5.3.2", "CFC 60 peak acceleration with face contact", "test",
        "about 38 G in the test (Figure 5-5); at most 40 G", lambda m: m["single_face"]["peak_accel_g"],
        Bound(hi=40.0), "G", source="single-car face on, `peak_accel_g`")

    # 4.3: springs
    add("4.3.1.strengthened", "4.3.1", "crush reduction with strengthened side sills", "model",
        "\"nearly a foot less crush\"",
        lambda m: m["springs"][0]["max_crush_ft"] - m["springs"][1]["max_crush_ft"], Bound(lo=0.55, hi=0.75), "ft",
        source="springs: baseline minus strengthened, `max_crush_ft`",
        differs="0.65 ft, as the energy requires: the plateau's work, about 500,000 lb over the 3.6 ft past the side "
                "sills' ramp, spread over a plateau 100,000 lb higher shortens the crush by 0.6 ft; a full foot "
                "needs a plateau near 260,000 lb (the thesis's figure 4-12, read by eye)")
    add("4.3.2.conventional", "4.3.2", "crush with the conventional (Calspan) curve", "model",
        "\"crushes just over 3 feet\"", lambda m: m["springs"][2]["max_crush_ft"], Bound(lo=3.0, hi=3.6), "ft",
        source="springs: conventional, `max_crush_ft`")
    add("4.3.2.underestimate", "4.5", "crush underestimated by the conventional curve, baseline / conventional - 1",
        "model", "\"underestimated the crush ... by roughly 60%\"",
        lambda m: m["springs"][0]["max_crush_ft"] / m["springs"][2]["max_crush_ft"] - 1, within(0.6, 0.15), "",
        source="springs: baseline and conventional, `max_crush_ft`")
    add("4.3.3.quasi_static", "4.3.3", "steady force of a bi-linear curve matching the test's crush", "model",
        "\"about 630,000 lb\"", lambda m: m["springs"][3]["quasi_static_steady_force_lbf"], Bound(lo=5.7e5, hi=6.2e5),
        "lb", source="springs: quasi-static (draft sill alone, rising to its steady force over 0.5 ft), "
                     "`quasi_static_steady_force_lbf`",
        differs="the thesis does not give the bi-linear's rise (0.5 ft assumed) or its target (this model's own "
                "5.22 ft): at the same energy F (crush - rise / 2), 630,000 lb is a rise of about 1.1 ft")

    # 4.4: velocity, Table 4-2
    for i, (v, ke, work, diff) in enumerate(TABLE_4_2):
        add(f"table4-2.{v:g}.ke", "4.4, Table 4-2", f"1/2 m v^2 at {v:g} mph", "model", f"{ke:.4g} ft-lb",
            lambda m, i=i: m["velocity"][i]["kinetic_energy_ftlbf"], within(ke, 0.01, True), "ft-lb", 4,
            source=f"velocity case {i + 1}, `kinetic_energy_ftlbf`")
        add(f"table4-2.{v:g}.check", "4.4, Table 4-2", f"% difference (1/2 m v^2 - int F dx) / 1/2 m v^2 at {v:g} mph",
            "model", f"{diff:.2%}", lambda m, i=i: m["velocity"][i]["energy_check_ma"], within(diff, 0.015), "%",
            source=f"velocity case {i + 1}, `energy_check_ma`")
    add("4.4.peak_15", "4.4", "peak force (m a, unfiltered) at 15 mph", "model",
        "\"maximum force of about 2.7 million pounds ... between 5 and 15 mph\"",
        lambda m: m["velocity"][1]["peak_force_ma_unfiltered_lbf"], within(2.7e6, 0.15, True), "lb",
        source="velocity case 2, `peak_force_ma_unfiltered_lbf`")
    add("4.4.peak_saturates", "4.4", "largest peak from 25 to 65 mph / peak at 15 mph", "model",
        "\"at higher speeds, there is not a significant increase in the peak force\"",
        lambda m: max(r["peak_force_ma_unfiltered_lbf"] for r in m["velocity"][2:])
        / m["velocity"][1]["peak_force_ma_unfiltered_lbf"], Bound(hi=1.15), "",
        source="velocity, `peak_force_ma_unfiltered_lbf`")
    add("4.4.crush_55", "4.5", "crush at 55 mph", "model",
        "\"for impact speeds about 50 mph and above, the total car crush would likely exceed 12 feet\"",
        lambda m: m["velocity"][5]["max_crush_ft"], Bound(lo=12.0), "ft", source="velocity case 6, `max_crush_ft`")
    add("4.4.crush_45", "4.5", "crush at 45 mph", "model", "below 12 ft (the model's valid range, 20 to 50 mph)",
        lambda m: m["velocity"][4]["max_crush_ft"], Bound(hi=12.0), "ft", source="velocity case 5, `max_crush_ft`")
    add("4.5.run_time", "4.5", "simulation time of one 0.5 s single-car run", "model",
        "\"each run took approximately a minute\" (ADAMS)", lambda m: m["single"]["wall_time_s"], Bound(hi=60.0), "s",
        source="single-car, `wall_time_s` (this machine, shared)")

    # Chapter 5: the single-car test
    add("5.2.ke", "5.2", "kinetic energy", "test", "\"approximately 3 million ft-lb\"",
        lambda m: m["single"]["kinetic_energy_ftlbf"], within(3.0e6, 0.05, True), "ft-lb",
        source="single-car, `kinetic_energy_ftlbf`")
    add("5.2.weight", "5.2", "total weight", "test", "\"approximately 75,000 lb\"",
        lambda m: m["single"]["total_mass_lbm"], within(7.5e4, 0.02, True), "lb", source="`total_mass_lbm`")
    add("5.3.1.max_crush", "5.3.1", "maximum crush", "test", "\"about 5.4 feet\"",
        lambda m: m["single"]["max_crush_ft"], within(5.4, 0.3), "ft", source="single-car, `max_crush_ft`")
    add("5.3.1.permanent", "5.3.1", "permanent crush", "test", "\"4.5 feet\"",
        lambda m: m["single"]["permanent_crush_ft"], Bound(lo=4.8, hi=5.4), "ft", source="`permanent_crush_ft`",
        differs="the car body's own elasticity (the test's ~4 in recovery, the windows popping 25-30 ft back) is not in "
                "the thesis model or this one: the crush springs recover 1 in")
    add("5.3.1.recovery_model", "5.3.1", "elastic recovery, model", "model", "\"approximately 1 inch\"",
        lambda m: m["single"]["elastic_recovery_cg_in"], within(1.0, 0.5), "in",
        source="`elastic_recovery_cg_in` (the CG's travel back from maximum, as the test was read)")
    add("5.3.1.recovery_test", "5.3.1", "elastic recovery, test", "test", "\"approximately 4 inches\"",
        lambda m: m["single"]["elastic_recovery_cg_in"], Bound(hi=2.0), "in", source="`elastic_recovery_cg_in`",
        differs="as the thesis model: no elastic car body")
    add("5.3.1.peak", "5.3.1, 5.3.2", "peak force m a (CFC 60)", "test",
        "\"about 2.8 million pounds\"; the model's peak \"somewhat less than that measured\"",
        lambda m: m["single"]["peak_force_ma_lbf"], Bound(lo=1.9e6, hi=2.8e6), "lb", source="`peak_force_ma_lbf`",
        differs="lower, as the thesis found for its model: the rigid body has no elastic ringing adding to the "
                "accelerometer's peak")
    add("5.3.1.steady", "5.3.1", "steady force m a (mean, 0.05 to 0.15 s)", "test",
        "\"approximately 600,000 pounds\"", lambda m: m["single"]["mean_force_ma_lbf"], within(6.0e5, 0.2, True),
        "lb", source="`mean_force_ma_lbf`")
    add("5.3.1.energy", "5.3.1", "energy check int m a d(crush) against 1/2 m v^2", "model",
        "\"for both the test and collision dynamics curves differed by 1%\"",
        lambda m: m["single"]["energy_check_ma"], within(0.0, 0.01), "%", source="`energy_check_ma`")
    add("5.3.1.fe_crush", "5.3.1", "crush with the pre-test finite element curve", "model",
        "\"underestimated the total crush\" (test 5.4 ft)", lambda m: m["single_fe"]["max_crush_ft"],
        Bound(lo=1.5, hi=4.0), "ft",
        source="single-car `--set crush.draft_sill=crush_fe_pretest.csv` (corner springs 0), `max_crush_ft`")
    add("5.3.2.steady_g", "5.3.2", "steady acceleration (mean force / weight)", "test",
        "\"between 6-7 Gs\"", lambda m: m["single"]["mean_force_ma_lbf"] / m["single"]["total_mass_lbm"],
        Bound(lo=5.5, hi=7.5), "G", source="`mean_force_ma_lbf` / `total_mass_lbm`")
    add("5.3.2.lateral", "5.3.2", "maximum lateral displacement of the lead end", "test", "\"approximately 1 foot\"",
        lambda m: m["single"]["max_lateral_ft"], Bound(hi=0.1), "ft", source="`max_lateral_ft`",
        differs="the baseline is symmetric: nothing in it moves the car laterally (the lateral_offset effect, "
                "`impact.contact_lateral_ft` and `impact.sphere_lateral_ft` do)")
    add("5.3.3.siv_commuter", "5.3.3", "secondary impact velocity, commuter seat (2 ft)", "test",
        "\"approximately 19 mph\"", lambda m: m["single"]["siv_commuter_mph"], within(19.0, 2.0), "mph",
        source="`siv_commuter_mph`")
    add("5.3.3.siv_intercity", "5.3.3", "secondary impact velocity, inter-city seat (2.5 ft)", "test",
        "\"approximately 22 mph\"", lambda m: m["single"]["siv_intercity_mph"], within(22.0, 2.0), "mph",
        source="`siv_intercity_mph`")
    add("5.3.1.duration", "5.3.1", "duration of the impact", "test", "\"approximately 0.3 seconds\"",
        lambda m: m["single"]["impact_end_s"], within(0.3, 0.06), "s", source="`impact_end_s` (last wall contact)")

    # 6.1: the pre-test perturbations of the two-car model
    add("6.1.lateral_0.25", "6.1", "joint lateral offset, sphere 0.25 ft off centre", "model",
        "\"a lateral displacement of 0.5 feet was required to initiate lateral buckling\" (below it, none)",
        lambda m: m["two_lateral_0.25"]["couplers"][0]["max_lateral_offset_in"], Bound(hi=12.0), "in",
        source="two-car `--set impact.sphere_lateral_ft=0.25 simulation.duration_s=0.8`, "
               "`couplers[0].max_lateral_offset_in`")
    add("6.1.lateral_0.5", "6.1", "joint lateral offset, sphere 0.5 ft off centre", "model",
        "buckling initiated at 0.5 ft", lambda m: m["two_lateral_0.5"]["couplers"][0]["max_lateral_offset_in"],
        Bound(lo=12.0), "in", source="the same at 0.5 ft")
    for f, ref in ((0.05, 0.5), (0.075, 2.5)):
        add(f"6.1.vertical_{f:g}", "6.1", f"lead end vertical displacement, draft sill force {f:g} x impact force",
            "model", "\"0.05 to 0.075, which resulted in a maximum vertical displacement of 0.5 to 2.5 feet\"",
            lambda m, f=f: _cars(m, f"two_vertical_{f:g}", 0, "front_end_max_vertical_in") / 12.0,
            within(ref, 0.5), "ft", source=f"two-car `--set perturbation.vertical_force_factor={f:g}`, "
                                           "`cars[0].front_end_max_vertical_in`")

    # Chapter 6: the two-car test
    add("6.2.ke", "6.2", "kinetic energy", "test", "\"roughly the same as in the single-car test (~ 3 million ft-lb)\"",
        lambda m: m["two"]["kinetic_energy_ftlbf"], within(3.0e6, 0.2, True), "ft-lb",
        source="two-car, `kinetic_energy_ftlbf` (2 x 74,289 lb at 26.25 mph)")
    add("6.3.1.permanent", "6.3.1", "permanent crush", "test", "\"5.5 feet\"",
        lambda m: m["two"]["permanent_crush_ft"], within(5.5, 0.5), "ft", source="two-car, `permanent_crush_ft`")
    add("6.3.1.max_crush", "6.3.1", "maximum crush", "test", "\"about 6 feet\"",
        lambda m: m["two"]["max_crush_ft"], within(6.0, 0.5), "ft", source="`max_crush_ft`")
    add("6.3.1.peak", "6.3.1", "peak force (sum m a, CFC 60)", "test", "\"nearly 2.5 million pounds\"",
        lambda m: m["two"]["peak_force_ma_lbf"], within(2.5e6, 0.15, True), "lb", source="`peak_force_ma_lbf`")
    add("6.3.1.steady", "6.3.1", "steady force", "test", "\"approximately 500,000 pounds\"",
        lambda m: m["two"]["mean_force_ma_lbf"], within(5.0e5, 0.15, True), "lb", source="`mean_force_ma_lbf`")
    add("6.3.1.energy", "6.3.1", "energy check int F d(crush) against 1/2 m v^2", "model",
        "\"varied by less than 1%\" (test and model)", lambda m: m["two"]["energy_check_ma"], Bound(lo=0.01, hi=0.025),
        "%", source="`energy_check_ma`",
        differs="1.6%: the coupled joint absorbs 1.2% of the energy (the draft gears' damping, 2e4 lb s/ft, a value "
                "the thesis does not give), which the lead end's crush cannot see")
    add("6.3.2.sawtooth_max", "6.3.2", "maximum lateral offset between the cars", "test", "\"approximately 30 inches\"",
        lambda m: m["two_lateral_0.5"]["couplers"][0]["max_lateral_offset_in"], Bound(lo=30.0, hi=40.0), "in",
        source="two-car, sphere 0.5 ft off centre, `couplers[0].max_lateral_offset_in`",
        differs="the offset runs until the car ends meet (37 in for the 1.1 ft end gap assumed, "
                "`end_contact.gap_ft`); the test's 30 in is the film's reading")
    add("6.3.2.sawtooth_final", "6.3.2", "lateral offset between the cars at the end of the run", "test",
        "\"a final lateral displacement of 15 inches\" (after the test)",
        lambda m: abs(m["two_lateral_0.5"]["couplers"][0]["final_lateral_offset_in"]), Bound(lo=20.0), "in",
        source="the same run, 0.8 s, `couplers[0].final_lateral_offset_in`",
        differs="the model's 0.8 s ends before the cars come to rest, and it has no track: the test's left rail "
                "buckled and the trailing car's front wheels dropped")
    add("6.3.2.rise", "6.3.2", "lead end rise", "test", "\"rose about 6 inches\"",
        lambda m: m["two"]["front_end_rise_in"], Bound(hi=0.5), "in", source="two-car, `front_end_rise_in`",
        differs="as in the single-car baseline: one contact at the coupler (`front_face.enabled` moves it)")
    add("6.3.2.trailing_peak", "6.3.2", "trailing car's peak acceleration / the lead car's", "test",
        "\"much less than that of the leading car\"",
        lambda m: _cars(m, "two", 1, "peak_accel_g") / _cars(m, "two", 0, "peak_accel_g"), Bound(hi=0.5), "",
        source="`cars[i].peak_accel_g`")
    add("6.3.2.vertical_hz", "6.3.2", "lead car vertical acceleration after the impact: frequency", "test",
        "\"a sinusoidal pattern at about 6 Hertz\"", lambda m: m["two_1s"]["vertical_accel"][0][0],
        within(6.0, 4.0), "Hz", source="two-car 1.0 s, CFC 60 vertical acceleration after 0.15 s, dominant frequency",
        differs="near the suspension's pitch and bounce modes, not matched: the thesis did not tune the suspension "
                "(6.4)")
    add("6.3.2.vertical_g", "6.3.2", "lead car vertical acceleration after the impact: amplitude", "test",
        "\"an amplitude of 2-3 Gs\"", lambda m: m["two_1s"]["vertical_accel"][0][1], Bound(hi=0.5), "G",
        source="the same, half peak-to-peak",
        differs="a rigid body on its suspension without the lead end's rise: the test's 2-3 G include the body's "
                "elastic vibration (6.3.2, 6.4)")
    for car, name in ((0, "leading"), (1, "trailing")):
        for seat, ref, key in (("commuter", 13.0, "siv_commuter_mph"), ("inter-city", 16.0, "siv_intercity_mph")):
            add(f"6.3.3.siv_{car}_{seat}", "6.3.3", f"secondary impact velocity, {name} car, {seat} seat", "test",
                f"\"approximately {ref:g} mph\" (both cars)", lambda m, car=car, key=key: _cars(m, "two", car, key),
                within(ref, 2.5), "mph", source=f"two-car, `cars[{car}].{key}`")
    return R


def _spread(values, of_max=False):
    lo, hi = min(values), max(values)
    return (hi - lo) / (hi if of_max else lo)


ROWS = _rows()


@dataclass
class Result:
    row: Row
    value: float | None
    ok: bool


def evaluate(measurements):
    out = []
    for r in ROWS:
        try:
            v = float(r.measure(measurements))
        except (KeyError, IndexError, TypeError, ValueError, ZeroDivisionError):
            v = None
        out.append(Result(r, v, r.bound.ok(v)))
    return out


def _fmt(unit, digits):
    def f(v):
        if v is None:
            return "n/a"
        if unit == "%":
            return f"{100 * v:+.2f}%"
        if v == INF or v == -INF:
            return str(v)
        if abs(v) < 1e-9:
            return "0"
        return f"{v:.{digits}g}"
    return f


def markdown(results, command):
    """The reproduction page: one table per chapter, a row per thesis result."""
    n_ok = sum(r.ok for r in results)
    n_diff = sum(bool(r.row.differs) for r in results)
    lines = [
        "# The thesis reproduced point by point",
        "",
        f"Generated by `{command}` (do not edit by hand). Every quantitative result K. J. Severson's thesis gives for",
        "its ADAMS model (\"model\") and for the full-scale tests (\"test\"), this model's value beside it, the bound",
        "the test `tests/studies/test_thesis_reproduction.py` checks, and, where the two disagree, the cause. A",
        "`differs` row's bound is the band this model is known to sit in for that cause, so a change is caught.",
        "Units as the thesis: ft, in, lb, ft-lb, mph, G; energy checks are (1/2 m v^2 - int F dx) / 1/2 m v^2 with",
        "F against the lead end's crush to maximum crush, as Chapter 4. Runs: the packaged scenarios, 0.5 s, time",
        "step 2e-4 s unless a row says otherwise; study rows are the named studies' cases (`railcrash study NAME`).",
        "",
        f"{len(results)} rows: {n_ok} within their bounds, {len(results) - n_diff} agreeing with the thesis, "
        f"{n_diff} differing for a stated cause.",
        "",
    ]
    chapter = None
    for res in results:
        r = res.row
        ch = r.section.split(",")[0].split(".")[0].replace("table4-2", "4")
        if ch != chapter:
            chapter = ch
            title = {"4": "Chapter 4: parametric analysis with a single car", "5": "Chapter 5: the single-car test",
                     "6": "Chapter 6: the two-car test"}.get(ch, f"Chapter {ch}")
            lines += [f"## {title}", "", "| section | quantity | thesis (model / test) | this model | difference | "
                      "bound | status | this model's value from |", "|---|---|---|---|---|---|---|---|"]
        f = _fmt(r.unit, r.digits)
        unit = "" if r.unit in ("", "%") else f" {r.unit}"
        ref = r.bound.ref
        diff = "" if res.value is None or ref is None else (f"{100 * (res.value - ref):+.2f} pts" if r.unit == "%"
                                                             else f"{res.value - ref:+.3g}{unit}")
        status = ("ok" if res.ok else "**out of bound**") + (f"; differs: {r.differs}" if r.differs else "")
        lines.append(f"| {r.section} | {r.quantity} | {r.who}: {r.thesis} | {f(res.value)}{unit} | {diff} | "
                     f"{r.bound.text(f)}{unit} | {status} | {r.source} |")
    lines.append("")
    return "\n".join(lines)
