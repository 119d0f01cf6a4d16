"""The rules of the Maya ASCII reader: time and linear units, how statements and key lists are
read, which curves drive which marker coordinate, one even frame grid, and every scene it
refuses with the whole message (the file's path first, then what is wrong)."""

from __future__ import annotations

import numpy as np
import pytest
from test_capture import maya_scene

from wcme import capture as cap
from wcme.capture import maya


@pytest.fixture
def values():
    rng = np.random.default_rng(5)
    return {"A": rng.normal(size=(6, 3)), "B": rng.normal(size=(6, 3))}


def _scene(tmp_path, text, name="s.ma"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def _refused(path, **kwargs):
    with pytest.raises(ValueError) as error:
        cap.read_maya_ascii(path, **kwargs)
    return str(error.value)


@pytest.mark.parametrize(
    ("unit", "rate"),
    [("film", 24.0), (' "NTSCF" ', 60.0), ("90fps", 90.0), ("29.97fps", 30000 / 1001), ("12.5fps", 12.5)],
)
def test_time_units_by_name_or_frames_per_second(unit, rate):
    assert maya.maya_time_unit_rate(unit) == pytest.approx(rate, rel=1e-12)


@pytest.mark.parametrize("unit", ["0fps", "fps", "-5fps", "x24fps", "24fpsx", "Xfilm", "'film'", "decade"])
def test_unknown_time_units_are_named(unit):
    with pytest.raises(cap.CaptureError) as error:
        maya.maya_time_unit_rate(unit)
    assert str(error.value) == (
        f"Maya time unit {unit!r} is not known; expected game, film, pal, ntsc, show, palf, ntscf, "
        "sec, millisec or <N>fps"
    )
    with pytest.raises(cap.CaptureError, match=rf"^scene\.ma: Maya time unit {unit!r} is not known"):
        maya.maya_time_unit_rate(unit, "scene.ma")


def test_current_unit_flags_in_both_spellings():
    assert maya._maya_current_unit('currentUnit -l "millimeter" -a degree -t ntsc', "p") == (
        "millimeter",
        "ntsc",
    )
    assert maya._maya_current_unit("currentUnit -linear inch -time pal", "p") == ("inch", "pal")
    assert maya._maya_current_unit("currentUnit -a degree", "p") == (None, None)


def test_statements_split_at_semicolons_outside_strings():
    statements, trailing = maya._maya_statements(
        '// a comment; with a semicolon\na "x;y" 1;\n  // indented comment;\nb \\"q\\";c 2; tail'
    )
    assert statements == ['a "x;y" 1', 'b \\"q\\"', "c 2"]
    assert trailing == "tail"
    statements, trailing = maya._maya_statements('b "say \\"hi";c 1;d "open;string')
    assert statements == ['b "say \\"hi"', "c 1"]  # an escaped quote does not close the string
    assert trailing == 'd "open;string'


def test_scenes_are_read_in_their_units_and_the_callers_unit_wins(tmp_path, values):
    times = np.arange(6.0) * 2 + 10
    path = _scene(tmp_path, maya_scene(values, times=times, linear="millimeter", time="ntsc"))
    capture = cap.read_maya_ascii(path)
    assert capture.frame_rate == 15.0 and capture.start_time == pytest.approx(10 / 30)
    np.testing.assert_allclose(capture.points[:, 0], values["A"] / 1000)
    assert capture.marker_names == ["A", "B"] and capture.source == "s.ma"
    np.testing.assert_allclose(cap.read_maya_ascii(path, units="m").points[:, 1], values["B"])


def test_curves_without_a_size_declaration_or_range_are_read_in_order(tmp_path, values):
    text = maya_scene(values, times=np.arange(6.0), chunk=6, declare_size=True)
    text = text.replace('".ktv[0:5]"', '".ktv"')  # the keys count from 0 to the declared size
    capture = cap.read_maya_ascii(_scene(tmp_path, text))
    np.testing.assert_allclose(capture.points[:, 1], values["B"] / 100)


def test_a_key_list_that_starts_later_counts_from_its_start(tmp_path, values):
    text = maya_scene(values, times=np.arange(6.0), chunk=3)
    text = text.replace('".ktv[3:5]"', '".ktv[3]"')
    capture = cap.read_maya_ascii(_scene(tmp_path, text))
    assert capture.n_frames == 6


def test_keys_listed_out_of_time_order_are_sorted(tmp_path, values):
    text = maya_scene(values, times=np.arange(6.0), chunk=3)
    lines = text.splitlines()
    firsts = [i for i, line in enumerate(lines) if '".ktv[0:2]"' in line]
    for i in firsts:  # the second key list before the first
        lines[i], lines[i + 1] = lines[i + 1], lines[i]
    capture = cap.read_maya_ascii(_scene(tmp_path, "\n".join(lines) + "\n"))
    np.testing.assert_allclose(capture.points[:, 0], values["A"] / 100)


def test_key_lists_that_are_refused(tmp_path, values):
    base = maya_scene(values, times=np.arange(6.0), chunk=3)
    cases = [
        (
            base.replace('".ktv[3:5]"  3.0', '".ktv[3:5]"  three', 1),
            "curve 'A_translateX' has a key list that is not numbers",
        ),
        (
            base.replace('".ktv[3:5]"  3.0 ', '".ktv[3:5]"  ', 1),
            "curve 'A_translateX' has an odd number of values in a key list (time-value pairs expected; "
            "truncated file?)",
        ),
        (
            base.replace('".ktv[3:5]"', '".ktv[3:4]"', 1),
            "curve 'A_translateX' declares keys [3:4] but lists 3 (truncated file?)",
        ),
        (
            base.replace('setAttr -s 6 ".ktv"', 'setAttr -s 7 ".ktv"', 1),
            "curve 'A_translateX' declares 7 keys but holds 6 (truncated file?)",
        ),
    ]
    for index, (text, message) in enumerate(cases):
        path = _scene(tmp_path, text, name=f"k{index}.ma")
        assert _refused(path) == f"{path}: {message}"


def test_scenes_that_are_refused(tmp_path, values):
    base = maya_scene(values, times=np.arange(6.0))
    path = _scene(tmp_path, base.replace("// End of test.ma\n", ""), name="open.ma")
    assert _refused(path) == (
        f"{path}: has no closing '// End of <name>.ma' line, which Maya writes last; the file looks "
        "truncated (copy it again)"
    )
    path = _scene(tmp_path, 'createNode transform -n "x";\nsetAttr ".t" 1 2', name="tail.ma")
    assert (
        _refused(path)
        == f"{path}: ends inside a statement ('setAttr \".t\" 1 2'...); the file looks truncated"
    )
    path = _scene(
        tmp_path, base.replace('createNode animCurveTL -n "A_translateX"', "createNode animCurveTL")
    )
    assert _refused(path) == f"{path}: an animCurveTL node has no name ('createNode animCurveTL')"


def test_bytes_that_are_not_utf8_in_a_scene_are_harmless(tmp_path, values):
    text = maya_scene(values, times=np.arange(6.0)).replace("//Name: test.ma", "//Name: caf\xe9.ma")
    path = tmp_path / "latin.ma"
    path.write_bytes(text.encode("latin-1"))
    assert cap.read_maya_ascii(path).marker_names == ["A", "B"]
