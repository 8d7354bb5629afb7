"""Processes of a session, for the tests that signal a verb started with start_new_session=True
(its pid is its session id) and check that none of its workers or figure processes outlives it.
Linux only (/proc)."""
from __future__ import annotations

import os
import signal
import time
from pathlib import Path


def alive(pid: int) -> bool:
    """pid is a process that has not ended (a zombie, dead but not yet reaped, has)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat[stat.rindex(")") + 2:].split()[0] != "Z"


def session_processes(sid: int) -> list[int]:
    """Live (not zombie) processes of session sid but its leader (the verb, pid sid): its
    workers, renderers and figure processes."""
    out = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit() or int(d.name) == sid:
            continue
        try:
            stat = (d / "stat").read_text()
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2:].split()  # after "pid (comm) "
        if fields[0] != "Z" and int(fields[3]) == sid:
            out.append(int(d.name))
    return out


def left_alive(sid: int, within: float) -> list[int]:
    """The processes of session sid still alive `within` seconds from now (polled); each is
    then killed (SIGKILL), so that a failing test leaves none behind."""
    deadline = time.monotonic() + within
    while session_processes(sid) and time.monotonic() < deadline:
        time.sleep(0.05)
    left = session_processes(sid)
    for pid in left:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    return left
