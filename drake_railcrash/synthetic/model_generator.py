"""The model's own synthetic tests: the Drake model plus one hidden effect (or none) plus nuisance that no candidate
effect models (the self-benchmark's generator; synthetic.benchmark scores the diagnoser on them).

It knows the answers; the diagnoser (drake_railcrash.diagnose) never imports it.

Nuisance, drawn per test from the seed:
  * impact speed and every car's mass off the scenario's (the test conditions the diagnoser is told) by up to
    +/-2% (uniform);
  * sampling at a rate drawn from 10 to 12.8 kHz (the model's 10 kHz log interpolated linearly);
  * a pre-impact record of 0.1 s (the car coasting: zero acceleration) and the impact at t = 0 +/- 2 ms
    (time-zero jitter);
  * accelerometer white noise of 0.03-0.1 g, a bias of up to +/-0.05 g per accelerometer; displacement
    transducer noise of 0.3-1 mm;
  * a car body vibration mode at 70-110 Hz (above 60 Hz): each car's X and Z accelerations plus 0.1-0.3 times
    their response through a resonant band-pass (scipy iirpeak, Q 8-25) at that frequency.
Hidden parameter values are drawn from ranges where the effect is material (DRAWS, inside the effect's bounds): the
benchmark's design, not drawn near the null, where an effect is indistinguishable from the measurement nuisance.
The diagnoser fits a +/-3% speed and mass nuisance with every model; an effect whose whole signature that nuisance
can reproduce has no identifiable value. strain_rate_crush is the one effect where that bites inside its bounds:
at a hidden 0.0376 the nuisance alone removed 86% of the gap and the joint fits from neighbouring starts ended
anywhere from 0.015 to 0.053, so its draws start at 0.06 (docs/diagnosis.md, "Benchmark design").
The held-out variant runs at HOLDOUT_SPEED_MPH (28 mph single-car, 21 mph two-car) except where the hidden effect
does not act there (HOLDOUT_SPEED_OF; now empty: front_face_contact, the coupler's push-back and a face contact after
its 1 ft protrusion, acts at 28 mph). The variant's speed is its stated test condition; the diagnosis of the first
test is finished before the variant is read.
"""
from __future__ import annotations

import json
import math
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.signal import iirpeak, lfilter

from drake_railcrash.diagnose import effects as fx
from drake_railcrash import units as u
from drake_railcrash.io.channels import Channel
from drake_railcrash.config.parameters import test_conditions
from drake_railcrash.io.atomic import write_text
from drake_railcrash.io.isomme import write_isomme

DRAWS = {
    "coupler_slack": {"slack_in": (1.0, 6.0)},
    "coupler_damping": {"added_damping_lbf_s_per_ft": (1.0e5, 5.0e5)},
    "front_face_contact": {"pushback_force_lbf": (1.5e5, 8.0e5)},
    "carbody_flexibility": {"frequency_hz": (8.0, 30.0), "damping_ratio": (0.04, 0.25)},
    "strain_rate_crush": {"rate_coefficient": (0.06, 0.25)},
    "suspension_tuning": {"vertical_stiffness_scale": ("pm", 1.6, 3.5), "vertical_damping_scale": ("pm", 1.6, 3.5)},
    "wall_friction": {"friction_coefficient": (0.15, 0.7)},
    "lateral_offset": {"lateral_offset_ft": ("sign", 0.2, 1.2)},
}
SCENARIO_OF = {"coupler_slack": "two-car", "coupler_damping": "two-car"}
HOLDOUT_SPEED_MPH = {"single-car": 28.0, "two-car": 21.0}
HOLDOUT_SPEED_OF = {}
CHANNEL_KEYS = ("CG0000ACX", "CG0000ACY", "CG0000ACZ", "FR0000DSY", "FR0000DSZ")
COLLISION_CHANNEL_KEYS = ("CG0000ACX", "CG0000ACY", "CG0000ACZ")   # a collision run has no front-end transducer
PRE_IMPACT_S = 0.1


@dataclass
class Nuisance:
    speed_factor: float
    mass_factor: list
    rate_hz: float
    jitter_s: float
    accel_noise_g: float
    accel_bias_g: dict
    disp_noise_m: float
    mode_hz: float
    mode_q: float
    mode_gain: float
    seed: int

    def to_dict(self):
        return dict(self.__dict__)


def draw_nuisance(rng, n_cars, seed):
    return Nuisance(speed_factor=float(1 + rng.uniform(-0.02, 0.02)),
                    mass_factor=[float(1 + rng.uniform(-0.02, 0.02)) for _ in range(n_cars)],
                    rate_hz=float(rng.uniform(10000.0, 12800.0)), jitter_s=float(rng.uniform(-0.002, 0.002)),
                    accel_noise_g=float(rng.uniform(0.03, 0.1)),
                    accel_bias_g={f"{c + 1}{d}": float(rng.uniform(-0.05, 0.05)) for c in range(n_cars)
                                  for d in "XYZ"},
                    disp_noise_m=float(rng.uniform(3e-4, 1e-3)), mode_hz=float(rng.uniform(70.0, 110.0)),
                    mode_q=float(rng.uniform(8.0, 25.0)), mode_gain=float(rng.uniform(0.1, 0.3)), seed=int(seed))


