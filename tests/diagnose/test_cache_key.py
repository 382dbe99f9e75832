"""The simulation cache's key follows the code a run comes from (diagnose.signals._code_digest): a change to a
force law's code gives a new key, an edit of its docstrings does not."""
from drake_railcrash.diagnose import signals

LAW = '''"""A spring (thesis 4.2)."""


def force(x, k):
    """Hooke's law."""
    return -k * x
'''


def _digest(tmp_path, text):
    f = tmp_path / "model" / "forces" / "spring.py"
    f.parent.mkdir(parents=True, exist_ok=True)
    f.write_text(text)
    return signals.source_digest(tmp_path, [f])


def test_a_change_to_the_law_changes_the_digest_and_its_prose_does_not(tmp_path):
    base = _digest(tmp_path, LAW)
    assert _digest(tmp_path, LAW.replace("Hooke's law.", "Linear, as in Table 3-2.")) == base
    assert _digest(tmp_path, LAW.replace("# ", "") + "# a comment\n") == base
    assert _digest(tmp_path, LAW.replace("-k * x", "-k * x * 1.05")) != base
    assert _digest(tmp_path, LAW.replace('    """Hooke\'s law."""\n', "")) == base


def test_the_packaged_force_laws_are_in_the_digest():
    root = signals.Path(signals.__file__).resolve().parents[1]
    files = {p for d in signals.CODE_DIRS for p in (root / d).rglob("*.py")}
    names = {p.name for p in files}
    assert {"wall_impact.py", "crush.py", "coupler.py", "suspension.py", "wheel_rail.py", "simulate.py",
            "preprocess.py", "channels.py"} <= names
    assert len(signals._code_digest()) == 40
