"""Every row of the bad-input table (tests/bad_inputs.py, printed in docs/robustness.md).

No traceback anywhere; exit 2 with one line naming the field, option or file where
the request is wrong; the regimes without a steady state explained, exit 0 where
the request itself is possible; and no file that was there before changes.
"""

from __future__ import annotations

import pytest
from bad_inputs import CASES, run_case


@pytest.fixture(scope="module")
def templates(tmp_path_factory):
    return tmp_path_factory.mktemp("templates")


@pytest.mark.parametrize("case", CASES, ids=[c.what for c in CASES])
def test_bad_input_row(case, tmp_path, templates):
    status, out, err, changed = run_case(case, tmp_path, templates)
    assert "Traceback" not in err and "Traceback" not in out
    assert status == case.status, (status, err)
    text = err if status == 2 else out
    if status == 2:
        lines = err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("heaptransient: error: "), err
        assert out == ""
    for fragment in case.says:
        assert fragment in text, (fragment, text)
    assert changed == [], f"files changed without being asked: {changed}"
    assert "allow_pickle" not in err
