"""Reading a full-scale test that records more than the model simulates (io.channels.reading_of, read_test).

Independent expectations: pyisomme's code table (RED B 1.6.2 channel_codes.xml) for what each component
means; the same test written without the extra channels, or with its own codes, for the values read.
"""

import numpy as np
import pyisomme
import pytest

from drake_railcrash.errors import InputError
from drake_railcrash.io.channels import (
    Channel,
    channel_code,
    channel_notes,
    reading_of,
    readings_of,
)
from drake_railcrash.io.isomme import read_test, write_csv, write_isomme

G0 = 9.80665
ACX = "10VEHCCG0000ACX0"


def _channels():
    t = np.arange(200) * 1e-4
    return [Channel(ACX, "car 1 CG", "g", -0.002, 1e-4, -20 * G0 * np.sin(40 * t)),
            Channel(channel_code(1, direction="Z"), "car 1 CG vertical", "g", -0.002, 1e-4, 3 * G0 * np.cos(90 * t)),
            Channel(channel_code(1, dimension="VE"), "car 1 velocity", "m/s", -0.002, 1e-4, 15.0 - 100 * t)]


def _add(folder, code, unit, values, name="added"):
    """Append a channel to an ISO-MME folder by hand (write_isomme writes only the package's own codes)."""
    stem = folder.name
    chn = folder / "Channel" / f"{stem}.chn"
    text = chn.read_text()
    n = int(text.split("Number of channels", 1)[1].split(":", 1)[1].split()[0]) + 1
    text = text.replace(f":{n - 1}\n", f":{n}\n", 1) + f"Name of channel {n:03d}         :{code} / {name}\n"
    chn.write_text(text)
    body = "\n".join(repr(float(v)) for v in values)
    (folder / "Channel" / f"{stem}.{n:03d}").write_text(
        f"Name of the channel         :{name}\nChannel code                :{code}\nUnit                        :{unit}\n"
        f"Reference channel           :implicit\nTime of first sample        :-0.002\n"
        f"Sampling interval           :0.0001\nNumber of samples           :{len(values)}\n{body}\n")


def _recode(folder, number, old, new, negate=False):
    f = folder / "Channel" / f"{folder.name}.{number:03d}"
    lines = f.read_text().splitlines()
    head = [ln.replace(old, new) for ln in lines if ":" in ln]
    values = [(-1.0 if negate else 1.0) * float(ln) for ln in lines if ":" not in ln and ln.strip()]
    f.write_text("\n".join(head + [repr(v) for v in values]) + "\n")
    chn = folder / "Channel" / f"{folder.name}.chn"
    chn.write_text(chn.read_text().replace(old, new))


@pytest.mark.parametrize("code, component", [
    ("11HEAD0000H3ACXA", "Main Location"),      # occupant head, front left seat
    ("10VEHCCG0000AVY0", "Physical Dimension"),  # pitch rate
    ("10VEHCCG0000STX0", "Physical Dimension"),  # strain
    ("10VEHCCG0000ACR0", "Direction"),           # resultant
    ("10VEHCCG0000ACXQ", "Filter Class"),        # prefiltered below CFC 60: cannot be brought to CFC 60-180
    ("D0HEAD0000H3ACXA", "Test Object"),         # a dummy as its own test object
    ("S0VEHCCG0000ACX0", "Test Object"),         # a sled
])
def test_other_quantities_are_not_read_and_say_why(code, component):
    r = reading_of(code)
    assert r.code is None
    description = pyisomme.Code(code).get_info()[component]
    assert r.note.startswith(f"{component.lower()} ") and f"({description})" in r.note


@pytest.mark.parametrize("code, read_as, sign", [
    ("10VEHCCG0000ACXP", "10VEHCCG0000ACX0", 1.0),
    ("10VEHCCG0000ACXH", "10VEHCCG0000ACXD", 1.0),
    ("10VEHCCG0000ACXE", "10VEHCCG0000ACXA", 1.0),
    ("10VEHCCG0000AC1G", "10VEHCCG0000ACXC", -1.0),
    ("20VEHCFR0000DS2F", "20VEHCFR0000DSYB", -1.0),
    ("B0FBAR000000FO10", "B0FBAR000000FOX0", -1.0),
    (ACX, ACX, 1.0),
])
def test_older_cfc_letters_prefiltered_data_and_opposite_axes_are_recoded(code, read_as, sign):
    r = reading_of(code)
    assert (r.code, r.sign) == (read_as, sign)
    # the classes pyisomme's table gives the two letters are the same CFC (or raw data)
    was, now = pyisomme.Code(code).get_info(), pyisomme.Code(read_as).get_info()
    assert was["Filter Class"].split()[:2] == now["Filter Class"].split()[:2] or code[15] == "P"


