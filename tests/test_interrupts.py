"""Interrupts end every worker (issue 10, defect 2) and leave no result claiming success.

Each test starts the command line as a subprocess in its own session (as a terminal
or a CI runner does), waits until its worker processes exist and are running, then
sends SIGINT to the whole process group (Ctrl-C in a terminal) or SIGTERM to the
parent only (a CI timeout). The verb must exit 130 / 143 with one line on stderr
naming the interruption and no traceback (not one per worker either), no process of
the session may be left after a few seconds, and no verdict or result file may be
in the output folder. A normal validate run leaves no temporary folders behind.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")

from sessions import left_alive  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
RESULT_FILES = ("junit.xml", "validation.json", "time_domain.csv")


def _workers(pid: int) -> list[int]:
    """Worker processes of pid (spawned multiprocessing children or Dask workers; not the
    resource tracker)."""
    kids = []
    for task in Path(f"/proc/{pid}/task").glob("*"):
        try:
            kids += [int(k) for k in (task / "children").read_text().split()]
        except OSError:
            pass
    found = []
    for k in kids:
        try:
            cmd = Path(f"/proc/{k}/cmdline").read_bytes()
        except OSError:
            continue
        if b"spawn_main" in cmd or cmd.startswith(b"dask worker"):
            found.append(k)
    return found


def _start(tmp_path: Path, *args: str) -> tuple[subprocess.Popen, Path, Path]:
    """Start the verb; its stdout/stderr go to files (a pipe would stay open as long as any
    worker lives, and waiting for it would hide a worker that outlives its parent)."""
    out, tmp = tmp_path / "out", tmp_path / "tmp"
    out.mkdir()
    tmp.mkdir()
    env = dict(os.environ, TMPDIR=str(tmp), PYTHONUNBUFFERED="1")
    with open(tmp_path / "stdout", "wb") as so, open(tmp_path / "stderr", "wb") as se:
        proc = subprocess.Popen([sys.executable, "-m", "harness", *args, "--output-dir", str(out)],
                                cwd=tmp_path, env=env, stdout=so, stderr=se,
                                start_new_session=True)
    proc.stderr_path = tmp_path / "stderr"
    return proc, out, tmp


def _wait(proc: subprocess.Popen, timeout: float = 20.0) -> str:
    """Wait for the parent only; return its stderr."""
    try:
        proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        raise AssertionError(f"the parent did not exit within {timeout} s of the signal")
    return proc.stderr_path.read_text(errors="replace")


def _wait_until_running(proc: subprocess.Popen, tmp: Path, n: int = 2,
                        timeout: float = 60.0) -> list[int]:
    """Wait until proc has n workers and the FMU is extracted (the workers are in FMU runs)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert proc.poll() is None, _wait(proc)
        workers = _workers(proc.pid)
        if len(workers) >= n and any(tmp.rglob("discbrake_discbrake_*")):
            time.sleep(0.3)
            return workers
        time.sleep(0.05)
    raise AssertionError(f"no {n} workers running the FMU within {timeout} s")


def _interrupt_and_check(proc, out: Path, tmp: Path, sig: int, to_group: bool, verb: str):
    t0 = time.monotonic()
    if to_group:
        os.killpg(proc.pid, sig)
    else:
        os.kill(proc.pid, sig)
    _wait(proc)
    took = time.monotonic() - t0
    left = left_alive(proc.pid, within=5.0)
    err = proc.stderr_path.read_text(errors="replace")  # with what the children wrote last
    code, word = {signal.SIGINT: (130, "interrupted (SIGINT)"),
                  signal.SIGTERM: (143, "terminated (SIGTERM)")}[sig]
    assert proc.returncode == code, err
    assert took < 3.0, f"the parent took {took:.1f} s to exit: it waited for its workers"
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith(f"discbrake {verb}: {word}"), err
    assert "Traceback" not in err
    assert not left, f"processes left alive 5 s after the parent exited: {left}"
    assert not [f for f in RESULT_FILES if (out / f).exists()], sorted(os.listdir(out))
    assert not list(tmp.glob("discbrake_*")), sorted(os.listdir(tmp))


