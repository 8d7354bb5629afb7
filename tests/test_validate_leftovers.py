"""A refused or cut-short ``validate``: one line and exit 2 for an impossible --output-dir
(no traceback from removing the earlier verdict), only its own verdict files removed (in the
folder argparse reads, and another verb's manifest left alone), and 141 when the reader of
its table goes away (``| head -1``), not exit 1 (a failed check)."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from harness.cli import main
from harness.presentation.staging import MANIFEST

CASE = "paper_150rpm_500N"


@pytest.fixture
def here(tmp_path, monkeypatch):
    """The current folder is tmp_path, and its artifacts/ the default output folder."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr("harness.paths.ARTIFACTS", tmp_path / "artifacts")
    return tmp_path


# ---- D4: an --output-dir that cannot be a folder -----------------------------------------

@pytest.mark.parametrize("out, extra", [("bad/afile/sub", ["--cases", CASE]),
                                        ("/dev/null/x", []),
                                        ("bad/afile", []),
                                        ("bad/afile/sub", ["--bogus"])])
def test_an_output_dir_below_a_file_is_refused_in_one_line(here, capsys, out, extra):
    (here / "bad").mkdir()
    (here / "bad" / "afile").write_text("mine\n")
    rc = main(["validate", "--output-dir", out, *extra])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert "Traceback" not in err and "NotADirectoryError" not in err
    assert err.strip().splitlines()[-1].startswith(("discbrake validate: error:",
                                                    "discbrake: error:"))
    assert (here / "bad" / "afile").read_text() == "mine\n"


def test_remove_stale_reports_what_it_could_not_remove(tmp_path, monkeypatch):
    from harness.presentation import results

    (tmp_path / "gone.txt").write_text("x")
    (tmp_path / "locked.txt").write_text("x")
    (tmp_path / "afile").write_text("x")
    real = Path.unlink

    def unlink(self, *a, **k):
        if self.name == "locked.txt":
            raise PermissionError(13, "Permission denied", str(self))
        return real(self, *a, **k)

    monkeypatch.setattr(Path, "unlink", unlink)
    left = results.remove_stale([tmp_path / "gone.txt", tmp_path / "locked.txt",
                                 tmp_path / "missing.txt", tmp_path / "afile" / "x.json"])
    assert left == [tmp_path / "locked.txt"]
    assert not (tmp_path / "gone.txt").exists() and (tmp_path / "locked.txt").exists()
