"""A sensor that saturated or a signal that was lost (processing.quality, and the diagnosis leaving such a channel
out: diagnose.signals.process_data).

Independent expectations: a record's noise makes consecutive samples differ, so a run of identical samples is
placed exactly where a clip or a held value was written into an analytic pulse; white noise quantized finer than
its own spread has equal neighbours in about 1/(2 sqrt(pi)) LSB/sigma of its samples (the difference of two
samples has the spread sqrt(2) sigma), so at LSB = sigma / 4 runs of 20 never occur by chance; a noise-free record
(a simulation) and a coarsely quantized one are not judged."""
from types import SimpleNamespace

import numpy as np
import pytest

from drake_railcrash.diagnose.attribution import left_out_notes, make_target
from drake_railcrash.diagnose.signals import DiagnoseOptions, process_data, valid_samples
from drake_railcrash.config.scenario import load_scenario
from drake_railcrash.io.channels import Channel, TestData
from drake_railcrash.processing.quality import defects, flat_runs, lost_tail, shows_noise

G0 = 9.80665
DT = 5e-5
T = -0.05 + DT * np.arange(int(0.5 / DT))
PEAK = 20.0 * G0


def _pulse(t):
    """A half-sine crash pulse of 20 g for 0.1 s from contact (ISO X: deceleration negative)."""
    return np.where((t >= 0.0) & (t <= 0.1), -PEAK * np.sin(np.pi * np.clip(t, 0, 0.1) / 0.1), 0.0)


def _channel(code, values):
    return Channel(code, "", "g", float(T[0]), DT, values)


def _noisy(seed, sd=0.05 * G0):
    return _pulse(T) + sd * np.random.default_rng(seed).standard_normal(T.size)


def test_flat_runs_are_found_with_their_ends():
    x = np.array([1.0, 2, 2, 2, 3, 4, 4, 4, 4, 5])
    assert flat_runs(x, 3) == [(1, 4), (5, 9)]
    assert flat_runs(x, 5) == []


def test_a_working_noisy_channel_has_no_defect():
    for seed in range(50):
        ch = _channel("10VEHCCG0000ACX0", _noisy(seed))
        assert shows_noise(ch, 0.0) and defects(ch, 0.0) == []


def test_a_clip_at_half_the_peak_is_found_where_it_starts_and_ends():
    x = _noisy(1)
    level = 0.5 * PEAK
    clipped = np.clip(x, -level, level)
    (d,) = defects(_channel("10VEHCFR0000ACX0", clipped), 0.0)
    # the half-sine crosses half its peak at t = 0.1/6 and 0.5/6 s (sin = 1/2); noise moves the crossings
    assert d.kind == "saturated" and d.value == -level
    assert d.t_start == pytest.approx(0.1 / 6, abs=2e-4) and d.t_end == pytest.approx(0.5 / 6, abs=2e-4)
    assert lost_tail(_channel("10VEHCFR0000ACX0", clipped), 0.0) is None


def test_a_signal_held_after_80_ms_is_lost_from_then():
    x = _noisy(2)
    k = int(np.searchsorted(T, 0.08))
    x[k:] = x[k]
    (d,) = defects(_channel("10VEHCFR0000ACZ0", x), 0.0)
    assert d.kind == "lost" and d.t_start == pytest.approx(T[k]) and d.t_end == pytest.approx(T[-1])
    assert lost_tail(_channel("10VEHCFR0000ACZ0", x), 0.0) == d


def test_noise_free_and_coarsely_quantized_records_are_not_judged():
    clean = _pulse(T)
    clean[T > 0.2] = 0.0
    assert not shows_noise(_channel("10VEHCCG0000ACX0", clean), 0.0)
    assert defects(_channel("10VEHCCG0000ACX0", clean), 0.0) == []
    sd = 0.05 * G0
    coarse = np.round(_noisy(3, sd) / (2 * sd)) * 2 * sd
    assert not shows_noise(_channel("10VEHCCG0000ACX0", coarse), 0.0)
    for seed in range(20):
        fine = np.round(_noisy(seed, sd) / (sd / 4)) * sd / 4
        ch = _channel("10VEHCCG0000ACX0", fine)
        assert shows_noise(ch, 0.0) and defects(ch, 0.0) == []