def test_codes_iso_does_not_define_are_defects():
    for code, words in [("10QQQQCG0000ACX0", "Main Location"), ("10VEHCCG0000XXX0", "Physical Dimension"),
                        ("10VEHCQQ0000ACX0", "Fine Location 1")]:
        with pytest.raises(InputError, match=f"not defined by ISO/TS 13499: {words}"):
            reading_of(code)
    with pytest.raises(InputError, match="FBAR goes with test object 'B'"):
        reading_of("10FBAR000000FOX0")
    with pytest.raises(InputError, match="16 characters"):
        reading_of("10VEHCCG0000ACX")


def test_a_code_the_test_holds_itself_is_read_before_one_recoded_to_it():
    readings, unread, recoded = readings_of(["10VEHCCG0000ACXP", ACX, "10VEHCCG0000ACXH", "10VEHCCG0000AC1H"])
    assert set(readings) == {ACX, "10VEHCCG0000ACXH"}
    assert readings["10VEHCCG0000ACXH"].code == "10VEHCCG0000ACXD"
    assert unread == {"10VEHCCG0000ACXP": f"read as {ACX}, which the test holds already",
                      "10VEHCCG0000AC1H": "read as 10VEHCCG0000ACXD, which the test holds already"}
    assert list(recoded) == ["10VEHCCG0000ACXH"]


def test_a_test_with_occupant_rotation_and_strain_channels_reads_as_without_them(tmp_path):
    plain = read_test(write_isomme(tmp_path / "a", "T", _channels()))
    folder = write_isomme(tmp_path / "b", "T", _channels())
    extra = {"11HEAD0000H3ACXA": "g", "10VEHCCG0000AVY0": "rad/s", "10VEHCCG0000STX0": "m/m",
             "10VEHCCG0000ACR0": "g"}
    for code, unit in extra.items():
        _add(folder, code, unit, np.linspace(0.0, 1.0, 200))
    full = read_test(folder, required=["10VEHC??0000ACX?"])
    assert list(full.channels) == list(plain.channels)
    for code, ch in plain.channels.items():
        np.testing.assert_array_equal(full.channels[code].values, ch.values)
        assert (full.channels[code].t0, full.channels[code].dt) == (ch.t0, ch.dt)
    assert list(full.unread) == list(extra)
    notes = channel_notes(full)
    assert len(notes) == 1 and all(code in notes[0] for code in extra) and notes[0].startswith("4 channel(s)")


def test_a_prefiltered_opposite_axis_channel_reads_as_the_package_code(tmp_path):
    plain = read_test(write_isomme(tmp_path / "a", "T", _channels()))
    folder = write_isomme(tmp_path / "b", "T", _channels())
    _recode(folder, 1, ACX, "10VEHCCG0000AC1P", negate=True)
    data = read_test(folder)
    np.testing.assert_allclose(data.channels[ACX].values, plain.channels[ACX].values, rtol=0, atol=1e-12)
    assert data.recoded == {"10VEHCCG0000AC1P": reading_of("10VEHCCG0000AC1P").note + f": {ACX}"}
    assert "recoded" in channel_notes(data)[0]


def test_csv_reads_the_same_way(tmp_path):
    chans = _channels()
    p = write_csv(tmp_path / "t.csv", chans)
    text = p.read_text().splitlines()
    header = text[0].replace(ACX, "10VEHCCG0000AC1P") + ",11HEAD0000H3ACXA"
    rows = [text[1] + ",g"] + [f"{r},0.5" for r in text[2:]]
    for i, r in enumerate(rows[1:], 1):
        cells = r.split(",")
        cells[1] = repr(-float(cells[1]))
        rows[i] = ",".join(cells)
    q = tmp_path / "u.csv"
    q.write_text("\n".join([header, *rows]) + "\n")
    a, b = read_test(p), read_test(q)
    assert list(b.channels) == list(a.channels)
    np.testing.assert_allclose(b.channels[ACX].values, a.channels[ACX].values, rtol=0, atol=1e-12)
    assert list(b.unread) == ["11HEAD0000H3ACXA"] and list(b.recoded) == ["10VEHCCG0000AC1P"]
