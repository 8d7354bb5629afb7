"""What a user reads and looks at, round two (issue 23, section 5): the report's validation
section, and the figures' layout (titles inside the figure, labels clear of colour bars,
colour bars where colour carries a value, every line in the legend)."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest


# --------------------------------------------------------------------------- the report

def _two_case_json(tmp_path) -> Path:
    from harness.validation import validate as V

    tol = V.load_tolerances()
    checks = []
    for case, freq_err in (("paper_150rpm_1000N", 1e-6), ("paper_150rpm_500N", 4e-5)):
        for sig in ("a_y1", "a_y2", "a_yc"):
            checks += [V.Check(case, sig, "nrmse", 3e-4, None, 3e-4, 3e-3, True),
                       V.Check(case, sig, "frequency", 77.36, 77.36, freq_err, 2e-5,
                               freq_err <= 2e-5)]
        checks.append(V.Check(case, "a_x1", "rms_final", 1e-12, 5e-12, None, 1e-9, True))
    rep = V.Report("X.fmu", "artifacts/reference", {}, ["paper_150rpm_1000N", "paper_150rpm_500N"],
                   checks, tolerances=tol)
    path = tmp_path / "validation.json"
    V.write_json(rep, path)
    return path


def test_report_validation_section_has_one_row_per_case_and_links_the_full_table(tmp_path):
    from harness.commands.report import validation_lines

    report_dir = tmp_path / "report"
    report_dir.mkdir()
    full = report_dir / "validation_checks.md"
    text = "\n".join(validation_lines(_two_case_json(tmp_path), full))
    rows = [line for line in text.splitlines() if line.startswith("| paper_")]
    assert [r.split("|")[1].strip() for r in rows] == ["paper_150rpm_1000N", "paper_150rpm_500N"]
    ok, bad = rows
    assert "| passed |" in ok and "7 of 7" in ok
    # the check nearest its tolerance: nrmse 3e-4 of 3e-3 (0.1) beats frequency 1e-6 of 2e-5
    assert "`a_y1` nrmse" in ok and "| 0.1 |" in ok
    assert "**FAILED (3)**" in bad and "4 of 7" in bad
    assert "`a_y1` frequency" in bad and "| 2 |" in bad
    assert "**FAILED (3 of 14 checks)**" in text
    # the link resolves, from the report's folder, to the full tables
    links = re.findall(r"\]\(([^)]+\.md)\)", text)
    assert links == ["validation_checks.md"]
    target = report_dir / links[0]
    assert target.is_file()
    held = target.read_text()
    assert held.count("| paper_150rpm_500N | a_") == 4  # every signal of the case
    assert "**FAIL 4e-05 > 2e-05**" in held


def test_report_validation_section_names_a_run_that_failed(tmp_path):
    from harness.commands.report import validation_lines
    from harness.validation import validate as V

    checks = [V.Check("decel_stop_2MPa", "*", "run", None, None, None, 0.0, False, "FMU error")]
    rep = V.Report("X.fmu", "ref", {}, ["decel_stop_2MPa"], checks, tolerances=V.load_tolerances())
    V.write_json(rep, tmp_path / "v.json")
    text = "\n".join(validation_lines(tmp_path / "v.json", tmp_path / "full.md"))
    row = next(x for x in text.splitlines() if x.startswith("| decel_stop_2MPa"))
    assert "**FAILED (1)**" in row and "FMU error" in row and "| – |" in row