VALIDATE = ("validate", "--workers", "2")
STABILITY = ("stability", "--time-domain", "--forces", "300,500,1000", "--speeds", "15,150,250",
             "--workers", "2", "--no-progress", "--stop-time", "6")


@pytest.mark.parametrize("verb_args", [VALIDATE, STABILITY], ids=["validate", "stability"])
@pytest.mark.parametrize("sig,to_group", [(signal.SIGINT, True), (signal.SIGTERM, False)],
                         ids=["sigint-group", "sigterm-parent"])
def test_interrupt_ends_every_worker(fmu_path, tmp_path, verb_args, sig, to_group):
    proc, out, tmp = _start(tmp_path, *verb_args, "--fmu", str(fmu_path))
    _wait_until_running(proc, tmp)
    assert proc.poll() is None, "the run ended before the signal: make it longer"
    _interrupt_and_check(proc, out, tmp, sig, to_group, verb_args[0])


def test_sigterm_closes_a_local_dask_cluster(fmu_path, tmp_path):
    """A Dask LocalCluster started for the run: its busy workers end at once, without the
    heartbeat errors a graceful close would log."""
    proc, out, tmp = _start(tmp_path, *STABILITY, "--scheduler", "dask-local:2",
                            "--fmu", str(fmu_path))
    _wait_until_running(proc, tmp)
    _interrupt_and_check(proc, out, tmp, signal.SIGTERM, False, "stability")


def test_ctrl_c_while_workers_start(fmu_path, tmp_path):
    """Ctrl-C the moment the workers exist (still importing): no traceback from any of them
    (they start with SIGINT blocked, inherited from the parent, and then ignore it)."""
    proc, out, tmp = _start(tmp_path, *VALIDATE, "--fmu", str(fmu_path))
    deadline = time.monotonic() + 60
    while len(_workers(proc.pid)) < 2 and time.monotonic() < deadline:
        assert proc.poll() is None, _wait(proc)
        time.sleep(0.01)
    _interrupt_and_check(proc, out, tmp, signal.SIGINT, True, "validate")


def test_workers_die_with_a_killed_parent(fmu_path, tmp_path):
    """SIGKILL leaves the parent no chance to clean up: the kernel ends its workers at once
    (long runs here, so that a worker that merely noticed the parent's end after its
    chunk would still be running)."""
    args = [*STABILITY[:-1], "30"]  # --stop-time 30: each cell runs for seconds
    proc, out, tmp = _start(tmp_path, *args, "--fmu", str(fmu_path))
    workers = _wait_until_running(proc, tmp)
    os.kill(proc.pid, signal.SIGKILL)
    _wait(proc)
    left = left_alive(proc.pid, within=1.5)
    assert workers and not left, f"processes left alive 1.5 s after the parent was killed: {left}"
    assert not [f for f in RESULT_FILES if (out / f).exists()]


def test_ctrl_c_on_history_exits_130(fmu_path, tmp_path):
    """history runs the FMU in this process: Ctrl-C inside the FMU's Python code must come
    out as an interrupt, not as an FMU failure (formerly exit 1 with chained tracebacks)."""
    proc, out, tmp = _start(tmp_path, "history", "--fmu", str(fmu_path), "--force", "1000",
                            "--rpm", "150", "--stop-time", "60")
    deadline = time.monotonic() + 30
    while not list(tmp.glob("discbrake_*")) and time.monotonic() < deadline:
        time.sleep(0.05)  # the FMU is extracted: it runs now, or a moment later
    time.sleep(1.0)
    assert proc.poll() is None
    os.killpg(proc.pid, signal.SIGINT)
    err = _wait(proc)
    assert proc.returncode == 130, err
    assert [line for line in err.splitlines() if line.strip()] == [
        "discbrake history: interrupted (SIGINT); workers stopped, no result written"], err
    assert not list(tmp.glob("discbrake_*"))


