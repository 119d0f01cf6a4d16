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


def _curves(curves, *, head="currentUnit -l centimeter -t film;", size=True, extra=(), connect=None):
    """A scene of animCurveTL nodes: ``{curve name: [(time, value), ...]}``; ``connect`` maps a
    curve to the attribute it drives (``"|grp|A.tx"``), written as ``connectAttr``."""
    lines = ["//Maya ASCII 2020 scene", head]
    for name, keys in curves.items():
        lines.append(f'createNode animCurveTL -n "{name}";')
        if size:
            lines.append(f'\tsetAttr -s {len(keys)} ".ktv";')
        if keys:
            pairs = " ".join(f"{t!r} {v!r}" for t, v in keys)
            lines.append(f'\tsetAttr ".ktv[0:{len(keys) - 1}]"  {pairs};')
    for curve, target in (connect or {}).items():
        lines.append(f'connectAttr "|anim|{curve}.output" "{target}";')
    lines += list(extra)
    lines.append("// End of s.ma")
    return "\n".join(lines) + "\n"


def _marker(name, keys):
    return {f"{name}_translate{axis}": [(t, v + i) for t, v in keys] for i, axis in enumerate("XYZ")}


KEYS = [(0.0, 1.0), (1.0, 2.0), (2.0, 3.0)]


def test_a_scene_read_through_its_connections(tmp_path):
    curves = {"c1": KEYS, "c2": KEYS, "c3": KEYS, "other": KEYS}
    connect = {"c1": "|grp|Nose.tx", "c2": "|grp|Nose.translateY", "c3": "Nose.TZ", "other": "Nose.rx"}
    capture = cap.read_maya_ascii(_scene(tmp_path, _curves(curves, connect=connect)))
    assert capture.marker_names == ["Nose"] and capture.frame_rate == 24.0
    np.testing.assert_allclose(capture.points[:, 0], np.array([[1, 1, 1], [2, 2, 2], [3, 3, 3]]) / 100)


def test_a_curve_that_drives_no_translation_is_skipped(tmp_path):
    curves = {"spin": KEYS, **_marker("A", KEYS)}
    capture = cap.read_maya_ascii(_scene(tmp_path, _curves(curves, connect={"spin": "A.rotateX"})))
    assert capture.marker_names == ["A"]


def test_the_frame_rate_keeps_six_decimals_and_points_between_keys_are_missing(tmp_path):
    keys = [(0.0, 1.0), (1.0, 2.0), (2.0, 3.0), (4.0, 4.0)]  # no key at frame 3
    text = _curves(_marker("A", keys), head="currentUnit -l centimeter -t ntsc;", size=False)
    capture = cap.read_maya_ascii(_scene(tmp_path, text))
    assert capture.frame_rate == 30.0 and capture.n_frames == 5 and capture.missing[3, 0]
    text = _curves(_marker("A", KEYS), head="currentUnit -l centimeter -t 29.97fps;")
    assert cap.read_maya_ascii(_scene(tmp_path, text, name="d.ma")).frame_rate == 29.97003


def test_scenes_refused_for_their_curves(tmp_path):
    three = {**_marker("A", KEYS)}
    cases = [
        (
            {},
            "holds no marker curves (animCurveTL nodes driving translateX|Y|Z); is it a motion-capture "
            "scene?",
        ),
        (
            {**three, "A_tX": KEYS},
            "marker 'A' has two curves for axis x ('A_translateX' and 'A_tX')",
        ),
        ({"A_translateY": KEYS}, "marker 'A' has no translateX/Z curve (truncated file?)"),
        (
            {"A_translateX": KEYS, "A_translateZ": KEYS},
            "marker 'A' has no translateY curve (truncated file?)",
        ),
        ({**three, "A_translateY": []}, "curve 'A_translateY' has no keys"),
        (
            {**three, "A_translateZ": KEYS[:2]},
            "curves of unequal length for marker 'A': A_translateX has 3 keys, A_translateY has 3 keys, "
            "A_translateZ has 2 keys",
        ),
        (
            {**three, "A_translateY": [(0.0, 1.0), (1.0, 2.0), (3.0, 3.0)]},
            "the X, Y and Z curves of marker 'A' have different key times",
        ),
        (
            {**three, "A_translateZ": [(0.0, 1.0), (1.0, 2.0), (3.0, 3.0)]},
            "the X, Y and Z curves of marker 'A' have different key times",
        ),
        ({**_marker("A", [(0.0, 1.0), (0.0, 2.0)])}, "a curve has two keys at the same time"),
        ({**_marker("A", [(1.0, 1.0)])}, "every curve has a single key, so no frame rate can be found"),
        (
            {**three, **_marker("B", [(0.0, 1.0), (1.5, 2.0), (2.0, 3.0)])},
            "key times of marker 'B' are not on an even grid of frames 1 film apart",
        ),
        (
            {**_marker("A", [(0.0, 1.0), (1.0, 2.0), (2.0, 3.0), (3.0, 3.0), (1000.0, 3.0)])},
            "its key times span 1,001 frames of 1 film but only 5 of them have keys (a key far from the "
            "others, at 1000 film?); remove the stray key",
        ),
    ]
    for index, (curves, message) in enumerate(cases):
        path = _scene(tmp_path, _curves(curves, size=False), name=f"c{index}.ma")
        assert _refused(path) == f"{path}: {message}", message


