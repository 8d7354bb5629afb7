"""discbrake report's steps in processes of their own (issue 25): side by side where the cores
allow, their output kept whole and shown in the order they were started, and every step ended
when the report is interrupted."""
from __future__ import annotations

import time

import pytest

from harness.commands.report import _Steps

FAST = ["stability", "--forces", "500", "--speeds", "100"]


def test_steps_output_comes_in_start_order_with_each_steps_exit_code(tmp_path, capsys):
    log: list = []
    with _Steps(log, jobs=2, progress=False) as steps:
        # the first step is the slower one (a 3 x 3 grid and a boundary), the second refused
        # at once (exit 2): the second ends first, yet is shown second
        steps.start("grid", ["stability", "--forces", "400,800,1200", "--speeds", "50,100,200",
                             "--output-dir", str(tmp_path / "a")])
        steps.start("bad", ["stability", "--forces", "-5", "--output-dir", str(tmp_path / "b")])
        steps.wait()
    assert [t for t, *_ in log] == ["grid", "bad"]
    (_, _, code_a, _, text_a), (_, _, code_b, _, _) = log
    assert code_a == 0 and code_b == 2
    assert "grid: 3 forces x 3 speeds" in text_a           # the step's stdout, kept for the report
    assert (tmp_path / "a" / "grid.csv").is_file() and not (tmp_path / "b").exists()
    shown = capsys.readouterr().out
    assert shown.index("== grid:") < shown.index("== bad:")


def test_steps_run_side_by_side_up_to_the_jobs(tmp_path):
    """Two steps with two jobs overlap in time; with one job the second starts after the first."""
    def spans(jobs):
        log: list = []
        with _Steps(log, jobs=jobs, progress=False) as steps:
            for k in range(2):
                steps.start(f"s{k}", [*FAST, "--output-dir", str(tmp_path / f"j{jobs}-{k}")])
            started = [e for e in steps.running if e[3].poll() is None]   # alive now
            steps.wait()
        return started, log

    started, log = spans(2)
    assert len(started) == 2 and all(c == 0 for _, _, c, _, _ in log)   # both running at once
    started, log = spans(1)
    assert len(started) == 1 and all(c == 0 for _, _, c, _, _ in log)   # the second waited


def test_an_interrupt_ends_every_running_step_and_leaves_no_result(tmp_path):
    log: list = []
    with pytest.raises(KeyboardInterrupt):
        with _Steps(log, jobs=2, progress=False) as steps:
            steps.start("long", ["stability", "--forces", "100:3000:60", "--speeds", "1:300:60",
                                 "--output-dir", str(tmp_path / "long")])
            proc = steps.running[0][3]
            time.sleep(1.0)
            raise KeyboardInterrupt
    assert proc.poll() is not None                      # ended, not left running
    assert not (tmp_path / "long").exists()             # its staged result removed
    assert not [p for p in tmp_path.iterdir() if ".partial-" in p.name]
    assert log == []                                    # nothing recorded as a finished step


def test_a_step_killed_by_a_signal_counts_as_an_internal_error(tmp_path):
    log: list = []
    with _Steps(log, jobs=1, progress=False) as steps:
        steps.start("killed", ["stability", "--forces", "100:3000:60", "--speeds", "1:300:60",
                               "--output-dir", str(tmp_path / "k")])
        time.sleep(0.5)
        steps.running[0][3].kill()
        steps.wait()
    assert log[0][2] == 3


def test_records_name_the_result_folder_not_its_staging_folder(tmp_path):
    """The steps of a report run inside its staging folder and record its paths (validation's
    FMU, each folder's command line); once in place, no record names the staging folder."""
    import json

    from harness.commands.report import final_paths_in_records
    from harness.presentation import staging

    final = tmp_path / "out"
    s = staging.stage(final)
    try:
        (s / "validation").mkdir()
        fmu = s / "DiscBrake7DOF.fmu"
        (s / "validation" / "validation.json").write_text(json.dumps(
            {"fmu": str(fmu), "passed": True, "checks": [], "reference_dir": "/elsewhere"}))
        (s / "validation" / staging.MANIFEST).write_text(json.dumps(
            {"command_line": ["discbrake", "validate", "--fmu", str(fmu)]}))
        final_paths_in_records(s)
        data = json.loads((s / "validation" / "validation.json").read_text())
        assert data["fmu"] == str(final / "DiscBrake7DOF.fmu")
        assert data["reference_dir"] == "/elsewhere"          # other paths untouched
        manifest = json.loads((s / "validation" / staging.MANIFEST).read_text())
        assert manifest["command_line"][-1] == str(final / "DiscBrake7DOF.fmu")
        assert not list(s.rglob("*.part"))
    finally:
        staging.discard([s])
    # a folder that is not staged is left as it is
    plain = tmp_path / "plain"
    plain.mkdir()
    (plain / "validation.json").write_text(json.dumps({"fmu": str(plain / "x.fmu")}))
    final_paths_in_records(plain)
    assert json.loads((plain / "validation.json").read_text())["fmu"] == str(plain / "x.fmu")


