"""ARFF reading and writing: our files round-trip, Weka's own syntax is understood."""

from __future__ import annotations

import numpy as np
import pytest

from poseapp.learning.arff import ArffError, read_arff, read_csv_table, write_arff, write_csv


def test_roundtrip_with_missing_values(tmp_path):
    path = tmp_path / "d.arff"
    x = np.array([[0.1, -2.5], [np.nan, 3.0]], dtype=np.float32)
    write_arff(path, "poses", ["torso_yaw", "head conf"], x, ["SIT_TURNED_LEFT", "STAND_X"],
               comments=["made by a test"])
    text = path.read_text()
    assert "@attribute 'head conf' numeric" in text
    assert "@attribute class {SIT_TURNED_LEFT,STAND_X}" in text
    assert "?,3,STAND_X" in text  # float32: 9 significant digits, shortest form
    data = read_arff(path)
    assert data.relation == "poses" and data.names == ["torso_yaw", "head conf", "class"]
    # float32 tables are written with 9 significant digits: exact once read back as float32
    np.testing.assert_array_equal(
        data.numeric_matrix(["torso_yaw", "head conf"]).astype(np.float32), x)
    assert data.columns[2].tolist() == ["SIT_TURNED_LEFT", "STAND_X"]


def test_reads_weka_syntax(tmp_path):
    path = tmp_path / "weather.arff"
    path.write_text(
        "% Weka's classic example, edited\n"
        "@RELATION 'weather data'\n\n"
        "@ATTRIBUTE outlook {sunny, overcast, 'rainy day'}\n"
        "@attribute temperature REAL\n"
        "@attribute \"hum idity\" integer\n"
        "@attribute note string\n"
        "@attribute play {yes,no}\n\n"
        "@DATA\n"
        "sunny,85,85,'it''s hot',no\n".replace("'it''s hot'", "'it\\'s hot'")
        + "% a comment in the data\n"
        "'rainy day',?,96,\"wet, cold\",yes\n"
        "{0 overcast, 1 64.5, 4 yes}\n")
    data = read_arff(path)
    assert data.relation == "weather data"
    assert [a.kind for a in data.attributes] == ["nominal", "numeric", "numeric", "string",
                                                 "nominal"]
    assert data.attributes[0].values == ("sunny", "overcast", "rainy day")
    assert data.names[2] == "hum idity"
    assert data.columns[0].tolist() == ["sunny", "rainy day", "overcast"]
    temp = data.columns[1]
    assert temp[0] == 85 and np.isnan(temp[1]) and temp[2] == 64.5
    assert data.columns[2][2] == 0  # sparse: absent numeric = 0
    assert data.columns[3].tolist()[:2] == ["it's hot", "wet, cold"]
    assert data.columns[4].tolist() == ["no", "yes", "yes"]


@pytest.mark.parametrize("body, match", [
    ("@relation r\n@attribute a numeric\n@data\n1,2\n", r":4: 2 values, expected 1"),
    ("@relation r\n@attribute a numeric\n@data\nhello\n", "numeric but has the value 'hello'"),
    ("@relation r\n@attribute a {x,y}\n@data\nz\n", "'z' is not one of the values"),
    ("@relation r\n@attribute a numeric\n", "no @data section"),
    ("@relation r\n@attribute a colour\n@data\n", "unknown type"),
    ("hello\n", "expected @relation"),
])
def test_bad_files_say_where(tmp_path, body, match):
    path = tmp_path / "bad.arff"
    path.write_text(body)
    with pytest.raises(ArffError, match=match):
        read_arff(path)


def test_csv_table_roundtrip(tmp_path):
    path = tmp_path / "d.csv"
    write_csv(path, ["a", "b"], np.array([[1.5, np.nan], [2.0, 3.0]]), ["X", None])
    data = read_csv_table(path)
    assert data.names == ["a", "b", "class"]
    assert np.isnan(data.columns[1][0]) and data.columns[2].tolist() == ["X", None]


