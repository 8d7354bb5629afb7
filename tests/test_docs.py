"""The documentation stands on its own: README.md and docs/*.md link only to files of this
repository that exist (and to headings that exist in them), the paths and harness names they
quote exist, and the README stays a front page."""
from __future__ import annotations

import importlib
import re
from pathlib import Path

import pytest

from discbrake7dof.physics import DEFAULT  # the paper's brake, passed explicitly

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
IDS = [str(p.relative_to(ROOT)) for p in PAGES]

#: [text](target): Markdown inline links and images
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")
#: repository paths quoted as code: `harness/...`, `tests/...`, `build_fmu.py`, ...
CODE = re.compile(r"`([^`\s]+)`")
TOP = ("fmu_src/", "harness/", "tests/", "benchmarks/", "docs/", "artifacts/reference/", ".ci/")
#: dotted names of the project's own Python API quoted in the text
API = re.compile(r"\b((?:harness|discbrake7dof)(?:\.[A-Za-z_]\w*)+)")


def _strip_code_blocks(text: str) -> str:
    return re.sub(r"```.*?```", "", text, flags=re.S)


def _slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens."""
    s = re.sub(r"[`*_]", "", heading.strip().lower())
    s = re.sub(r"[^\w\- ]", "", s)
    return s.replace(" ", "-")


def _anchors(page: Path) -> set:
    text = _strip_code_blocks(page.read_text())
    return {_slug(m) for m in re.findall(r"^#{1,6}\s+(.+?)\s*$", text, flags=re.M)}


def _links(page: Path):
    return LINK.findall(_strip_code_blocks(page.read_text()))


def test_every_page_is_found():
    names = {p.name for p in PAGES[1:]}
    assert {"README.md", "model.md", "numerics.md", "hosting.md", "benchmarks.md",
            "limits.md", "cli.md"} <= names


@pytest.mark.parametrize("page", PAGES, ids=IDS)
def test_relative_links_resolve_inside_the_repository(page):
    bad = []
    for target in _links(page):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target):  # https:, mailto:, ...
            assert target.startswith(("https://", "http://")), f"{page.name}: {target}"
            continue
        path_part, _, anchor = target.partition("#")
        dest = (page.parent / path_part).resolve() if path_part else page
        if ROOT not in dest.parents and dest != ROOT:
            bad.append(f"{target}: points outside the repository")
        elif not dest.exists():
            bad.append(f"{target}: no such file")
        elif anchor and dest.suffix == ".md" and anchor not in _anchors(dest):
            bad.append(f"{target}: no heading #{anchor} in {dest.relative_to(ROOT)}")
    assert not bad, f"{page.relative_to(ROOT)}: " + "; ".join(bad)


@pytest.mark.parametrize("page", PAGES, ids=IDS)
def test_no_reference_to_files_outside_the_clone(page):
    text = page.read_text()
    for outside in ("../shared", "MODEL_SPEC", "/work/", "/tmp/"):
        assert outside not in text, f"{page.relative_to(ROOT)} mentions {outside}"


@pytest.mark.parametrize("page", PAGES, ids=IDS)
def test_quoted_repository_paths_exist(page):
    missing = []
    for token in CODE.findall(page.read_text()):
        path = token.split("::")[0].rstrip(".,;:")
        if "<" in path or "*" in path or "..." in path or "…" in path:
            continue  # a pattern, not a path
        if path.startswith(TOP) or re.fullmatch(r"build\w*\.py", path):
            if not (ROOT / path).exists():
                missing.append(path)
    assert not missing, f"{page.relative_to(ROOT)} quotes missing paths: {missing}"


def _resolves(dotted: str) -> bool:
    parts = dotted.split(".")
    for n in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:n]))
        except ImportError:
            continue
        for attr in parts[n:]:
            if not hasattr(obj, attr):
                return False
            obj = getattr(obj, attr)
        return True
    return False


@pytest.mark.parametrize("page", PAGES, ids=IDS)
def test_quoted_python_names_exist(page):
    names = set(API.findall(page.read_text()))
    missing = sorted(n for n in names if not _resolves(n))
    assert not missing, f"{page.relative_to(ROOT)} names what does not exist: {missing}"


def _verbs() -> set:
    import argparse

    from harness.cli import build_parser

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return set(sub.choices)


def test_cli_page_lists_every_verb():
    text = (ROOT / "docs" / "cli.md").read_text()
    listed = set(re.findall(r"^\| `([\w-]+)` \|", text.split("## The verbs", 1)[1].split("\n## ")[0],
                            flags=re.M))
    assert listed == _verbs()


def test_readme_is_a_front_page():
    lines = (ROOT / "README.md").read_text().splitlines()
    assert len(lines) <= 160, f"README.md has {len(lines)} lines; move the depth to docs/"
    text = "\n".join(lines)
    # the two commands .ci/run runs, first
    ci = (ROOT / ".ci" / "run").read_text()
    assert 'python3 -m venv .venv && .venv/bin/pip install -e ".[test]"' in text
    assert '-e ".[test]"' in ci
    for command in (".venv/bin/python -m compileall -q harness fmu_src",
                    ".venv/bin/discbrake report", ".venv/bin/python -m pytest -q"):
        assert command in text and command in ci, command
    # one line per verb, and every verb of harness/commands/ has one
    listed = set(re.findall(r"^\| `([\w-]+)` \|", text, flags=re.M))
    verbs = _verbs()
    assert verbs <= listed, f"verbs missing from the README: {sorted(verbs - listed)}"
    assert listed <= verbs, f"the README lists verbs that do not exist: {sorted(listed - verbs)}"
    # one known-limits section in the whole documentation
    headings = [h for p in PAGES for h in re.findall(r"^#+\s+(.*)$", _strip_code_blocks(p.read_text()),
                                                     flags=re.M)]
    assert sum("limit" in h.lower() and "known" in h.lower() for h in headings) == 1


# --------------------------------------------------------------------------- the generated report
# The docs keep no result tables: they point at artifacts/report/README.md, which
# `discbrake report` writes with the tables below. These tests hold the report to that.

def test_report_has_table3_agreement_and_every_differing_cell():
    from harness.analysis import boundary
    from harness.commands.report import table3_lines
    from harness.paper import PAPER_FORCES, PAPER_SPEEDS, PAPER_TABLE3

    text = "\n".join(table3_lines(DEFAULT))
    comp = boundary.compare_table3(DEFAULT)
    assert f"**{comp.agree} of {len(PAPER_SPEEDS) * len(PAPER_FORCES)} cells**" in text
    rows = {line.split("|")[1].strip(): [c.strip() for c in line.split("|")[2:-1]]
            for line in text.splitlines() if re.match(r"^\| \d+ \|", line)}
    assert list(rows) == [f"{v:g}" for v in PAPER_SPEEDS]
    n_marked = 0
    for i, v in enumerate(PAPER_SPEEDS):
        for j, cell in enumerate(rows[f"{v:g}"]):
            m = re.fullmatch(r"\*\*(\d)\*\* \((\d)\)|(\d)", cell)
            assert m, cell
            if m.group(3) is not None:  # model and paper agree
                assert int(m.group(3)) == PAPER_TABLE3[i][j]
            else:
                n_marked += 1
                assert int(m.group(2)) == PAPER_TABLE3[i][j] != int(m.group(1))
                assert int(m.group(1)) == int(comp.grid.n_unstable[i, j])
    assert n_marked == len(comp.differing) == comp.total - comp.agree
    for d in comp.differing:
        assert f"| {d.rpm:g} rpm, {d.F:g} N | {d.paper} | {d.model} |" in text
        assert f"{d.critical_force:.1f} N" in text


def _validation_json(tmp_path, fail_one: bool):
    from harness.validation import validate as V

    tol = V.load_tolerances()
    checks = [V.Check("paper_150rpm_1000N", "a_y1", "nrmse", 2.4e-4, None, 2.4e-4, 3e-3, True),
              V.Check("paper_150rpm_1000N", "a_y1", "rms_final", 668.6843, 668.6837, 9.2e-7,
                      3e-3, True),
              V.Check("paper_150rpm_1000N", "a_y1", "frequency", 77.35923, 77.35923, 1e-8,
                      2e-5, not fail_one),
              V.Check("paper_150rpm_1000N", "a_x1", "rms_final", 1e-12, 5e-12, None, 1e-3, True)]
    if fail_one:
        checks[2].error, checks[2].result = 4e-4, 77.39
    rep = V.Report("X.fmu", "artifacts/reference", {}, ["paper_150rpm_1000N"], checks,
                   tolerances=tol)
    path = tmp_path / "validation.json"
    V.write_json(rep, path)
    return path


@pytest.mark.parametrize("fail_one", [False, True])
def test_report_has_the_validation_verdicts_and_the_fmu_beside_the_reference(tmp_path, fail_one):
    from harness.commands.report import validation_lines

    full = tmp_path / "validation_checks.md"
    validation_lines(_validation_json(tmp_path, fail_one), full)
    text = full.read_text()  # the full tables: every check, the FMU beside the reference
    rows = [line for line in text.splitlines() if line.startswith("| paper_150rpm_1000N | a_y1 |")]
    verdicts, side = rows
    if fail_one:
        assert "**FAILED (1 of 4 checks)**" in text and "PASSED" not in text
        assert "**FAIL 0.0004 > 2e-05**" in verdicts
        assert verdicts.count(" ok") == 2
    else:
        assert "**PASSED**" in text and "FAIL" not in text
        assert verdicts.count(" ok") == 3
    assert "668.6843 / 668.6837" in side
    assert ("77.39 / 77.35923" if fail_one else "77.35923 / 77.35923") in side
    # a signal that died out is judged (verdict row) but has no RMS/frequency to set side by side
    assert "| paper_150rpm_1000N | a_x1 | " in text
    assert sum(line.startswith("| paper_150rpm_1000N | a_x1 |") for line in text.splitlines()) == 1
    assert "died out ok" in text


def test_report_has_the_time_domain_counts_and_every_cell_not_agreeing(fmu_path, tmp_path):
    """150 rpm: 500 N decays (agrees), 800 N has growth rate +0.033 1/s (marginal)."""
    import csv

    from harness.cli import main
    from harness.commands.report import time_domain_lines

    out = tmp_path / "stability"
    code = main(["stability", "--time-domain", "--fmu", str(fmu_path), "--forces", "500,800",
                 "--speeds", "150", "--workers", "1", "--no-progress", "--output-dir", str(out)])
    assert code == 0
    text = "\n".join(time_domain_lines(out / "time_domain.csv"))
    assert "**1 of 1 decided cells agree**" in text and "0 disagree, 1 are marginal" in text
    odd = [line for line in text.splitlines() if re.match(r"^\| 150 \| ", line)]
    assert len(odd) == 1 and "| 800 |" in odd[0] and "marginal" in odd[0]
    # a disagreeing cell is counted and listed
    rows = list(csv.reader(open(out / "time_domain.csv", newline="")))
    k = rows[0].index("agreement")
    rows[1][k] = "disagree"
    with open(out / "time_domain.csv", "w", newline="") as f:
        csv.writer(f).writerows(rows)
    text = "\n".join(time_domain_lines(out / "time_domain.csv"))
    assert "**0 of 1 decided cells agree**" in text and "1 disagree" in text
    assert sum(bool(re.match(r"^\| 150 \| ", line)) for line in text.splitlines()) == 2


# --------------------------------------------------------------------------- figures that could drift

NUMBER = r"[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?"


def _fmu_variables() -> set:
    from discbrake7dof import interface as I

    return {*I.INPUTS, *I.OUTPUTS, *I.INTEGER_OUTPUTS, *I.PARAMETERS, *I.SETTINGS}


def test_readme_fmu_table_names_real_variables_and_their_defaults():
    from discbrake7dof import interface as I
    from discbrake7dof.physics import DEFAULT

    text = (ROOT / "README.md").read_text()
    section = text.split("## The FMU", 1)[1].split("\n## ", 1)[0]
    rows = [line for line in section.splitlines() if line.startswith("| ") and "`" in line]
    assert rows, "no variable table in the README's FMU section"
    known, named = _fmu_variables(), set()
    for row in rows:
        for token in re.findall(r"`([^`]+)`", row.split("|")[1]):
            named |= {n for n in token.split() if n != "…"}
    assert named - known == set(), f"not FMU variables: {sorted(named - known)}"
    for name in ("brake_pressure", "disc_speed", "a_y1", "a_xd", "R_E", "A_piston", "max_step"):
        assert name in named, name
    defaults = {**DEFAULT.as_dict(), **{k: v[2] for k, v in I.SETTINGS.items()}}
    quoted = re.findall(rf"`(\w+)` (?:= |\()({NUMBER})", section)
    assert {n for n, _ in quoted} >= {"R_E", "A_piston", "max_step"}
    for name, value in quoted:
        assert float(value) == pytest.approx(defaults[name], rel=1e-12), name


def test_model_page_parameter_table_matches_the_code():
    from discbrake7dof.physics import DEFAULT, RPM

    text = (ROOT / "docs" / "model.md").read_text()
    section = text.split("## Parameters and defaults", 1)[1].split("\n## ", 1)[0]
    seen = {}
    for row in section.splitlines():
        cols = [c.strip() for c in row.split("|")[1:-1]]
        if len(cols) < 3 or not cols[0].startswith("`"):
            continue
        names = CODE.findall(cols[0])
        if len(names) == 2 and "…" in cols[0]:  # `c1` … `c6`
            stem, a, b = names[0][:-1], int(names[0][-1]), int(names[1][-1])
            names = [f"{stem}{k}" for k in range(a, b + 1)]
        values = [float(v) for v in re.findall(NUMBER, re.sub(r"\(.*?\)", "", cols[1]))]
        if "rpm" in cols[1]:  # given in rpm, stored in rad/s
            values = [values[0] * RPM]
        values = values if len(values) == len(names) else values[:1] * len(names)
        seen.update(zip(names, values))
    code = DEFAULT.as_dict()
    assert set(seen) == set(code), f"model.md lists {sorted(seen)}, the code has {sorted(code)}"
    for name, value in seen.items():
        assert value == pytest.approx(code[name], rel=1e-6), name
