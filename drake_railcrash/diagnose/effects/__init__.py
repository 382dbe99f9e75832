"""Candidate effects (one module each, declaring `EFFECT`); see effects.base. Adding an effect is adding a module."""
from __future__ import annotations

import importlib
import pkgutil

from drake_railcrash.errors import InputError
from drake_railcrash.diagnose.effects.base import Effect, Parameter

_SKIP = {"base"}


def registry():
    """{name: Effect} of every module in this package, in a fixed (alphabetical module) order."""
    out = {}
    for m in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        if m.name in _SKIP or m.name.startswith("_"):
            continue
        mod = importlib.import_module(f"{__name__}.{m.name}")
        eff = getattr(mod, "EFFECT", None)
        if isinstance(eff, Effect):
            out[eff.name] = eff
    return out


def get(name, source="--effects"):
    reg = registry()
    if name not in reg:
        raise InputError(source, name, f"unknown effect (known: {', '.join(reg)})")
    return reg[name]


def select(names=None, source="--effects"):
    """Effects by name (all when names is empty), validated."""
    reg = registry()
    if not names:
        return list(reg.values())
    return [get(n, source) for n in names]


def applicable(names, scenario, source="--effects"):
    """The effects among `names` (all when empty) that act on the scenario's model (Effect.applies); InputError
    naming `source` when names are given and none of them does."""
    effs = [e for e in select(names, source) if e.applies(scenario)]
    if names and not effs:
        verb = "does not apply" if len(names) == 1 else "none applies"
        raise InputError(source, ", ".join(names), f"{verb} to the scenario {scenario.source} (applicable: "
                         f"{', '.join(e.name for e in registry().values() if e.applies(scenario))})")
    return effs


def apply(scenario, changes, source="--set"):
    """The scenario with effects applied: changes = {effect name: {parameter key: value}}. Returns
    (scenario, hooks): the model hooks (model.builder.ModelHook) the effects add, for pipeline.run."""
    over, hooks = {}, []
    for name, params in (changes or {}).items():
        eff = get(name, source)
        p = eff.check(params, source)
        over.update(eff.overrides(p, scenario))
        if eff.hooks is not None:
            hooks += eff.hooks(p, scenario)
    return scenario.with_overrides(over, source), hooks


def parse_sets(pairs, source="--set"):
    """['effect.param=value', ...] -> {effect: {param: value}}."""
    out = {}
    for pr in pairs or []:
        if "=" not in pr or "." not in pr.split("=", 1)[0]:
            raise InputError(source, pr, "expected EFFECT.PARAMETER=VALUE")
        k, v = pr.split("=", 1)
        eff, key = k.strip().split(".", 1)
        try:
            val = None if v.strip().lower() in ("none", "null") else float(v)
        except ValueError:
            raise InputError(source, k, f"{v!r} is not a number") from None
        out.setdefault(eff, {})[key] = val
    return out


__all__ = ["Effect", "Parameter", "registry", "get", "select", "apply", "parse_sets"]


def labelled(changes, scenario):
    """(parameters, shared-form parameters) of fitted changes ({effect: parameters}), keys prefixed "effect."
    when there are several effects (a pair); the shared form needs the scenario (None: {})."""
    pair = len(changes) > 1
    params, shared = {}, {}
    for n, p in changes.items():
        sp = get(n).shared_parameters(p, scenario) if scenario is not None else {}
        params.update({f"{n}.{k}" if pair else k: v for k, v in p.items()})
        shared.update({f"{n}.{k}" if pair else k: v for k, v in sp.items()})
    return params, shared
