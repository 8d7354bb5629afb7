"""A refused or cut-short ``validate``: one line and exit 2 for an impossible --output-dir
(no traceback from removing the earlier verdict), only its own verdict files removed (in the
folder argparse reads, and another verb's manifest left alone), and 141 when the reader of
its table goes away (``| head -1``), not exit 1 (a failed check)."""
from __future__ import annotations

import json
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


# ---- D5: only validate's own verdict, in the folder argparse reads -------------------------

def _verdict(folder: Path, verb: str = "validate") -> Path:
    """A folder as a run of `verb` leaves it: validate's verdict files and its manifest."""
    folder.mkdir(parents=True, exist_ok=True)
    names = ["junit.xml", "validation.json"] if verb == "validate" else ["history.csv"]
    for name in names:
        (folder / name).write_text("earlier\n")
    (folder / MANIFEST).write_text(json.dumps({"written_by": f"discbrake {verb}",
                                               "entries": names}))
    return folder


def _names(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


@pytest.mark.parametrize("spelling", [["--output-d", "{x}"], ["--output-d={x}"],
                                      ["--output-dir", "{x}"], ["--output-dir={x}"]])
def test_a_refused_run_removes_the_verdict_where_it_was_pointed(here, spelling):
    """argparse takes the abbreviation --output-d: so must the removal of the old verdict."""
    default = _verdict(here / "artifacts" / "validation")
    x = _verdict(here / "x")
    argv = [a.format(x=x) for a in spelling]
    assert main(["validate", *argv, "--cases", CASE, "--bogus"]) == 2
    assert _names(default) == [MANIFEST, "junit.xml", "validation.json"]
    assert _names(x) == []


@pytest.mark.parametrize("bad", [["--output-d", "{x}", "--workers", "0"],
                                 ["--out={x}", "--set", "k2"], ["--output-dir", ""],
                                 ["--output-dir="], ["--cases", CASE, "--output-dir"]])
def test_a_folder_argparse_does_not_read_for_certain_loses_nothing(here, bad):
    """An abbreviation beside another refused value, or an empty --output-dir: which folder
    is meant is not certain, so no folder's files are removed (not the default's, not ./'s)."""
    default = _verdict(here / "artifacts" / "validation")
    x = _verdict(here / "x")
    cwd = _verdict(here)
    assert main(["validate", *[a.format(x=x) for a in bad]]) == 2
    assert _names(default) == [MANIFEST, "junit.xml", "validation.json"]
    assert "junit.xml" in _names(x) and "junit.xml" in _names(cwd)


def test_a_refused_argv_with_a_certain_folder_still_removes_its_verdict(here):
    x = _verdict(here / "x")
    assert main(["validate", "--workers", "0", "--output-dir", str(x)]) == 2
    assert _names(x) == []


def test_a_refused_run_leaves_another_verbs_manifest(here, fmu_path):
    """validate into a history's folder, refused (exit 2): the history is still whole."""
    hv = here / "out" / "hv"
    hv.parent.mkdir()
    assert main(["history", "--fmu", str(fmu_path), "--force", "1000", "--rpm", "150",
                 "--stop-time", "0.8", "--output-dir", str(hv)]) == 0
    before = _names(hv)
    assert MANIFEST in before
    assert main(["validate", "--fmu", str(fmu_path), "--output-dir", str(hv),
                 "--cases", "nosuch"]) == 2
    assert _names(hv) == before
    assert main(["validate", "--fmu", str(fmu_path), "--output-dir", str(hv), "--bogus"]) == 2
    assert _names(hv) == before


@pytest.mark.parametrize("bad", [["--cases", "nosuch"], ["--bogus"]])
def test_a_refused_run_still_removes_its_own_manifest(here, fmu_path, bad):
    """validate's own folder: verdict and manifest go (documented, docs/cli.md)."""
    v = _verdict(here / "artifacts" / "validation")
    assert main(["validate", "--fmu", str(fmu_path), *bad]) == 2
    assert _names(v) == []


# ---- D6: a closed pipe is 141, not a failed check ------------------------------------------

def test_the_report_console_turns_a_closed_pipe_into_broken_pipe_error(monkeypatch):
    """rich's Console raises SystemExit(1) on a closed pipe: exit 1, a failed check to CI."""
    from harness.validation import validate as V

    class Gone:
        def write(self, text):
            raise BrokenPipeError(32, "Broken pipe")

        def flush(self):
            raise BrokenPipeError(32, "Broken pipe")

    console = V._console()
    console.file = Gone()
    with pytest.raises(BrokenPipeError):
        V.print_report(V.Report("f.fmu", "ref", {}, ["c"]), console=console)


def test_validate_into_head_ends_with_141_and_writes_nothing(tmp_path, fmu_path):
    out = tmp_path / "bp"
    proc = subprocess.Popen([sys.executable, "-m", "harness", "validate", "--fmu", str(fmu_path),
                             "--cases", CASE, "--output-dir", str(out)], cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert proc.stdout.readline().startswith(b"brake:")
    proc.stdout.close()  # | head -1: the table (after the run, a second on) finds no reader
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=300) == 141, err
    assert err == "" and not out.exists()