def test_a_declared_size_is_checked_against_the_keys(tmp_path):
    text = _curves(_marker("A", KEYS)).replace('setAttr -s 3 ".ktv";', 'setAttr -s 4 ".ktv";', 1)
    path = _scene(tmp_path, text)
    assert _refused(path) == f"{path}: curve 'A_translateX' declares 4 keys but holds 3 (truncated file?)"
    text = _curves(_marker("A", KEYS)).replace('".ktv[0:2]"', '".ktv[1:3]"', 1)
    path = _scene(tmp_path, text, name="shifted.ma")
    assert _refused(path) == f"{path}: curve 'A_translateX' declares 3 keys but holds 3 (truncated file?)"
    text = _curves(_marker("A", KEYS)).replace('setAttr -s 3 ".ktv";', 'setAttr ".ktv";', 1)
    assert cap.read_maya_ascii(_scene(tmp_path, text, name="nosize.ma")).n_frames == 3


def test_truncated_and_nameless_statements_are_quoted_in_part(tmp_path):
    tail = 'setAttr ".ktv[0:2]" ' + "1 2 " * 30
    path = _scene(tmp_path, "createNode transform;\n" + tail)
    assert (
        _refused(path)
        == f"{path}: ends inside a statement ({tail.strip()[:40]!r}...); the file looks truncated"
    )
    statement = "createNode animCurveTL -p " + '"|a|very|long|parent|path|of|nodes|in|the|scene"'
    path = _scene(tmp_path, _curves(_marker("A", KEYS), extra=[statement + ";"]), name="n.ma")
    assert _refused(path) == f"{path}: an animCurveTL node has no name ({statement[:60]!r})"


def test_the_callers_unit_is_checked_and_names_the_file(tmp_path):
    path = _scene(tmp_path, _curves(_marker("A", KEYS)))
    with pytest.raises(ValueError, match=rf"^{path}: length unit 'zz' is not known"):
        cap.read_maya_ascii(path, units="zz")
    text = _curves(_marker("A", KEYS), head="currentUnit -l parsec -t film;")
    path = _scene(tmp_path, text, name="p.ma")
    with pytest.raises(ValueError, match=rf"^{path}: length unit 'parsec' is not known"):
        cap.read_maya_ascii(path)
    text = _curves(_marker("A", KEYS), head="currentUnit -l cm -t decade;")
    path = _scene(tmp_path, text, name="t.ma")
    with pytest.raises(ValueError, match=rf"^{path}: Maya time unit 'decade' is not known"):
        cap.read_maya_ascii(path)


def test_a_scene_without_a_maya_header_needs_no_closing_line(tmp_path):
    text = (
        _curves(_marker("A", KEYS)).replace("//Maya ASCII 2020 scene\n", "").replace("// End of s.ma\n", "")
    )
    assert cap.read_maya_ascii(_scene(tmp_path, text)).source == "s.ma"


def test_fractional_frames_per_second_and_seconds(tmp_path):
    assert maya.maya_time_unit_rate("0.5fps") == 0.5
    keys = [(0.0, 1.0), (0.03, 2.0), (0.06, 3.0)]
    text = _curves(_marker("A", keys), head="currentUnit -l centimeter -t sec;")
    assert cap.read_maya_ascii(_scene(tmp_path, text)).frame_rate == 33.333333


def test_a_span_of_exactly_the_ratio_is_read(tmp_path):
    keys = [(float(t), 1.0) for t in (0, 1, 2, 3, 4, 10 * 6 - 1)]  # 60 frames, 6 keyed (ratio 10)
    capture = cap.read_maya_ascii(_scene(tmp_path, _curves(_marker("A", keys), size=False)))
    assert capture.n_frames == 60
    keys = [(float(t), 1.0) for t in (0, 1, 2, 3, 4, 60)]  # 61 frames > 10 x 6
    path = _scene(tmp_path, _curves(_marker("A", keys), size=False), name="far.ma")
    assert "its key times span 61 frames" in _refused(path)


def test_units_are_named_as_the_scene_writes_them_less_their_quotes(tmp_path):
    """An unknown unit is quoted in the message as the scene spells it, only the quotes around it
    removed (not other characters, not the quotes kept)."""
    for head, message in [
        ('currentUnit -l "XparsecX" -t film;', "length unit 'XparsecX' is not known"),
        ('currentUnit -l cm -t "XdecadeX";', "Maya time unit 'XdecadeX' is not known"),
        ('currentUnit -l cm -t "decade";', "Maya time unit 'decade' is not known"),
    ]:
        path = _scene(tmp_path, _curves(_marker("A", KEYS), head=head), name="u.ma")
        assert _refused(path).startswith(f"{path}: {message}"), head
    assert maya._maya_current_unit('currentUnit -l "mm" -t "ntsc"', "p") == ("mm", "ntsc")


def test_key_lists_apply_only_to_the_marker_curve_they_follow(tmp_path):
    """A key list before any node, after a node of another type (an animCurveTA, a rotation) or
    after a ``select`` (Maya's way of editing another node) is not a marker curve's."""
    stray = 'setAttr ".ktv[0:2]"  0.0 9.0 1.0 9.0 2.0 9.0;'
    curves = _marker("A", KEYS)
    text = _curves(
        curves,
        head=f"currentUnit -l centimeter -t film;\n{stray}",
        extra=['createNode animCurveTA -n "A_rotateX";', f"\t{stray}", "select -ne :time1;", f"\t{stray}"],
    )
    capture = cap.read_maya_ascii(_scene(tmp_path, text))
    np.testing.assert_allclose(capture.points[:, 0], np.array([[1, 2, 3], [2, 3, 4], [3, 4, 5]]) / 100)
    after_select = _curves(curves, extra=["select -ne :time1;", stray])  # after the last curve
    capture = cap.read_maya_ascii(_scene(tmp_path, after_select, name="select.ma"))
    np.testing.assert_allclose(capture.points[:, 0, 2], [0.03, 0.04, 0.05])
