"""One JSON encoder and one CSV table writer for every output (heaptransient.tools.jsonio, heaptransient.tools.tables)."""

from __future__ import annotations

import csv
import io
import json
import math

import numpy as np

from heaptransient import cli
from heaptransient.output import storage as output
from heaptransient.sweep import read_csv, write_csv
from heaptransient.tools.jsonio import dumps, jsonable, write_json
from heaptransient.tools.tables import write_table

VALUES = {
    "nan": math.nan,
    "inf": math.inf,
    "-inf": -math.inf,
    "np_nan": np.float64("nan"),
    "np_inf": np.float32("inf"),
    "np_float": np.float64(0.1),
    "np_int": np.int64(3),
    "np_bool": np.bool_(True),
    "tuple": (1, np.float32(2.0)),
    "nested": {"x": [np.float64(-np.inf), None, "text"]},
    1: "int key",
}
# what `heaptransient steady|run --json` printed for these before the encoders were merged (cli._jsonable)
PRINTED = (
    '{"nan": null, "inf": "inf", "-inf": "-inf", "np_nan": null, "np_inf": "inf", "np_float": 0.1, '
    '"np_int": 3, "np_bool": true, "tuple": [1, 2.0], "nested": {"x": ["-inf", null, "text"]}, "1": "int key"}'
)


def test_the_encoder_gives_what_the_cli_printed_for_nan_inf_and_numpy_values():
    assert json.dumps(jsonable(VALUES)) == PRINTED
    assert dumps(VALUES) == PRINTED
    assert cli.dumps is dumps and output.jsonable is jsonable  # one encoder, no copies


def test_the_encoder_unwraps_numpy_arrays():
    assert jsonable({"u": np.array([1.0, np.nan, np.inf]), "m": np.zeros((2, 1)), "s": np.array(2.5)}) == {
        "u": [1.0, None, "inf"],
        "m": [[0.0], [0.0]],
        "s": 2.5,
    }


def test_write_json_is_atomic_and_strict(tmp_path):
    path = write_json(tmp_path / "s.json", {"a": np.float64(np.nan), "b": [np.int32(1)]})
    assert path.read_text() == '{\n  "a": null,\n  "b": [\n    1\n  ]\n}\n'
    assert write_json(tmp_path / "t.json", {"a": 1}, indent=None).read_text() == '{"a": 1}\n'
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.json", "t.json"]  # no temporary file left


def test_one_table_format_for_sweep_and_bench(tmp_path):
    rows = [{"a": 0.1, "b": None, "c": 1e-5, "extra": "x"}, {"a": np.float64(1 / 3), "c": 7}]
    columns = ["a", "b", "c"]
    reference = io.StringIO(newline="")  # the csv.DictWriter format both writers had
    writer = csv.DictWriter(reference, fieldnames=columns, extrasaction="ignore")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: ("" if row.get(k) is None else row.get(k)) for k in columns})
    bench_table = write_table(rows, tmp_path / "sub" / "t.csv", columns)
    assert bench_table.read_bytes().decode() == reference.getvalue()
    sweep_table = write_csv(rows, tmp_path / "s.csv", columns)  # the sweep's keeps a row's other keys
    assert read_csv(sweep_table) == [
        {"a": "0.1", "b": "", "c": "1e-05", "extra": "x"},
        {"a": repr(1 / 3), "b": "", "c": "7", "extra": ""},
    ]


def test_the_run_log_encoding_keeps_non_finite_values_and_reads_back():
    """strict=False (heaptransient.sweep.RunLog): NaN and inf as JSON5 tokens, read back as they were."""
    record = {"u": np.array([0.5, np.nan, -np.inf]), "n": np.int64(7), "t": (np.float64(1 / 3), math.inf), "p": None}
    text = dumps(record, strict=False)
    # the format the run logs had before the encoders were merged: the standard library's, numpy via tolist()
    assert text == json.dumps(record, default=lambda obj: obj.tolist())
    back = json.loads(text)
    assert back["u"][0] == 0.5 and math.isnan(back["u"][1]) and back["u"][2] == -math.inf
    assert back["n"] == 7 and back["t"] == [1 / 3, math.inf] and back["p"] is None
    assert "NaN" not in dumps(record) and json.loads(dumps(record))["u"] == [0.5, None, "-inf"]  # strict: any reader


def test_paths_are_written_as_strings(tmp_path):
    assert jsonable({"dir": tmp_path}) == {"dir": str(tmp_path)}
