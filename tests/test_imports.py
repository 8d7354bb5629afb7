"""Start-up and imports: the parser imports nothing heavy, and no module names what it did not
import (the verbs import their work inside their functions, where a forgotten import shows only
when that path runs)."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("numpy", "scipy", "matplotlib", "fmpy", "tqdm", "rich", "dask")


def test_building_the_parser_imports_nothing_heavy():
    """discbrake --help and every verb's --help need only argparse and the options (issue 25:
    the parser used to import every verb's work, scipy.stats and matplotlib among them)."""
    code = ("import sys; from harness import cli; cli.build_parser(); "
            f"print(sorted({{m.split('.')[0] for m in sys.modules}} & set({HEAVY!r})))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "[]", f"building the parser imported {out}"


def test_no_module_uses_a_name_it_did_not_import():
    from pyflakes import api, reporter

    class Collect(reporter.Reporter):
        def __init__(self):
            super().__init__(None, None)
            self.undefined = []

        def flake(self, message):
            text = str(message)
            if "undefined name" in text:
                self.undefined.append(text)

        def syntaxError(self, *args):  # noqa: N802 - pyflakes' API
            self.undefined.append(f"syntax error: {args}")

        def unexpectedError(self, filename, msg):  # noqa: N802
            self.undefined.append(f"{filename}: {msg}")

    rep = Collect()
    for folder in ("harness", "fmu_src"):
        api.checkRecursive([str(ROOT / folder)], rep)
    assert rep.undefined == []
