"""Unit tests of the result staging and the time-domain verdict, written against the mutants
mutmut left in them (benchmarks/mutation_score.py --suite edge, docs/mutation.md)."""
from __future__ import annotations

import json
import re
import signal
import threading

import numpy as np
import pytest

from harness.analysis import metrics, verdict as V
from harness.presentation import staging


# --------------------------------------------------------------------------- verdict

@pytest.mark.parametrize("eigen, td, expected", [
    ("unstable", "growing", "agree"), ("unstable", "limit cycle", "agree"),
    ("unstable", "decaying", "disagree"), ("unstable", "marginal", "disagree"),
    ("stable", "decaying", "agree"), ("stable", "growing", "disagree"),
    ("stable", "limit cycle", "disagree"), ("marginal", "growing", "marginal"),
    ("marginal", "decaying", "marginal"), ("unstable", "failed", "disagree"),
    ("marginal", "failed", "disagree"),
])
def test_agreement_of_the_two_verdicts(eigen, td, expected):
    assert V.agreement(eigen, td) == expected


def test_the_marginal_band_includes_its_edges():
    r = V.MARGINAL_RATE
    assert V.eigen_verdict(r) == "marginal" and V.eigen_verdict(-r) == "marginal"
    assert V.eigen_verdict(r * 1.0001) == "unstable" and V.eigen_verdict(-r * 1.0001) == "stable"


def test_the_verdict_s_rates_are_the_envelope_s_over_their_windows():
    t = np.arange(0.0, 3.0 + 1e-12, 1e-3)
    a = np.exp(0.4 * t) * np.sin(2 * np.pi * 78.0 * t) * (1 + 0.5 * (t > 2.5))
    v = V.time_domain_verdict(t, a, np.zeros_like(t))
    assert v.rate == metrics.envelope_rate(t, a, V.FIT_START, 3.0, window=V.ENVELOPE_WINDOW)
    assert v.late_rate == metrics.envelope_rate(t, a, 2.0, 3.0, window=V.ENVELOPE_WINDOW)
    assert v.rate != v.late_rate and v.verdict == "growing"
    # a stick in the final sample alone is a stick in the late window
    stuck = np.zeros_like(t)
    stuck[-1] = 1
    assert V.time_domain_verdict(t, np.sin(2 * np.pi * 78.0 * t), stuck).stick_fraction > 0


# --------------------------------------------------------------------------- staging

def _stage_with(tmp_path, files, name="D"):
    s = staging.stage(tmp_path / name)
    for rel, text in files.items():
        (s / rel).parent.mkdir(parents=True, exist_ok=True)
        (s / rel).write_text(text)
    return s


def test_a_stage_is_a_hidden_folder_beside_its_result(tmp_path):
    s = staging.stage(tmp_path / "D")
    assert s.parent == tmp_path and re.match(r"^\.D\.partial-\d+-", s.name)
    staging.discard([s])
    assert not s.exists()
    assert staging.final_path(s / "x") == s / "x"  # forgotten once discarded


def test_final_path_maps_each_stage_to_its_own_folder(tmp_path):
    a, b = staging.stage(tmp_path / "A"), staging.stage(tmp_path / "B")
    try:
        assert staging.final_path(b / "sub" / "f.csv") == (tmp_path / "B" / "sub" / "f.csv").absolute()
        assert staging.final_path(a / "f.csv") == (tmp_path / "A" / "f.csv").absolute()
    finally:
        staging.discard([a, b])


def test_the_manifest_names_the_verb_the_time_and_the_entries(tmp_path):
    s = _stage_with(tmp_path, {"b.csv": "1", "a.png": "2"})
    staging.commit([s], "stability")
    text = (tmp_path / "D" / staging.MANIFEST).read_text()
    data = json.loads(text)
    assert data["written_by"] == "discbrake stability"
    assert re.match(r"^\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d[+-]\d{4}$", data["time"])
    assert data["entries"] == ["a.png", "b.csv"] and '\n "entries"' in text


@pytest.mark.parametrize("bad", ["", ".", "..", "../x", "a/b", "a\\b"])
def test_a_manifest_naming_other_places_is_not_trusted(tmp_path, bad):
    d = tmp_path / "D"
    d.mkdir()
    (d / staging.MANIFEST).write_text(json.dumps({"entries": ["ok.csv", bad]}))
    assert staging._read_manifest(d) is None
    (d / staging.MANIFEST).write_text(json.dumps({"entries": ["ok.csv"]}))
    assert staging._read_manifest(d) == ["ok.csv"]


def test_a_commit_holds_interrupts_back(tmp_path, monkeypatch):
    seen = []
    real = staging._commit

    def spy(s, d, verb, record=None):
        seen.append(signal.pthread_sigmask(signal.SIG_BLOCK, set()))
        real(s, d, verb, record)

    monkeypatch.setattr(staging, "_commit", spy)
    assert threading.current_thread() is threading.main_thread()
    staging.commit([_stage_with(tmp_path, {"f": "1"})], "x")
    assert signal.SIGINT in seen[0] and signal.SIGTERM in seen[0]
    assert signal.SIGINT not in signal.pthread_sigmask(signal.SIG_BLOCK, set())


def test_file_by_file_replaces_folders_and_removes_the_earlier_run_s(tmp_path):
    """A folder with the user's own file is committed file by file: a case folder of the new
    run replaces the old one whole, an old run's folder the new run did not write goes."""
    d = tmp_path / "D"
    s = _stage_with(tmp_path, {"case1/result.csv": "old", "case1/stale.png": "old",
                               "case2/result.csv": "old"})
    staging.commit([s], "history")
    (d / "notes.txt").write_text("mine")
    s = _stage_with(tmp_path, {"case1/result.csv": "new"})
    staging.commit([s], "history")
    assert (d / "case1" / "result.csv").read_text() == "new"
    assert not (d / "case1" / "stale.png").exists() and not (d / "case2").exists()
    assert (d / "notes.txt").read_text() == "mine"
    assert json.loads((d / staging.MANIFEST).read_text())["entries"] == ["case1"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["D"]


def test_a_whole_folder_swap_leaves_nothing_beside_it(tmp_path):
    for text in ("first", "second"):
        staging.commit([_stage_with(tmp_path, {"f.csv": text, "sub/g": text})], "x")
    assert (tmp_path / "D" / "f.csv").read_text() == "second"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["D"]