@pytest.mark.parametrize("data, match", [
    ("{,}\n", "sparse"),
    ("{ , }\n", "sparse"),
    ("1,inf\n", "infinite"),
    ("'1',-inf\n", "infinite"),
    ("'x'" + " " * 40000 + "y,1\n", "cannot read the values"),
])
def test_hostile_data_rows_are_refused_quickly(tmp_path, data, match):
    import time

    path = tmp_path / "h.arff"
    path.write_text("@relation r\n@attribute a numeric\n@attribute b numeric\n@data\n" + data)
    start = time.thread_time()  # CPU seconds of this thread: the machine's load does not count
    with pytest.raises(ArffError, match=match):
        read_arff(path)
    assert time.thread_time() - start < 1.0  # linear: 40,000 spaces after a quote took 20 s


def test_fast_and_line_by_line_paths_agree(tmp_path):
    rng = np.random.default_rng(0)
    x = rng.normal(size=(300, 4)).astype(np.float32)
    x[rng.random(x.shape) < 0.1] = np.nan
    labels = rng.choice(["A", "B"], 300)
    fast, slow = tmp_path / "fast.arff", tmp_path / "slow.arff"
    write_arff(fast, "r", ["a", "b", "c", "d"], x, labels)
    text = fast.read_text()
    slow.write_text(text.replace("\nA\n", "\n'A'\n").replace(",A\n", ",'A'\n"))  # quotes: slow
    a, b = read_arff(fast), read_arff(slow)
    for col_a, col_b in zip(a.columns, b.columns, strict=True):
        if col_a.dtype == object:
            assert col_a.tolist() == col_b.tolist()
        else:
            np.testing.assert_array_equal(col_a, col_b)


@pytest.mark.parametrize("variant", ["plain", "crlf", "spaces", "numeric", "string", "blank"])
def test_bytes_path_agrees_with_the_line_paths(tmp_path, variant):
    """The usual table is read from the file's bytes (``_fast_bytes``); a comment line in
    the data sends the same rows down the lines path, a quoted label down the line-by-line
    one: all three give the same columns, bit for bit."""
    from poseapp.learning.arff import _fast_bytes

    rng = np.random.default_rng(1)
    x = (rng.normal(size=(200, 3)) * 10.0 ** rng.integers(-8, 8, (200, 3))).astype(np.float32)
    labels = rng.choice(["A", "B_2", "ñu"], 200)
    kind = "string" if variant == "string" else "{A,B_2,ñu}"
    head = "@relation r\n@attribute a numeric\n@attribute b real\n@attribute c numeric\n"
    if variant == "numeric":
        rows = [",".join(f"{v:.9g}" for v in row) for row in x.tolist()]
    else:
        head += f"@attribute class {kind}\n"
        rows = [",".join(f"{v:.9g}" for v in row) + f",{lab}" for row, lab in zip(
            x.tolist(), labels, strict=True)]
    if variant == "spaces":
        rows = [" " + r.replace(",", " , ") + " " for r in rows]
    if variant == "blank":
        rows.insert(50, "")
    end = "\r\n" if variant == "crlf" else "\n"
    body = head + "@data" + end + end.join(rows) + end
    paths = {}
    for name, text in (("bytes", body),
                       ("lines", body.replace("@data" + end, "@data" + end + "% note" + end)),
                       ("slow", body.replace(",A" + end, ",'A'" + end))):
        paths[name] = tmp_path / f"{name}.arff"
        paths[name].write_bytes(text.encode("utf-8"))
    raw = paths["bytes"].read_bytes()
    assert _fast_bytes(raw, paths["bytes"]) is not None
    assert _fast_bytes(paths["lines"].read_bytes(), paths["lines"]) is None
    read = {name: read_arff(p) for name, p in paths.items()}
    for other in ("lines", "slow"):
        assert read["bytes"].names == read[other].names
        for col_a, col_b in zip(read["bytes"].columns, read[other].columns, strict=True):
            if col_a.dtype == object:
                assert col_a.tolist() == col_b.tolist()
            else:
                np.testing.assert_array_equal(col_a, col_b)
