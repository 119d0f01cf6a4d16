"""Capture readers: the real AnimFace clips, round trips, and every kind of bad file."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st

import wcme
from wcme import capture as cap
from wcme import datasets

CLIPS = {"jaw": 1590, "cheeks": 1499, "eyebrows": 902}


# --------------------------------------------------------------------------- helpers


def maya_scene(
    markers,
    *,
    times,
    linear="centimeter",
    time="film",
    connect=True,
    curve_names=None,
    chunk=3,
    declare_size=True,
):
    """Text of a small Maya ASCII scene with one animCurveTL per marker axis.

    markers : dict name -> (K, 3) values in the scene's linear unit
    times : (K,) key times in the scene's time unit, or dict name -> times
    """
    lines = [
        "//Maya ASCII 2017ff05 scene",
        "//Name: test.ma",
        'requires maya "2017ff05";',
        f"currentUnit -l {linear} -a degree -t {time};",
        'fileInfo "application" "maya";',
        'createNode transform -n "MoCapData";',
        '\trename -uid "1D4F8D9C";',
    ]
    connections = []
    for name, values in markers.items():
        key_times = times[name] if isinstance(times, dict) else times
        lines += [f'createNode transform -n "{name}" -p "MoCapData";']
        for axis, letter in enumerate("XYZ"):
            curve = (curve_names or {}).get((name, letter), f"{name}_translate{letter}")
            lines += [f'createNode animCurveTL -n "{curve}";', '\tsetAttr ".tan" 18;']
            if declare_size:
                lines.append(f'\tsetAttr -s {len(key_times)} ".ktv";')
            for start in range(0, len(key_times), chunk):
                stop = min(start + chunk, len(key_times)) - 1
                pairs = " ".join(
                    f"{float(t)!r} {float(v)!r}"
                    for t, v in zip(key_times[start : stop + 1], values[start : stop + 1, axis])
                )
                lines.append(f'\tsetAttr ".ktv[{start}:{stop}]"  {pairs};')
            connections.append(f'connectAttr "{curve}.o" "{name}.t{letter.lower()}";')
    lines.append('createNode script -n "uiConfigurationScriptNode";')
    lines.append('\tsetAttr ".b" -type "string" "// a script; with semicolons; inside";')
    if connect:
        lines += connections
    lines.append("// End of test.ma")
    return "\n".join(lines) + "\n"


def small_capture(rng, n_frames=12, n_markers=4, rate=60.0, missing=True):
    points = rng.uniform(-0.2, 0.2, (n_frames, n_markers, 3))
    if missing:
        points[3, 1] = np.nan
        points[7, 0] = np.nan
    names = [f"M{i}" for i in range(n_markers)]
    return wcme.Capture(points=points, marker_names=names, frame_rate=rate, source="small")


@pytest.fixture
def scene_values(rng):
    return {"A": rng.normal(size=(6, 3)), "B": rng.normal(size=(6, 3)), "C": rng.normal(size=(6, 3))}


# --------------------------------------------------------------------------- the real clips


@pytest.mark.parametrize("clip", CLIPS)
def test_real_clip_reads_as_41_markers_in_metres_at_60_hz(clip):
    if not datasets.is_available(clip):
        pytest.skip(
            f"AnimFace {clip} clip not available locally (set {datasets.ENV_VAR} or "
            "provide ../shared/data/animface)"
        )
    capture = wcme.read_capture(datasets.fetch(clip, download=False))
    assert capture.points.shape == (CLIPS[clip], 41, 3)
    assert capture.frame_rate == 60.0
    assert capture.source == datasets.file_name(clip)
    assert set(datasets.SKULL_MARKERS) <= set(capture.marker_names)
    assert capture.marker_names[:3] == ["ForeHead_M", "ForeHead_L", "ForeHead_R"]
    assert "Rcheek_Up" in capture.marker_names  # the driven node's name, not the curve's
    assert np.isfinite(capture.points).all()
    # Metres: a face about 14 cm wide, markers about 0.6-0.9 m above the scene's origin.
    width = np.ptp(capture.points[0, :, 0])
    assert 0.10 < width < 0.20
    assert 0.5 < np.median(capture.points[..., 1]) < 1.0
    # Markers move smoothly at 60 Hz: a frame-to-frame step is well under a centimetre.
    assert np.abs(np.diff(capture.points, axis=0)).max() < 0.01


# --------------------------------------------------------------------------- Maya ASCII


@pytest.mark.parametrize(
    "time_unit, step, rate",
    [
        ("film", 0.4, 60.0),
        ("ntsc", 1.0, 30.0),
        ("ntscf", 1.0, 60.0),
        ("pal", 1.0, 25.0),
        ("game", 1.0, 15.0),
        ("100fps", 1.0, 100.0),
        ("sec", 0.01, 100.0),
        ("film", 1.0, 24.0),
    ],
)
def test_maya_time_unit_sets_frame_rate(tmp_path, scene_values, time_unit, step, rate):
    path = tmp_path / "scene.ma"
    path.write_text(maya_scene(scene_values, times=np.arange(6) * step + 2 * step, time=time_unit))
    capture = wcme.read_capture(path)
    assert capture.frame_rate == pytest.approx(rate)
    assert capture.start_time == pytest.approx(2 / rate)
    assert capture.n_frames == 6


@pytest.mark.parametrize(
    "linear, metres", [("centimeter", 0.01), ("mm", 0.001), ("m", 1.0), ("in", 0.0254), ("foot", 0.3048)]
)
def test_maya_linear_unit_is_honoured(tmp_path, scene_values, linear, metres):
    path = tmp_path / "scene.ma"
    path.write_text(maya_scene(scene_values, times=np.arange(6.0), linear=linear))
    capture = wcme.read_capture(path)
    assert capture.marker_names == ["A", "B", "C"]
    np.testing.assert_allclose(capture.points[:, 0], scene_values["A"] * metres, rtol=1e-12)
    np.testing.assert_allclose(capture.points[:, 2], scene_values["C"] * metres, rtol=1e-12)


def test_maya_units_argument_overrides_the_scene(tmp_path, scene_values):
    path = tmp_path / "scene.ma"
    path.write_text(maya_scene(scene_values, times=np.arange(6.0), linear="centimeter"))
    capture = cap.read_maya_ascii(path, units="mm")
    np.testing.assert_allclose(capture.points[:, 1], scene_values["B"] * 1e-3)


def test_maya_default_units_without_current_unit(tmp_path, scene_values):
    text = maya_scene(scene_values, times=np.arange(6) * 0.4)
    text = "\n".join(line for line in text.splitlines() if not line.startswith("currentUnit"))
    path = tmp_path / "scene.ma"
    path.write_text(text)
    capture = wcme.read_capture(path)  # Maya's defaults: centimetre, film
    assert capture.frame_rate == pytest.approx(60.0)
    np.testing.assert_allclose(capture.points[:, 0], scene_values["A"] * 0.01)


def test_maya_missing_keys_become_nan(tmp_path, scene_values):
    times = {"A": np.arange(6.0), "B": np.delete(np.arange(6.0), [2, 3]), "C": np.arange(1.0, 6.0)}
    values = {
        "A": scene_values["A"],
        "B": np.delete(scene_values["B"], [2, 3], axis=0),
        "C": scene_values["C"][1:],
    }
    path = tmp_path / "gaps.ma"
    path.write_text(maya_scene(values, times=times, time="ntsc"))
    capture = wcme.read_capture(path)
    assert capture.frame_rate == 30.0
    missing = capture.missing
    assert missing[:, 0].sum() == 0
    assert list(np.flatnonzero(missing[:, 1])) == [2, 3]
    assert list(np.flatnonzero(missing[:, 2])) == [0]
    np.testing.assert_allclose(capture.points[4, 1], scene_values["B"][4] * 0.01)


def test_maya_curves_found_through_connections(tmp_path, scene_values):
    names = {(m, a): f"animCurveTL{i}{a}" for i, m in enumerate(scene_values) for a in "XYZ"}
    path = tmp_path / "renamed.ma"
    path.write_text(maya_scene(scene_values, times=np.arange(6.0), curve_names=names))
    capture = wcme.read_capture(path)
    assert capture.marker_names == ["A", "B", "C"]
    np.testing.assert_allclose(capture.points[:, 1], scene_values["B"] * 0.01)


def test_maya_curves_found_by_name_without_connections(tmp_path, scene_values):
    path = tmp_path / "unconnected.ma"
    path.write_text(maya_scene(scene_values, times=np.arange(6.0), connect=False))
    assert wcme.read_capture(path).marker_names == ["A", "B", "C"]


def test_maya_without_marker_curves_fails_naming_file(tmp_path):
    path = tmp_path / "empty_scene.ma"
    path.write_text(
        "//Maya ASCII\ncurrentUnit -l centimeter -t film;\n"
        'createNode transform -n "persp";\n\tsetAttr ".v" no;\n// End of empty_scene.ma\n'
    )
    with pytest.raises(ValueError, match=r"empty_scene\.ma.*no marker curves"):
        wcme.read_capture(path)


def test_maya_curves_of_unequal_length_fail(tmp_path, scene_values):
    text = maya_scene(scene_values, times=np.arange(6.0), chunk=6, declare_size=False)
    # Drop the last key of B's Y curve only.
    lines = text.splitlines()
    for i, line in enumerate(lines):
        if line.startswith('createNode animCurveTL -n "B_translateY"'):
            key_line = lines[i + 2]
            head, values = key_line.split('"  ')
            lines[i + 2] = (
                head.replace("[0:5]", "[0:4]") + '"  ' + " ".join(values.rstrip(";").split()[:-2]) + ";"
            )
    path = tmp_path / "unequal.ma"
    path.write_text("\n".join(lines))
    with pytest.raises(ValueError, match=r"unequal\.ma.*unequal length.*'B'"):
        wcme.read_capture(path)


def test_maya_key_count_not_matching_declared_size_fails(tmp_path, scene_values):
    text = maya_scene(scene_values, times=np.arange(6.0), chunk=3)
    text = text.replace('setAttr ".ktv[3:5]"', 'setAttr ".ktv[3:4]"', 1)
    path = tmp_path / "range.ma"
    path.write_text(text)
    with pytest.raises(ValueError, match=r"range\.ma.*declares keys \[3:4\]"):
        wcme.read_capture(path)


@pytest.mark.parametrize("fraction", [0.3, 0.5, 0.8, 0.97])
def test_truncated_maya_file_fails(tmp_path, scene_values, fraction):
    text = maya_scene(scene_values, times=np.arange(6.0))
    path = tmp_path / "cut.ma"
    path.write_text(text[: int(len(text) * fraction)])
    with pytest.raises(ValueError, match=r"cut\.ma"):
        wcme.read_capture(path)


def test_maya_keys_off_an_even_grid_fail(tmp_path, scene_values):
    path = tmp_path / "uneven.ma"
    path.write_text(maya_scene(scene_values, times=np.array([0, 1, 2, 3.5, 4, 5.0])))
    with pytest.raises(ValueError, match=r"uneven\.ma.*even grid"):
        wcme.read_capture(path)


def test_maya_unknown_units_fail(tmp_path, scene_values):
    path = tmp_path / "units.ma"
    path.write_text(maya_scene(scene_values, times=np.arange(6.0), time="lightyears"))
    with pytest.raises(ValueError, match=r"units\.ma.*time unit 'lightyears'"):
        wcme.read_capture(path)
    path.write_text(maya_scene(scene_values, times=np.arange(6.0), linear="furlong"))
    with pytest.raises(ValueError, match=r"units\.ma.*length unit 'furlong'"):
        wcme.read_capture(path)


# --------------------------------------------------------------------------- C3D, TRC, CSV


@pytest.mark.parametrize("units", ["mm", "m", "cm"])
def test_c3d_round_trip_honours_point_units(tmp_path, rng, units):
    capture = small_capture(rng)
    path = cap.write_c3d(tmp_path / "take.c3d", capture, units=units)
    back = wcme.read_capture(path)
    assert back.marker_names == capture.marker_names
    assert back.frame_rate == capture.frame_rate
    np.testing.assert_array_equal(back.missing, capture.missing)
    # C3D stores 32-bit floats.
    np.testing.assert_allclose(back.points, capture.points, atol=1e-6, equal_nan=True)
    import ezc3d

    assert ezc3d.c3d(str(path))["parameters"]["POINT"]["UNITS"]["value"] == [units]


def test_c3d_units_argument_overrides_the_file(tmp_path, rng):
    capture = small_capture(rng, missing=False)
    path = cap.write_c3d(tmp_path / "take.c3d", capture, units="mm")
    back = wcme.read_capture(path, units="m")
    np.testing.assert_allclose(back.points, capture.points * 1000, rtol=1e-6)


def test_truncated_and_junk_c3d_fail(tmp_path, rng):
    capture = small_capture(rng, n_frames=400, n_markers=10, missing=False)
    path = cap.write_c3d(tmp_path / "full.c3d", capture)
    data = path.read_bytes()
    cut = tmp_path / "cut.c3d"
    cut.write_bytes(data[: len(data) - 20000])
    with pytest.raises(ValueError, match=r"cut\.c3d.*truncated"):
        wcme.read_capture(cut)
    junk = tmp_path / "junk.c3d"
    junk.write_bytes(b"not a c3d file at all")
    with pytest.raises(ValueError, match=r"junk\.c3d.*not a readable C3D"):
        wcme.read_capture(junk)


@pytest.mark.parametrize("units", ["mm", "m"])
def test_trc_round_trip(tmp_path, rng, units):
    capture = small_capture(rng)
    path = cap.write_trc(tmp_path / "take.trc", capture, units=units)
    back = wcme.read_capture(path)
    assert back.marker_names == capture.marker_names
    assert back.frame_rate == capture.frame_rate
    np.testing.assert_allclose(back.points, capture.points, rtol=1e-12, equal_nan=True)


def test_truncated_trc_fails(tmp_path, rng):
    path = cap.write_trc(tmp_path / "take.trc", small_capture(rng))
    text = path.read_text()
    (tmp_path / "rows.trc").write_text("\n".join(text.splitlines()[:-3]) + "\n")
    with pytest.raises(ValueError, match=r"rows\.trc.*declares 12.*truncated"):
        wcme.read_capture(tmp_path / "rows.trc")
    (tmp_path / "mid.trc").write_text(text[: len(text) - 40])
    with pytest.raises(ValueError, match=r"mid\.trc.*truncated"):
        wcme.read_capture(tmp_path / "mid.trc")
    (tmp_path / "bad.trc").write_text("hello\n" + text)
    with pytest.raises(ValueError, match=r"bad\.trc.*not a TRC"):
        wcme.read_capture(tmp_path / "bad.trc")


@pytest.mark.parametrize("units", ["m", "mm"])
def test_csv_round_trip(tmp_path, rng, units):
    capture = small_capture(rng, rate=120.0)
    path = cap.write_csv(tmp_path / "take.csv", capture, units=units)
    back = wcme.read_capture(path)
    assert back.marker_names == capture.marker_names
    assert back.frame_rate == 120.0
    np.testing.assert_allclose(back.points, capture.points, rtol=1e-12, equal_nan=True)


@settings(max_examples=25, deadline=None)
@given(
    n_frames=st.integers(2, 8),
    n_markers=st.integers(1, 5),
    seed=st.integers(0, 2**32 - 1),
    nan_share=st.floats(0, 0.5),
)
def test_csv_and_trc_round_trip_any_table(tmp_path_factory, n_frames, n_markers, seed, nan_share):
    rng = np.random.default_rng(seed)
    points = rng.normal(scale=0.1, size=(n_frames, n_markers, 3))
    points[rng.random((n_frames, n_markers)) < nan_share] = np.nan
    capture = wcme.Capture(points=points, marker_names=[f"m{i}" for i in range(n_markers)], frame_rate=50.0)
    folder = tmp_path_factory.mktemp("tables")
    for writer in (cap.write_csv, cap.write_trc):
        back = wcme.read_capture(writer(folder / f"t.{writer.__name__[6:]}", capture))
        np.testing.assert_allclose(back.points, points, rtol=1e-12, atol=1e-15, equal_nan=True)
        assert back.frame_rate == 50.0


def test_csv_layout_variants(tmp_path):
    path = tmp_path / "plain.csv"
    path.write_text(
        "time,Nose.X,Nose.Y,Nose.Z,chin x,chin y,chin z\n0.0,1,2,3,4,5,6\n0.04,1,2,,4,5,6\n0.08,1,2,3,4,5,6\n"
    )
    capture = wcme.read_capture(path, units="mm")
    assert capture.marker_names == ["Nose", "chin"]
    assert capture.frame_rate == pytest.approx(25.0)
    assert capture.missing.tolist() == [[False, False], [True, False], [False, False]]
    np.testing.assert_allclose(capture.points[0, 1], [0.004, 0.005, 0.006])


def test_bad_csv_files_fail(tmp_path, rng):
    path = cap.write_csv(tmp_path / "take.csv", small_capture(rng))
    text = path.read_text()
    (tmp_path / "cut.csv").write_text(text[: len(text) - 30])
    with pytest.raises(ValueError, match=r"cut\.csv.*cells.*truncated"):
        wcme.read_capture(tmp_path / "cut.csv")
    (tmp_path / "cols.csv").write_text("time,Nose_x,Nose_y,weird\n0,1,2,3\n")
    with pytest.raises(ValueError, match=r"cols\.csv.*'weird'"):
        wcme.read_capture(tmp_path / "cols.csv")
    (tmp_path / "axis.csv").write_text("time,Nose_x,Nose_y\n0,1,2\n0.1,1,2\n")
    with pytest.raises(ValueError, match=r"axis\.csv.*'Nose' lacks a column for z"):
        wcme.read_capture(tmp_path / "axis.csv")
    (tmp_path / "rate.csv").write_text("Nose_x,Nose_y,Nose_z\n0,1,2\n")
    with pytest.raises(ValueError, match=r"rate\.csv.*frame rate"):
        wcme.read_capture(tmp_path / "rate.csv")
    assert wcme.read_capture(tmp_path / "rate.csv", frame_rate=10).frame_rate == 10


# --------------------------------------------------------------------------- meshes


def _write_meshes(folder, rng, n_frames=3, suffix="obj"):
    base = trimesh.creation.icosphere(subdivisions=1)
    vertices = []
    for f in range(n_frames):
        moved = base.vertices + rng.normal(scale=0.01, size=base.vertices.shape)
        trimesh.Trimesh(moved, base.faces, process=False).export(folder / f"frame{f + 1}.{suffix}")
        vertices.append(moved)
    return np.stack(vertices), np.asarray(base.faces)


@pytest.mark.parametrize("suffix", ["obj", "ply"])
def test_mesh_sequence_keeps_vertex_order(tmp_path, rng, suffix):
    vertices, faces = _write_meshes(tmp_path, rng, n_frames=11, suffix=suffix)
    capture = wcme.read_capture(tmp_path, frame_rate=25.0)
    assert capture.points.shape == vertices.shape  # frame10 and frame11 sort after frame9
    np.testing.assert_allclose(capture.points, vertices, atol=1e-6)
    np.testing.assert_array_equal(capture.faces, faces)
    assert capture.marker_names[:2] == ["v0", "v1"]
    by_glob = wcme.read_capture(str(tmp_path / f"frame*.{suffix}"), frame_rate=25.0)
    np.testing.assert_array_equal(by_glob.points, capture.points)


def test_mesh_sequences_that_cannot_be_read_fail(tmp_path, rng):
    _write_meshes(tmp_path, rng, n_frames=2)
    with pytest.raises(ValueError, match="frame_rate"):
        wcme.read_capture(tmp_path)
    trimesh.creation.icosphere(subdivisions=2).export(tmp_path / "frame3.obj")
    with pytest.raises(ValueError, match=r"frame3\.obj.*vertices.*same topology"):
        wcme.read_capture(tmp_path, frame_rate=25.0)
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(ValueError, match="no .obj or .ply"):
        wcme.read_capture(empty, frame_rate=25.0)


# --------------------------------------------------------------------------- dispatch and Capture


def test_unknown_and_missing_files(tmp_path):
    path = tmp_path / "take.xyz"
    path.write_text("1 2 3\n")
    with pytest.raises(ValueError, match=r"take\.xyz.*unknown capture type '\.xyz'"):
        wcme.read_capture(path)
    with pytest.raises(FileNotFoundError, match=r"nothing\.c3d"):
        wcme.read_capture(tmp_path / "nothing.c3d")


def test_capture_checks_its_fields(rng):
    with pytest.raises(ValueError, match="one name per marker"):
        wcme.Capture(points=np.zeros((2, 3, 3)), marker_names=["a", "b"], frame_rate=1.0)
    with pytest.raises(ValueError, match="repeat"):
        wcme.Capture(points=np.zeros((2, 2, 3)), marker_names=["a", "a"], frame_rate=1.0)
    with pytest.raises(ValueError, match="frame_rate"):
        wcme.Capture(points=np.zeros((2, 2, 3)), marker_names=["a", "b"], frame_rate=0.0)
    capture = small_capture(rng)
    assert capture.marker_indices(["M2", "M0"]).tolist() == [2, 0]
    with pytest.raises(ValueError, match="Nose"):
        capture.marker_indices(["M1", "Nose"])
    np.testing.assert_allclose(capture.times[:3], [0, 1 / 60, 2 / 60])
