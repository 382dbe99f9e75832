"""The modular fit (diagnose.attribution, "Modular fit"; --fit-channels acting): an effect that acts through the
longitudinal channels is fitted on them alone, so a model-form error in the vertical channels does not steer its
parameters; ranked on all channels as before.

An analytic case: the test's X channel is the model's at the true strain-rate increase, its Z channel the vertical
response to the same force at half the model's gain (a wrong vertical form). Fitted on all channels the increase is
pulled toward the value whose Z matches; fitted on X it is the true one."""
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

from drake_railcrash.diagnose import DiagnoseOptions
from drake_railcrash.diagnose import effects as fx
from drake_railcrash.diagnose.attribution import Target, fit_codes, refine_task
from drake_railcrash.diagnose.signals import ProcessedSignals
from drake_railcrash.errors import InputError

X, Z = "10VEHCFR0000ACX", "10VEHCFR0000ACZ"
TRUE_INCREASE = 0.36


def _increase(changes):
    p = changes["strain_rate_crush"]
    return p["rate_coefficient"] * 3.0 ** p["rate_exponent"]


def _target(opts, z_gain=0.5):
    t = np.arange(250) * 1e-3
    rng = np.random.default_rng(0)
    fx_shape, fz_shape = np.sin(np.pi * t / 0.25), np.sin(2 * np.pi * t / 0.25)
    y = {X: (1 + TRUE_INCREASE) * fx_shape + 1e-3 * rng.normal(size=t.size),
         Z: z_gain * (1 + TRUE_INCREASE) * fz_shape + 1e-3 * rng.normal(size=t.size)}
    target = Target(processed=ProcessedSignals(t=t, y=y, noise={X: 1e-6, Z: 1e-6}, t0=0.0), opts=opts)

    def simulate(scenario, changes, _opts):
        g = 1 + _increase(changes)
        return SimpleNamespace(y={X: g * fx_shape, Z: g * fz_shape})
    target.simulate = simulate
    return target


@pytest.mark.parametrize("channels,expect", [("all", None), ("acting", TRUE_INCREASE)])
def test_the_modular_fit_recovers_the_parameter_a_wrong_vertical_form_would_bias(channels, expect):
    opts = replace(DiagnoseOptions(), nuisance=False, max_nfev=40, fit_channels=channels)
    target = _target(opts)
    eff = fx.get("strain_rate_crush")
    start = list(eff.to_unit({"rate_coefficient": 0.05, "rate_exponent": 1.0}))
    S_ref = target.energies(target.simulate(None, {"strain_rate_crush": eff.from_unit(start)}, opts))
    f = refine_task(None, ["strain_rate_crush"], start, target, opts, S_ref, np.ones(2))
    got = _increase(f["changes"])
    if expect is None:
        assert got < 0.8 * TRUE_INCREASE
    else:
        assert got == pytest.approx(expect, rel=0.02)
    assert set(f["S"]) == {X, Z}


def test_fit_codes_are_the_acting_directions_and_all_otherwise():
    opts = replace(DiagnoseOptions(), fit_channels="acting")
    target = _target(opts)
    assert fit_codes(target, [fx.get("strain_rate_crush")], opts) == [X]
    assert fit_codes(target, [fx.get("strain_rate_crush"), fx.get("coupler_slack")], opts) == [X]
    assert fit_codes(target, [fx.get("strain_rate_crush"), fx.get("suspension_tuning")], opts) is None
    assert fit_codes(target, [fx.get("strain_rate_crush")], replace(opts, fit_channels="all")) is None
    assert {e.name for e in fx.select(None) if e.acts_on == "X"} == {
        "strain_rate_crush", "coupler_slack", "coupler_damping", "carbody_flexibility"}


def test_an_unknown_fit_channels_value_is_refused():
    from drake_railcrash.diagnose import diagnose
    with pytest.raises(InputError, match="fit_channels"):
        diagnose({"peak_force_ma_lbf": (1.0, 0.1)}, None, None, replace(DiagnoseOptions(), fit_channels="some"))


def test_the_command_lines_choices_are_the_options():
    from drake_railcrash.cli.diagnose import FIT_CHOICES
    from drake_railcrash.diagnose.signals import FIT_CHANNELS
    assert FIT_CHOICES == FIT_CHANNELS
