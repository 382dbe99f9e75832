"""The acceptance tests read against the validation uncertainty (diagnose.attribution): the noise-floor statistic
counts only the channels whose residual energy changes by more than U_c, and a pair must remove, net over all its
channels, more than the validation uncertainty of their sum beyond its best single. Residual energies are given
in units of U_c, so each case's answer follows from the definitions."""
import math

import numpy as np
import pytest
from scipy.stats import chi2

from drake_railcrash.diagnose.attribution import (
    Candidate,
    Target,
    net_removal,
    pair_beyond_single,
    residual_partner,
)
from drake_railcrash.diagnose.signals import DiagnoseOptions, ProcessedSignals

RATE = 1000.0
CODES = ("10VEHCFR0000ACZ", "10VEHCRE0000ACZ", "10VEHCFR0000DSZ", "10VEHCFR0000ACX")


def _target(noise_var):
    t = np.arange(301) / RATE
    y = {c: np.sin(2 * np.pi * (k + 1) * t) for k, c in enumerate(CODES)}
    tgt = Target(processed=ProcessedSignals(t, y, dict(zip(CODES, noise_var)), 0.0, detect=CODES[-1]),
                 opts=DiagnoseOptions())
    tgt.U = {c: 1.0 for c in CODES}
    return tgt


def _S(*levels):
    return dict(zip(CODES, map(float, levels)))


def test_a_change_within_u_val_does_not_decide_the_noise_floor_test():
    """A fit removing 40 U_c from the front channel and adding 0.5 U_c to the rear one, whose noise floor is
    1/1000 of the front's: weighed by 1/sigma^2 the rear's small loss outweighs the front's gain; read against
    U_c it is no change, and the statistic is the front's gain alone."""
    tgt = _target([1e-2, 1e-5, 1e-2, 1e-2])
    base, fit = _S(100, 50, 3, 0.5), _S(60, 50.5, 3, 0.5)
    front = 40.0 / 1e-2
    assert tgt.noise_statistic(base, fit) == pytest.approx(front)
    assert tgt.noise_statistic(base, fit) > chi2.ppf(1 - 1e-3, 1)
    tgt.U = None
    assert tgt.noise_statistic(base, fit) < 0


def test_a_loss_beyond_u_val_still_counts_against_the_fit():
    tgt = _target([1e-2, 1e-5, 1e-2, 1e-2])
    base, fit = _S(100, 50, 3, 0.5), _S(60, 55, 3, 0.5)
    rear = -5.0 / 1e-5
    assert tgt.noise_statistic(base, fit) == pytest.approx(40.0 / 1e-2 + rear)
    assert tgt.noise_statistic(base, fit) < 0


def _cand(name, S, bic):
    return Candidate(name=name, parameters={}, uncertainty={}, S=S, k=1, bic=bic, criterion={}, gap_before=1.0,
                     gap_after=0.5, shrinkage=0.5, noise_statistic=None, noise_threshold=0.0, passes_noise=True,
                     nfev=1)


def test_a_second_effect_that_trades_channels_is_not_a_second_cause():
    """Beyond the single, the pair removes 3.5 U_c from the displacement and adds 3 U_c to the front
    acceleration: more than U_c in one channel, most of what the single left there, but 0.5 U_c net over 4
    channels, under the sqrt(4) = 2 of their sum's uncertainty."""
    tgt = _target([1e-2] * 4)
    opts = DiagnoseOptions()
    S0 = _S(120, 40, 8, 50)
    single = _cand("coupler_damping", _S(90, 20, 4.3, 0.3), -1800.0)
    trade = _cand("coupler_damping+suspension_tuning", _S(93, 20, 0.8, 0.3), -1850.0)
    t = pair_beyond_single(tgt, S0, single, trade, opts)
    assert t["net_removed_over_u_val"] == pytest.approx(0.5)
    assert t["net_threshold"] == pytest.approx(math.sqrt(len(CODES)))
    assert t["removed_over_u_val"] == pytest.approx(3.5)
    assert t["extra_shrinkage"] >= opts.pair_extra_shrinkage and t["share_of_baseline_gap"] >= opts.pair_min_share
    assert not t["passes"]
    second = _cand("coupler_damping+coupler_slack", _S(60, 12, 0.8, 0.3), -1850.0)
    t2 = pair_beyond_single(tgt, S0, single, second, opts)
    assert t2["net_removed_over_u_val"] == pytest.approx(30 + 8 + 3.5)
    assert t2["passes"]


def test_net_removal_is_none_without_u_val():
    tgt = _target([1e-2] * 4)
    tgt.U = None
    assert net_removal(tgt, _S(1, 1, 1, 1), _S(0, 0, 0, 0)) is None


def test_the_residual_partner_is_the_candidate_explaining_what_the_best_single_leaves():
    """The best single removes the vertical gaps (channels 0-2) and leaves 80 U_c beyond u_val in the fourth; a
    third-ranked candidate removes 60 of those 80, one ranked second removes more in total but in the channels
    the best explains better: the partner is the third, credited 60 (where it beats the best, up to what the best
    leaves beyond U_c)."""
    tgt = _target([1e-2] * 4)
    base = _S(100, 50, 30, 81)
    best = _cand("vertical", _S(10, 5, 3, 81), -200)
    same = _cand("also_vertical", _S(12, 6, 3, 81), -150)
    other = _cand("lateral", _S(100, 50, 30, 21), -120)
    assert residual_partner(tgt, base, best, [same, other]) is other
    small = _cand("lateral", _S(100, 50, 30, 80), -120)        # 1 U_c below the best: within sqrt(m) = 2
    assert residual_partner(tgt, base, best, [same, small]) is None
    tgt.U = None
    assert residual_partner(tgt, base, best, [same, other]) is None
    worse = _cand("vertical", _S(10, 5, 3, 150), -200)           # the best itself adds 69 U_c to the fourth
    undo = _cand("undo", _S(100, 50, 30, 82), -120)               # back to the baseline's level, no further
    tgt.U = {c: 1.0 for c in CODES}
    assert residual_partner(tgt, base, worse, [undo]) is None


def test_a_pair_that_only_undoes_its_singles_loss_is_not_a_second_cause():
    """The single removes 90 U_c longitudinally and adds 60 U_c to a vertical channel; the pair takes that channel
    back to the baseline's level: against the single it removes 60 U_c there, against the baseline none, and the
    baseline's gap it explains beyond the single is nil."""
    tgt = _target([1e-2] * 4)
    base = _S(20, 5, 3, 100)
    single = _cand("body_mode", _S(80, 5, 3, 10), -300)
    undo = _cand("body_mode+suspension", _S(20, 5, 3, 10), -400)
    t = pair_beyond_single(tgt, base, single, undo, DiagnoseOptions())
    assert t["net_removed_over_u_val"] == pytest.approx(0.0) and not t["passes"]
    real = _cand("body_mode+suspension", _S(2, 5, 3, 10), -400)   # below the baseline too: 18 U_c of its gap
    t = pair_beyond_single(tgt, base, single, real, DiagnoseOptions())
    assert t["net_removed_over_u_val"] == pytest.approx(18.0) and t["passes"]

