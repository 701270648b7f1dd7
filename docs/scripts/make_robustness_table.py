"""Write the bad-input table of docs/robustness.md from the cases that tests/test_bad_input_table.py asserts.

Run:  python3 docs/scripts/make_robustness_table.py      (a few seconds)

Each case of ``tests/bad_inputs.py`` runs in a fresh temporary directory; the
table shows its command, its exit status, the first line it prints (stderr for an
error, the telling part of stdout otherwise) and whether any file there changed.
The table replaces the text between the two markers in docs/robustness.md.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests"))

from bad_inputs import CASES, run_case  # noqa: E402

DOC = ROOT / "docs" / "robustness.md"
BEGIN, END = "<!-- bad-input table: begin -->", "<!-- bad-input table: end -->"


def _shown(case, status, out, err):
    if status == 2:
        return err.strip().splitlines()[0].removeprefix("heaptransient: error: ")
    if out.lstrip().startswith("{"):  # a JSON summary: the keys that tell
        return "JSON: " + " … ".join(case.says)
    lines = [line for line in out.splitlines() if any(f in line for f in case.says)] or out.splitlines()[:1]
    return " ".join(lines[0].split()) if lines else ""


def _cell(text):
    return text.replace("|", "\\|").replace("\n", " ")


def table() -> str:
    rows, groups = [], {}
    with tempfile.TemporaryDirectory() as tmp:
        templates = Path(tmp) / "templates"
        templates.mkdir()
        for i, case in enumerate(CASES):
            cwd = Path(tmp) / f"case{i}"
            cwd.mkdir()
            status, out, err, changed = run_case(case, cwd, templates)
            traceback = "Traceback" in err
            groups.setdefault(case.group, []).append(
                f"| {_cell(case.what)} | `{_cell(' '.join(['heaptransient', *case.argv]))}` | {status} | "
                f"{_cell(_shown(case, status, out, err))} | {'**yes**' if changed else 'none'}"
                f"{' · **traceback**' if traceback else ''} |"
            )
    for group, lines in groups.items():
        rows += [
            f"**{group}**",
            "",
            "| input | command | exit | what it says | files changed |",
            "|---|---|---|---|---|",
            *lines,
            "",
        ]
    return "\n".join(rows)


def main() -> None:
    text = DOC.read_text(encoding="utf-8")
    start, stop = text.index(BEGIN) + len(BEGIN), text.index(END)
    DOC.write_text(text[:start] + "\n" + table() + "\n" + text[stop:], encoding="utf-8")
    print(f"wrote {len(CASES)} rows to {DOC}")


if __name__ == "__main__":
    main()