def draw_parameters(effect_name, rng):
    """A hidden parameter value for the effect (DRAWS)."""
    out = {}
    for key, spec in DRAWS[effect_name].items():
        if spec[0] == "pm":
            v = math.exp(rng.uniform(math.log(spec[1]), math.log(spec[2])))
            out[key] = float(v if rng.uniform() < 0.5 else 1.0 / v)
        elif spec[0] == "sign":
            out[key] = float(rng.uniform(spec[1], spec[2]) * (1 if rng.uniform() < 0.5 else -1))
        else:
            lo, hi = spec
            p = next(q for q in fx.get(effect_name).parameters if q.key == key)
            out[key] = float(math.exp(rng.uniform(math.log(lo), math.log(hi))) if p.log else rng.uniform(lo, hi))
    return out


def _rng(seed, label):
    return np.random.default_rng([int(seed), zlib.crc32(label.encode())])


def true_scenario(scenario, nuisance, duration_s):
    """The scenario the 'test' actually ran: speed and masses off by the nuisance factors (a collision: the moving
    consist's speed, each vehicle type's mass by its own factor, diagnose.conditions)."""
    if scenario.collision.enabled:
        from drake_railcrash.diagnose import conditions
        over = {**conditions.speed_overrides(scenario, nuisance.speed_factor),
                **conditions.mass_overrides(scenario, nuisance.mass_factor), "simulation.duration_s": duration_s}
        return scenario.with_overrides(over, "synth")
    over = {"consist.speed_mph": scenario.consist.speed_mph * nuisance.speed_factor,
            "car.total_mass_lbm": scenario.car.total_mass_lbm * nuisance.mass_factor[0],
            "simulation.duration_s": duration_s}
    if scenario.consist.cars > 1:
        over["trailing_car.total_mass_lbm"] = (scenario.trailing_car.total_mass_lbm
                                               * float(np.mean(nuisance.mass_factor[1:])))
    return scenario.with_overrides(over, "synth")


def synthesize(scenario, effect_name, params, seed, duration_s=0.45, label="test"):
    """(channels, info, answer) of a synthetic test: scenario + hidden effect (None: none) + nuisance."""
    from drake_railcrash.results.directory import channels_of, iso_info
    from drake_railcrash.pipeline import run
    rng = _rng(seed, f"{label}:{effect_name}")
    collision = scenario.collision.enabled
    cars = min(test_conditions(scenario)["cars"], 9)
    nz = draw_nuisance(rng, cars, seed)
    changes = {effect_name: params} if effect_name and effect_name != "none" else {}
    sc, extra = fx.apply(true_scenario(scenario, nz, duration_s), changes, "synth")
    res, _ = run(sc, hooks=extra)
    sim = {c.code: c for c in channels_of(res)}
    dt = 1.0 / nz.rate_hz
    n = int(math.floor((PRE_IMPACT_S + duration_s - 0.005) / dt))
    t = -PRE_IMPACT_S + dt * np.arange(n)
    out = []
    for car in range(1, cars + 1):
        for key in COLLISION_CHANNEL_KEYS if collision else CHANNEL_KEYS:
            code = f"{car}0VEHC{key}0"
            ch = sim[code]
            x = ch.values.copy()
            d = key[-1]
            if key.startswith("CG") and d in "XZ":
                b, a = iirpeak(nz.mode_hz, nz.mode_q, fs=1.0 / ch.dt)
                x = x + nz.mode_gain * lfilter(b, a, x)
            y = np.interp(t - nz.jitter_s, ch.time, x, left=x[0] if key.startswith("FR") else 0.0)
            if key.startswith("CG"):
                y = y + (nz.accel_bias_g[f"{car}{d}"] + nz.accel_noise_g * rng.standard_normal(n)) * u.G0
            else:
                y = y + nz.disp_noise_m * rng.standard_normal(n)
            out.append(Channel(code, ch.name, ch.unit, float(t[0]), dt, y))
    info = iso_info(res)
    cond = test_conditions(scenario)
    info.update(title=f"synthetic test ({label})", laboratory="drake_railcrash synth",
                test_type="rail vehicle collision (synthetic)" if collision else "rail car wall impact (synthetic)",
                impact_speed=float(cond["speeds_mps"][0]),
                masses=[float(m) for m in cond["masses_kg"]])
    answer = {"effect": effect_name or "none", "parameters": params or {}, "seed": int(seed),
              "scenario": scenario.name, "nuisance": nz.to_dict(),
              "speed_mph": scenario.collision.moving_speed_mph if collision else scenario.consist.speed_mph}
    return out, info, answer


def write_synthetic(out_dir, name, scenario, effect_name, params, seed, duration_s=0.45, label="test"):
    """Writes out_dir/name (ISO-MME) and out_dir/name.answer.json; returns (test path, answer)."""
    chans, info, answer = synthesize(scenario, effect_name, params, seed, duration_s, label)
    out_dir = Path(out_dir)
    path = write_isomme(out_dir, name, chans, info)
    write_text(out_dir / f"{name}.answer.json", json.dumps(answer, indent=2))
    return path, answer