def test_a_step_of_weight_zero_starts_beside_a_full_set_of_slots(tmp_path):
    """The report's twin validation (weight 0) runs beside the steps that fill the cores."""
    log: list = []
    with _Steps(log, jobs=1, progress=False) as steps:
        steps.start("full", [*FAST, "--output-dir", str(tmp_path / "a")])
        steps.start("light", [*FAST, "--output-dir", str(tmp_path / "b")], weight=0)
        started = [e for e in steps.running if e[3].poll() is None]
        steps.wait()
    assert len(started) == 2 and [c for _, _, c, _, _ in log] == [0, 0]


def test_sigterm_while_the_twin_compiles_ends_the_compilers_and_leaves_no_report(tmp_path):
    """SIGTERM to `discbrake report` while its twin's first compile runs beside the timing of
    the pythonfmu FMU: exit 143, no result folder, no process of the report's session left
    (the compilers included)."""
    import os
    import signal
    import subprocess
    import sys

    from sessions import left_alive

    from harness.building import native_build

    if native_build.unavailable_reason():
        pytest.skip(native_build.unavailable_reason())
    out = tmp_path / "rep"
    proc = subprocess.Popen([sys.executable, "-m", "harness", "report", "--no-progress",
                             "--output-dir", str(out)], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True)

    def compiling() -> bool:
        return _compiling(proc.pid)

    deadline = time.monotonic() + 60   # the compiler runs under the report: stop the report alone
    while time.monotonic() < deadline and proc.poll() is None and not compiling():
        time.sleep(0.05)
    assert compiling(), "the report never compiled its twin"
    proc.send_signal(signal.SIGTERM)
    text = proc.communicate(timeout=60)[0]
    assert proc.returncode == 143, text
    left = left_alive(proc.pid, within=1.0)
    assert not left, f"left running: {left}"
    assert not out.exists() and not [p for p in tmp_path.iterdir() if ".partial-" in p.name]
    assert not os.path.exists(str(out) + ".part")


@pytest.mark.parametrize("sig", ["SIGINT", "SIGTERM"])
def test_a_signal_while_a_verb_builds_its_default_twin_ends_every_compiler(tmp_path, sig):
    """validate --interface me builds the default twin in a new interpreter (ensure_native):
    Ctrl-C to the group or SIGTERM to the verb while the compilers run ends them all (they run
    in process groups of their own) and leaves nothing in TMPDIR (an outside audit: the
    build was SIGKILLed before it could end its compilers; a second signal cut its ending
    short)."""
    import os
    import signal
    import subprocess
    import sys

    from sessions import left_alive

    from harness.building import native_build

    if native_build.unavailable_reason():
        pytest.skip(native_build.unavailable_reason())
    tmpd = tmp_path / "tmpd"
    tmpd.mkdir()
    proc = subprocess.Popen([sys.executable, "-m", "harness", "validate", "--interface", "me",
                             "--cases", "paper_150rpm_500N", "--output-dir", str(tmp_path / "me")],
                            cwd=tmp_path, env={**os.environ, "TMPDIR": str(tmpd)},
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)

    def compiling() -> bool:
        return _compiling(proc.pid)

    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and proc.poll() is None and not compiling():
        time.sleep(0.05)
    assert compiling(), "the verb never compiled the twin"
    if sig == "SIGINT":
        os.killpg(proc.pid, signal.SIGINT)
    else:
        proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == (130 if sig == "SIGINT" else 143), err
    left = left_alive(proc.pid, within=1.5)
    assert not left, f"left running: {left}"
    assert not list(tmpd.iterdir())
    assert not (tmp_path / "me").exists()


def _compiling(sid: int) -> bool:
    """A C compiler (cc1) runs in session sid."""
    from pathlib import Path

    from sessions import session_processes

    for pid in session_processes(sid):
        try:
            if Path(f"/proc/{pid}/comm").read_text().strip() == "cc1":
                return True
        except OSError:
            pass
    return False