def test_validate_leaves_no_temporary_folders(fmu_path, tmp_path):
    """Each worker removes the folder its FMU was extracted to (formerly two left per run)."""
    proc, out, tmp = _start(tmp_path, "validate", "--fmu", str(fmu_path), "--workers", "2",
                            "--cases", "paper_150rpm_500N", "paper_15rpm_500N")
    err = _wait(proc, timeout=120)
    assert proc.returncode == 0, err
    assert (out / "junit.xml").is_file()
    assert sorted(os.listdir(tmp)) == []


def test_a_local_dask_cluster_leaves_no_temporary_folders(fmu_path, tmp_path):
    """Dask's work space (its lock files) and the workers' files go to the run's scratch
    folder, removed at the end (Dask's dask-scratch-space used to stay in the temp folder)."""
    proc, out, tmp = _start(tmp_path, "stability", "--fmu", str(fmu_path), "--forces", "500",
                            "--speeds", "150", "--time-domain", "--scheduler", "dask-local:1")
    err = _wait(proc, timeout=120)
    assert proc.returncode == 0, err
    assert sorted(os.listdir(tmp)) == []


def test_ctrl_c_on_the_vehicle_co_simulation_exits_130(fmu_path, vehicle_fmu, tmp_path):
    """The closed loop runs both FMUs in this process (master, container, SSP): Ctrl-C in
    any of them is an interrupt, not an FMU failure."""
    proc, out, tmp = _start(tmp_path, "vehicle", "--fmu", str(fmu_path), "--vehicle-fmu",
                            str(vehicle_fmu), "--stop-time", "60", "--max-rows", "1000000")
    deadline = time.monotonic() + 30
    while not list(tmp.glob("discbrake_*")) and time.monotonic() < deadline:
        time.sleep(0.05)  # the FMUs are extracted: the master loop runs now
    time.sleep(1.5)
    assert proc.poll() is None
    os.killpg(proc.pid, signal.SIGINT)
    err = _wait(proc)
    assert proc.returncode == 130, err
    assert [line for line in err.splitlines() if line.strip()] == [
        "discbrake vehicle: interrupted (SIGINT); workers stopped, no result written"], err
    assert not list(tmp.glob("discbrake_*"))  # both FMUs' extracted folders removed


