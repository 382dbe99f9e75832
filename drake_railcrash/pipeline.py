"""A run, end to end: scenario -> model (model.builder) -> simulation (sim) -> energy check (sim.energy) ->
results and summary (results). The Python API and the study case runner."""
from __future__ import annotations

import time
from pathlib import Path

from drake_railcrash.config.scenario import load_scenario
from drake_railcrash.errors import InputError
from drake_railcrash.model.builder import make_consist_diagram, release_model
from drake_railcrash.model.collision import make_collision_diagram
from drake_railcrash.results.collision import collision_summary, process_collision
from drake_railcrash.results.process import process
from drake_railcrash.results.summary import summary as make_summary
from drake_railcrash.sim.energy import check_energy, energy_balance
from drake_railcrash.sim.simulate import simulate


def run(scenario, meshcat=None, progress=False, hooks=()):
    """Builds, simulates and processes `scenario` (a Scenario); hooks: model.builder.ModelHook objects (attribution
    effects). Returns (Results, summary dict). Raises NumericalFault for a failed simulation or energy balance. A
    scenario with [collision] enabled runs as a collision (run_collision)."""
    if scenario.collision.enabled:
        if hooks:
            raise InputError(scenario.source, "collision.enabled", "model hooks (attribution effects) apply to the "
                             "wall model, not to a collision")
        return run_collision(scenario, meshcat=meshcat, progress=progress)
    return _run(lambda: make_consist_diagram(scenario, meshcat=meshcat, hooks=hooks), process, make_summary, progress)


def run_collision(scenario, meshcat=None, progress=False):
    """A collision scenario (model.collision): returns (CollisionResults, summary dict)."""
    return _run(lambda: make_collision_diagram(scenario, meshcat=meshcat), process_collision, collision_summary,
                progress)


def _run(build, processor, summariser, progress):
    """Builds the model (build()), simulates it, checks its energy balance, processes and summarises it; the
    summary's total_time_s / total_cpu_time_s include the build."""
    t0, c0 = time.perf_counter(), time.process_time()
    model = build()
    log = simulate(model, progress=progress)
    energy = energy_balance(log)
    warnings = check_energy(energy, log.t, model)
    res = processor(log, energy)
    res.extra["warnings"] = warnings
    s = summariser(res, wall_time_s=log.wall_time_s)
    s["warnings"] = s["warnings"] + warnings
    s["total_time_s"] = time.perf_counter() - t0
    s["total_cpu_time_s"] = time.process_time() - c0
    return res, s


def flat_metrics(s):
    """A summary's scalar metrics for a study row: every non-list, non-dict value, a collision's 238.707 checks as
    fra_238_707_<key>, its saw-tooth run; the lists of cars, couplers, warnings as they are."""
    out = {k: v for k, v in s.items() if not isinstance(v, (list, dict))}
    if s.get("kind") == "collision":
        out.update({f"fra_238_707_{k}": v for k, v in s["fra_238_707"].items()})
        out["sawtooth_run"] = s["sawtooth"]["sawtooth_run"]
        out["derailed"] = s["derailed"]
        out["vehicles"] = s["vehicles"]
        out["interfaces"] = s["interfaces"]
        out["warnings"] = s["warnings"]
        return out
    out["cars"] = s["cars"]
    out["couplers"] = s["couplers"]
    out["warnings"] = s["warnings"]
    return out


def run_case(base, overrides, case_id, histories_dir=None):
    """Study case runner (dask workers): builds the diagram in this process from plain parameters; returns the
    summary's metrics (and writes the case's ISO-MME time histories into histories_dir)."""
    sc = load_scenario(base, overrides)
    res, s = run(sc)
    if histories_dir and not sc.collision.enabled:
        from drake_railcrash.io.isomme import write_isomme
        from drake_railcrash.results.channels import channels_of, iso_info
        write_isomme(Path(histories_dir) / case_id, case_id, channels_of(res), iso_info(res))
    out = flat_metrics(s)
    model = res.run.model
    del res
    release_model(model)
    return out