def _test(clip=None, hold=None):
    chans = {}
    for i, code in enumerate(("10VEHCCG0000ACX0", "10VEHCFR0000ACX0", "10VEHCFR0000ACZ0")):
        x = _noisy(10 + i) if code[14] == "X" else 0.1 * _noisy(10 + i)
        if code == clip:
            x = np.clip(x, -0.5 * PEAK, 0.5 * PEAK)
        if code == hold:
            x[T >= 0.08] = x[np.searchsorted(T, 0.08)]
        chans[code] = _channel(code, x)
    return TestData("t", "<t>", chans)


def test_the_diagnosis_compares_what_the_defects_leave_and_the_rest_as_it_was():
    """The clipped and the held channel are compared where the defects do not reach through the filters: there
    they are the record without the defects to within 1% of the defect (DEFECT_REACH), and the other channel is
    untouched."""
    opts = DiagnoseOptions()
    plain = process_data(_test(), opts)
    bad = process_data(_test(clip="10VEHCFR0000ACX0", hold="10VEHCFR0000ACZ0"), opts)
    assert plain.defects == {} and bad.left_out == {} and set(bad.y) == set(plain.y)
    assert {c: [d.kind for d in ds] for c, ds in bad.defects.items()} == {"10VEHCFR0000ACX": ["saturated"],
                                                                           "10VEHCFR0000ACZ": ["lost"]}
    assert bad.t0 == plain.t0
    np.testing.assert_array_equal(bad.y["10VEHCCG0000ACX"], plain.y["10VEHCCG0000ACX"])
    for c in bad.defects:
        v = valid_samples(bad, c)
        err = np.abs(bad.y[c] - plain.y[c])
        assert 0.1 < v.mean() < 0.9
        assert err[v].max() <= 0.02 * err.max()
    t = bad.t - 0.0
    assert t[valid_samples(bad, "10VEHCFR0000ACZ")].max() < 0.08
    kept = valid_samples(bad, "10VEHCFR0000ACX")
    assert not kept[(t > 0.1 / 6) & (t < 0.5 / 6)].any() and kept[t > 0.15].all()


def test_the_fit_measures_only_the_samples_compared():
    """Against the record without its defects as the 'simulation', the clipped and held channels' residual
    energies are what the defects leave (under 1e-3 of the channel's energy), and their independent samples are
    counted over the samples compared."""
    opts = DiagnoseOptions()
    sc = load_scenario("single-car")
    plain = make_target(_test(), sc, opts)
    bad = make_target(_test(clip="10VEHCFR0000ACX0", hold="10VEHCFR0000ACZ0"), sc, opts)
    truth = SimpleNamespace(y=plain.p.y)
    S = bad.energies(truth)
    for c in ("10VEHCFR0000ACX", "10VEHCFR0000ACZ"):
        share = float(np.mean(bad.valid[c]))
        assert bad.n_eff[c] == pytest.approx(plain.n_eff[c] * share)
        assert S[c] < 1e-3 * bad.energy[c]
        unmasked = float(np.mean((plain.p.y[c] - bad.p.y[c]) ** 2)) * plain.n_eff[c]
        assert unmasked > 100 * S[c]
    notes = left_out_notes(bad)
    assert len(notes) == 2 and all("left out of the fit" in n for n in notes)
    assert notes[0].startswith("10VEHCFR0000ACX0: ") and "range exceeded" in notes[0]


def test_a_gap_read_from_the_test_holds_nothing_of_its_defects():
    """The flexibility's data grid reads a ringing frequency from test - baseline: where a defect reaches, the
    test's samples are the baseline's, so that difference is zero there, and elsewhere it is the test's."""
    target = make_target(_test(clip="10VEHCFR0000ACX0"), load_scenario("single-car"), DiagnoseOptions())
    base = {c: np.zeros(len(target.p.t) + 5) for c in target.codes}
    y = target.test_where_compared(base)
    v = target.valid["10VEHCFR0000ACX"]
    assert not np.any(y["10VEHCFR0000ACX"][~v]) and np.array_equal(y["10VEHCFR0000ACX"][v], target.p.y["10VEHCFR0000ACX"][v])
    assert np.array_equal(y["10VEHCCG0000ACX"], target.p.y["10VEHCCG0000ACX"])