def test_an_fmu_runner_never_closed_leaves_no_temporary_folder(fmu_path, tmp_path):
    """A Python user who forgets FMURunner.close(): the extracted FMU goes at exit."""
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    code = (f"from harness.simulation.fmu import FMURunner\n"
            f"r = FMURunner({str(fmu_path)!r})\n"
            f"r.run({{'brake_pressure': 1e6, 'disc_speed': 10.0}}, stop_time=0.01)\n"
            f"import os; print(sorted(os.listdir({str(tmp)!r})))\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env=dict(os.environ, TMPDIR=str(tmp)), timeout=120)
    assert "discbrake_discbrake_" in proc.stdout, (proc.stdout, proc.stderr[-2000:])  # it was there
    assert sorted(os.listdir(tmp)) == []


@pytest.mark.parametrize("sig", ["SIGINT", "SIGTERM"])
def test_a_signal_inside_the_fmus_instantiation_comes_out_as_itself(fmu_path, monkeypatch, sig):
    """A pythonfmu FMU runs its slave's Python code in fmi2Instantiate: a signal landing there
    is turned by pythonfmu into a failed instantiation, and fmpy raises "Failed to instantiate
    model", which the command line reported as an internal error (exit 3; found: SIGTERM to
    `discbrake report` while it timed the FMU). FMURunner raises the interruption itself."""
    from fmpy.fmi2 import FMU2Slave

    from harness.cli import _on_sigterm
    from harness.errors import Terminated
    from harness.simulation.fmu import FMURunner

    signum = getattr(signal, sig)
    real = FMU2Slave.instantiate

    def interrupted(self, *args, **kwargs):  # the signal arrives while the slave is made
        try:
            os.kill(os.getpid(), signum)
            time.sleep(0.5)                  # the handler runs here, inside the "FMU"
        except BaseException:
            pass                             # what pythonfmu does with any exception
        raise Exception("Failed to instantiate model")

    previous = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        monkeypatch.setattr(FMU2Slave, "instantiate", interrupted)
        with pytest.raises(KeyboardInterrupt if sig == "SIGINT" else Terminated):
            FMURunner(fmu_path)
        monkeypatch.setattr(FMU2Slave, "instantiate", real)
        with FMURunner(fmu_path) as runner:  # no signal: an ordinary instantiation
            assert runner.run(stop_time=0.01, output_interval=1e-3).size == 11
    finally:
        signal.signal(signal.SIGTERM, previous)


def _verb_that(monkeypatch, then):
    """stability's verb function wrapped: it runs, then `then()` (inside the verb)."""
    from harness.commands import stability

    real = stability._main

    def wrapped(args):
        code = real(args)
        then()
        return code
    monkeypatch.setattr(stability, "_main", wrapped)


def _stability(tmp_path):
    from harness.cli import main

    return main(["stability", "--forces", "500", "--speeds", "100", "--output-dir",
                 str(tmp_path / "out"), "--no-progress"])


def test_a_signal_whose_exception_was_dropped_still_ends_the_run_as_interrupted(
        tmp_path, monkeypatch, capsys):
    """A Ctrl-C whose KeyboardInterrupt something swallowed (Python drops an exception raised
    in some callbacks; an import turns it into ImportError) is still an interruption: exit
    130, no result folder (an outside audit: SIGTERM during an import ended in exit 0)."""
    def swallowed():
        try:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.5)
        except KeyboardInterrupt:
            pass
    _verb_that(monkeypatch, swallowed)
    assert _stability(tmp_path) == 130
    assert "interrupted (SIGINT); workers stopped, no result written" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_an_import_an_interruption_broke_is_an_interruption_not_an_internal_error(
        tmp_path, monkeypatch, capsys):
    def broken_import():
        try:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.5)
        except KeyboardInterrupt:
            raise ImportError("PyCapsule_Import could not import module \"datetime\"") from None
    _verb_that(monkeypatch, broken_import)
    assert _stability(tmp_path) == 130
    err = capsys.readouterr().err
    assert "internal error" not in err and "interrupted (SIGINT)" in err
    assert not (tmp_path / "out").exists()


def test_a_signal_while_the_result_moves_into_place_leaves_a_whole_result_and_says_so(
        tmp_path, monkeypatch, capsys):
    """The signal is held back while the folders move; once they are in place the run is done:
    its own exit code and a line saying the signal came after (it said 'no result written'
    beside a whole, committed result)."""
    from harness.presentation import staging

    real = staging._commit

    def commit_interrupted(*args, **kwargs):
        os.kill(os.getpid(), signal.SIGINT)   # held back until every folder is in place
        return real(*args, **kwargs)
    monkeypatch.setattr(staging, "_commit", commit_interrupted)
    assert _stability(tmp_path) == 0
    err = capsys.readouterr().err
    assert "SIGINT arrived after the result was written; the run is complete" in err
    assert (tmp_path / "out" / "grid.csv").is_file()
    assert (tmp_path / "out" / staging.MANIFEST).is_file()


def test_ctrl_c_while_the_arguments_are_parsed_is_one_line(tmp_path):
    """run() catches an interruption before main's own handlers are in place: one line, 130."""
    code = ("import os, signal, harness.cli as c\n"
            "def parse(*a, **k):\n"
            "    os.kill(os.getpid(), signal.SIGINT)\n"
            "c.build_parser = parse\n"
            "c.run()\n")
    proc = subprocess.run([sys.executable, "-c", code, "stability"], capture_output=True,
                          text=True, timeout=60, cwd=tmp_path)
    assert proc.returncode == 130
    assert proc.stderr.strip() == ("discbrake stability: interrupted (SIGINT); workers stopped, "
                                   "no result written")
