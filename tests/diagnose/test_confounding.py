"""The confounding rule (diagnose.attribution.driving_gap): a model that changes only the cars' vertical or lateral
response is not credited with a gap there while the longitudinal channels, whose collision force drives that
response, keep a gap beyond u_val that it does not change (by more than U_c, either way). Residual energies are
built from signals whose differences are known, so each case's answer follows from the definition."""
from dataclasses import replace

import numpy as np

from drake_railcrash.diagnose.attribution import (Candidate, Target, _accept, confounding_warnings, driving_gap,
                                                  is_longitudinal)
from drake_railcrash.diagnose.signals import DiagnoseOptions, ProcessedSignals

RATE = 1000.0
X, Z = "10VEHCCG0000ACX", "10VEHCFR0000DSZ"


def _target():
    t = np.arange(301) / RATE
    pulse = -80.0 * np.sin(np.pi * t / 0.15) * (t < 0.15)
    bounce = 0.02 * np.sin(2 * np.pi * 1.5 * t)
    p = ProcessedSignals(t, {X: pulse, Z: bounce}, {X: 0.01, Z: 1e-8}, 0.0, detect=X)
    tgt = Target(processed=p, opts=DiagnoseOptions())
    tgt.U = {X: 1.0, Z: 1e-4}
    return tgt, pulse, bounce


def _S(tgt, x, z):
    return tgt.energies(type("Sim", (), {"y": {X: x, Z: z}})())


def test_channel_direction_is_read_from_the_iso_code():
    assert is_longitudinal(X) and not is_longitudinal(Z)
    assert not is_longitudinal("10VEHCCG0000ACY") and not is_longitudinal("short")


def test_a_response_model_is_confounded_by_an_unexplained_longitudinal_gap():
    tgt, pulse, bounce = _target()
    x_off = pulse * 1.1                                  # a collision-force gap: 10% of the pulse
    base = _S(tgt, x_off, 0.5 * bounce)
    assert base[X] > 10 * tgt.U[X]
    response_fit = _S(tgt, x_off, bounce)               # fixes the bounce, leaves the force
    assert driving_gap(tgt, base, response_fit) == [X]
    force_fit = _S(tgt, pulse, 0.5 * bounce)            # acts on the force: not a response-only model
    assert driving_gap(tgt, base, force_fit) == []
    worse_force = _S(tgt, pulse * 1.2, bounce)          # acts on the force too, for the worse: the BIC judges it
    assert worse_force[X] - base[X] > tgt.U[X]
    assert driving_gap(tgt, base, worse_force) == []


def test_no_confounding_when_the_force_agrees_within_u_val_or_without_u_val():
    tgt, pulse, bounce = _target()
    x_close = pulse + 1e-3                               # residual energy n mean(1e-6) << U
    base, fit = _S(tgt, x_close, 0.5 * bounce), _S(tgt, x_close, bounce)
    assert base[X] < tgt.U[X]
    assert driving_gap(tgt, base, fit) == []
    tgt.U = None
    assert driving_gap(tgt, _S(tgt, pulse * 1.1, 0.5 * bounce), _S(tgt, pulse * 1.1, bounce)) == []
    q = Target(quantities={"peak_g": (30.0, 1.0)}, opts=DiagnoseOptions())
    assert driving_gap(q, {"peak_g": 9.0}, {"peak_g": 0.0}) == []


def _candidate(**kw):
    base = dict(name="suspension_tuning", parameters={}, uncertainty={}, S={X: 50.0, Z: 0.0}, k=2, bic=-100.0,
                criterion={"delta_vs_baseline": -100.0}, gap_before=0.2, gap_after=0.1, shrinkage=0.5,
                noise_statistic=1e4, noise_threshold=13.8, passes_noise=True, nfev=1, passes_uval=True,
                shrinkage_explained=0.9, explained_channels=[Z])
    base.update(kw)
    return Candidate(**base)


def test_a_confounded_candidate_is_not_accepted_and_the_warning_names_the_channel():
    tgt, _, _ = _target()
    opts = DiagnoseOptions()
    ok = _candidate()
    assert _accept(ok, opts)
    bad = replace(ok, confounded_by=[X])
    assert not _accept(bad, opts)
    (w,) = confounding_warnings([bad], opts, tgt)
    assert "suspension_tuning" in w and X in w and "50.0 x" in w
    weak = replace(bad, shrinkage_explained=0.05)      # rejected anyway: no warning about confounding
    assert confounding_warnings([weak, ok], opts, tgt) == []