def test_a_channel_lost_early_is_left_out_whole():
    x = _test(hold="10VEHCFR0000ACZ0").channels
    z = x["10VEHCFR0000ACZ0"].values.copy()
    z[T >= 0.01] = z[np.searchsorted(T, 0.01)]
    x["10VEHCFR0000ACZ0"] = _channel("10VEHCFR0000ACZ0", z)
    target = make_target(TestData("t", "<t>", x), load_scenario("single-car"), DiagnoseOptions())
    assert "10VEHCFR0000ACZ" not in target.codes and list(target.p.left_out) == ["10VEHCFR0000ACZ"]
    (note,) = left_out_notes(target)
    assert note.startswith("10VEHCFR0000ACZ0: ") and "signal lost" in note and note.endswith("too little of it is left)")


def test_a_defect_after_the_record_processed_keeps_the_channel():
    x = _noisy(4)
    x[T >= 0.4] = x[np.searchsorted(T, 0.4)]
    data = TestData("t", "<t>", {"10VEHCCG0000ACX0": _channel("10VEHCCG0000ACX0", x)})
    p = process_data(data, DiagnoseOptions())
    assert p.left_out == {} and p.defects == {} and "10VEHCCG0000ACX" in p.y
    (d,) = defects(data.channels["10VEHCCG0000ACX0"], p.t0)
    assert lost_tail(data.channels["10VEHCCG0000ACX0"], p.t0) == d and d.t_start == pytest.approx(0.4, abs=DT)


def test_nothing_left_to_compare_is_an_input_error_naming_the_defects():
    from drake_railcrash.errors import InputError
    x = _noisy(5)
    x[T >= 0.005] = x[np.searchsorted(T, 0.005)]
    data = TestData("t", "<t>", {"10VEHCCG0000ACX0": _channel("10VEHCCG0000ACX0", x)})
    with pytest.raises(InputError, match="no channel left to compare: 10VEHCCG0000ACX0: .* identical samples"):
        process_data(data, DiagnoseOptions())


def test_a_left_out_detection_channel_still_fixes_the_simulations_time_zero():
    """Time zero comes from the first exceedance, before the signal is lost: the simulation is still given that
    channel's station to find its own time zero from, and compares only the channels kept."""
    opts = DiagnoseOptions(eval_s=0.1)
    x = _test().channels
    a = x["10VEHCCG0000ACX0"].values.copy()
    a[T >= 0.003] = a[np.searchsorted(T, 0.003)]
    x["10VEHCCG0000ACX0"] = _channel("10VEHCCG0000ACX0", a)
    target = make_target(TestData("t", "<t>", x), load_scenario("single-car"), opts)
    assert target.detect == "10VEHCCG0000ACX" and "10VEHCCG0000ACX" not in target.codes
    assert "10VEHCCG0000ACX" in target.stations
    sim = target.simulate(load_scenario("single-car"), {}, opts)
    assert set(sim.y) == set(target.codes) == {"10VEHCFR0000ACX", "10VEHCFR0000ACZ"}
    assert sim.t0 == pytest.approx(0.0, abs=2e-3)


def test_the_report_shades_the_samples_not_compared(monkeypatch):
    """The diagnosis report's overlay shades, on the channel with a defect only, the span its mask leaves out."""
    from drake_railcrash.diagnose import report
    opts = DiagnoseOptions(eval_s=0.2)
    sc = load_scenario("single-car")
    target = make_target(_test(clip="10VEHCFR0000ACX0"), sc, opts)
    d = SimpleNamespace(target=target, scenario=sc, baseline={"nuisance": {}}, best=lambda: None, options=opts,
                        verdict="none")
    figs = []
    monkeypatch.setattr(report, "png_bytes", lambda fig, dpi: figs.append(fig) or b"png")
    report._overlays(d)
    (fig,) = figs
    shaded = {ax.get_ylabel(): [c for c in ax.collections] for ax in fig.axes}
    assert [k for k, v in shaded.items() if v] == ["10VEHCFR0000ACX"]
    (poly,) = shaded["10VEHCFR0000ACX"]
    xs = np.concatenate([p.vertices[:, 0] for p in poly.get_paths()])
    out = target.p.t[~target.valid["10VEHCFR0000ACX"]]
    assert xs.min() == pytest.approx(out.min(), abs=1e-3) and xs.max() == pytest.approx(out.max(), abs=1e-3)
