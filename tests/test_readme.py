"""The README's Python example runs as printed (users copy it), against a fresh build."""
from __future__ import annotations

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def _python_blocks():
    return re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)


def test_the_harness_from_python_example_runs(fmu_path, capsys):
    block = next(b for b in _python_blocks() if "from harness" in b)
    code = block.replace('"artifacts/DiscBrake7DOF.fmu"', repr(str(fmu_path)))
    assert code != block, "the example no longer names artifacts/DiscBrake7DOF.fmu"
    namespace = {}
    exec(compile(code, str(README), "exec"), namespace)
    printed = capsys.readouterr().out.split("\n")
    rms, freq = (float(v) for v in printed[0].split())
    # the paper's 150 rpm / 1000 N limit cycle at 77.4 Hz, two unstable eigenvalues
    assert 600 < rms < 750 and abs(freq - 77.36) < 0.05
    assert "n_unstable=2" in printed[1]
    assert abs(float(printed[2]) - 793.3) < 0.5
    assert namespace["ref"]["a_y1"].size == namespace["res"].size
    assert namespace["a"]["time"][-1] == 1.0
