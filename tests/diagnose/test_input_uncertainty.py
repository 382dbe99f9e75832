"""A candidate that only moves an input within the uncertainty the validation Monte Carlo already draws is no
effect (diagnose.validation.within_input_uncertainty, attribution "Inside the input uncertainty"): the suspension's
stiffness and damping scales are drawn log-normal with 1 sigma suspension_sd of the log, so a fitted change within
2 sigma of the stated value is a calibration inside that tolerance. Checked against the draws themselves: the
Monte Carlo's own suspension scales (input_samples) fall inside the band in about 95% of draws (2 sigma of a
normal), and a candidate at such a change meets every other criterion but is not accepted, with a warning."""
import math
from dataclasses import replace

import numpy as np

from drake_railcrash.config.scenario import load_scenario
from drake_railcrash.diagnose.attribution import (Candidate, _accept, _meets_besides_bic,
                                                  input_uncertainty_warnings)
from drake_railcrash.diagnose.signals import DiagnoseOptions
from drake_railcrash.diagnose.validation import INPUT_TOLERANCE_SD, input_samples, within_input_uncertainty

SUSP = "suspension_tuning"


def _susp(k, c):
    return {SUSP: {"vertical_stiffness_scale": k, "vertical_damping_scale": c}}


def test_the_band_is_two_sigma_of_the_monte_carlo_draws():
    sc = load_scenario("single-car")
    opts = DiagnoseOptions(mc_samples=400)
    sd = opts.suspension_sd
    edge = math.exp(INPUT_TOLERANCE_SD * sd)
    assert within_input_uncertainty(_susp(0.99 * edge, 1 / (0.99 * edge)), sc, opts) == {SUSP: sd}
    assert within_input_uncertainty(_susp(1.01 * edge, 1.0), sc, opts) == {}
    assert within_input_uncertainty(_susp(1.0, 1 / (1.01 * edge)), sc, opts) == {}
    inside = []
    base = sc.to_dict()["suspension"]
    for s in input_samples(sc, opts):
        d = s.to_dict()["suspension"]
        scales = [d[k] / base[k] for k in ("vertical_stiffness_scale", "vertical_damping_scale")]
        inside += [abs(math.log(x)) <= INPUT_TOLERANCE_SD * sd for x in scales]
    share = float(np.mean(inside))
    assert abs(share - 0.9545) < 0.03, share


def test_only_inputs_the_monte_carlo_draws_count():
    sc = load_scenario("single-car")
    opts = DiagnoseOptions()
    assert within_input_uncertainty({"coupler_slack": {"slack_in": 1.0}}, sc, opts) == {}
    assert within_input_uncertainty(_susp(1.1, 0.9), sc, replace(opts, validation=False)) == {}
    assert within_input_uncertainty(_susp(1.1, 0.9), sc, replace(opts, suspension_sd=0.0)) == {}
    collision = load_scenario("train-to-train-2002")
    assert collision.collision.enabled
    assert within_input_uncertainty(_susp(1.1, 0.9), collision, opts) == {}
    pair = {"coupler_slack": {"slack_in": 4.8}, **_susp(1.12, 0.88)}
    assert within_input_uncertainty(pair, load_scenario("two-car"), opts) == {SUSP: opts.suspension_sd}


def _cand(name, changes, within):
    return Candidate(name=name, parameters={}, uncertainty={}, S={}, k=2, bic=-100.0,
                     criterion={"delta_vs_baseline": -60.0}, gap_before=1.0, gap_after=0.5, shrinkage=0.5,
                     noise_statistic=100.0, noise_threshold=10.0, passes_noise=True, nfev=10, changes=changes,
                     removed_over_uval=5.0, passes_uval=True, shrinkage_explained=0.6, within_input=within)


def test_a_candidate_inside_the_band_is_not_accepted_and_is_named():
    opts = DiagnoseOptions()
    sc = load_scenario("two-car")
    changes = {"coupler_slack": {"slack_in": 4.8}, **_susp(1.12, 0.88)}
    pair = _cand("coupler_slack+suspension_tuning", changes, within_input_uncertainty(changes, sc, opts))
    assert not _meets_besides_bic(pair, opts) and not _accept(pair, opts)
    assert _accept(replace(pair, within_input={}), opts)
    (w,) = input_uncertainty_warnings([pair], opts)
    assert "coupler_slack+suspension_tuning" in w and "x1.12" in w and "x0.88" in w and "2 sigma" in w
    far = _susp(1.5, 0.88)
    single = _cand(SUSP, far, within_input_uncertainty(far, sc, opts))
    assert _accept(single, opts) and input_uncertainty_warnings([single], opts) == []
