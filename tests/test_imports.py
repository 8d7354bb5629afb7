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


#: harness.building's modules, each importing only those before it (issue 24 s.4)
BUILD_ORDER = ("description", "pythonfmu", "native_codegen", "native_build", "native_vehicle", "cli")


def _imports_of(path: Path) -> set:
    import ast

    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
            names.update(f"{node.module}.{a.name}" for a in node.names)
        elif isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
    return names


def test_building_is_a_room_of_its_own_with_imports_one_way():
    """The FMU builders live in harness.building, import nothing from harness.simulation (the
    code that runs FMUs), and import each other in one direction only (they used to import each
    other in a circle: build.py, native_build.py, native_vehicle.py)."""
    folder = ROOT / "harness" / "building"
    found = {p.stem for p in folder.glob("*.py")} - {"__init__", "__main__"}
    assert found == set(BUILD_ORDER), f"harness/building holds {sorted(found)}: place it in BUILD_ORDER"
    for i, name in enumerate(BUILD_ORDER):
        imports = _imports_of(folder / f"{name}.py")
        assert not {m for m in imports if m.startswith("harness.simulation")}, \
            f"harness.building.{name} imports the running side: {sorted(imports)}"
        later = {m for m in imports for after in BUILD_ORDER[i:]
                 if m == f"harness.building.{after}" or m.startswith(f"harness.building.{after}.")}
        assert not later, f"harness.building.{name} imports {sorted(later)}, which come after it"
    assert not list((ROOT / "harness" / "simulation").glob("*build*.py")), \
        "build code is back in harness/simulation"
