"""Mutation scores: stage a suite's modules and tests, run mutmut there, report.

    python benchmarks/mutation_score.py [--suite core|edge|outside|design] [--stage build/mutation]
                                        [--max-children 2] [--timeout 1500]
                                        [--resume [--recheck]] [--report-only]
                                        [--only discbrake7dof/stepper.py ...]
                                        [--tests tests/test_foo.py ...]

Suites: core (the physics core with the `core` test tier, pyproject.toml's [tool.mutmut]),
edge (the result staging and the time-domain verdict with FMU-free tests), outside (the FMI
adapter and the modules around the core with tests/test_outside_*.py), design (the design verbs'
analysis, the friction fit, the brake's resolution and physics check, options, cross-check and
the engine with tests/test_design_*.py); see docs/mutation.md.

mutmut 3 names every mutant by its file's path (``fmu_src/discbrake7dof/physics.py`` would
become module ``fmu_src.discbrake7dof.physics``) and only recognises the source at the top
level, in src/ or in source/; the tests import ``discbrake7dof``. So this script copies the
core into a stage folder with ``discbrake7dof/`` and ``harness/`` side by side at the top
level, together with tests/ and a pyproject.toml holding the repository's ``[tool.mutmut]``
and ``[tool.pytest.ini_options]`` sections, and runs ``mutmut run`` there (mutmut then
copies the stage into stage/mutants/ and puts that first on sys.path, ahead of the editable
install). The working tree is never modified.

Prints the score per module (killed / (killed + survived); timeouts count as killed,
mutants no core test reaches are listed apart) and every survivor with its diff, which is
what docs/mutation.md records and explains. Exit status 0 if the run completed, 1 if not,
2 if --resume finds the checkout's sources changed since the stage was made.

``--only`` restricts the staged ``only_mutate`` to some of its paths (stage paths, as in
pyproject.toml's ``[tool.mutmut]``), e.g. to measure one module again after it changed; the
tests run are the same. Give it again with ``--resume`` (the stage's configuration is
rewritten then).

``--tests`` replaces the suite's test files by these (its marker selection, e.g. ``-m "not
fmu"``, stays), e.g. ``--suite design --only harness/simulation/engine.py --tests
tests/test_design_engine.py`` for the engine with the tests written against its mutants: a
narrower selection can only kill fewer mutants, so its score is a lower bound for the suite's.
"""
from __future__ import annotations

import argparse
import collections
import os
import shutil
import subprocess
import sys
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MUTMUT = Path(sys.executable).with_name("mutmut")

#: what goes into the stage: (source in the checkout, name in the stage); the FMU's slave
#: (the FMI adapter and its foundation) at the top level, as pythonfmu imports them
STAGE = (("fmu_src/discbrake7dof", "discbrake7dof"), ("harness", "harness"), ("tests", "tests"),
         ("fmu_src/DiscBrake7DOF.py", "DiscBrake7DOF.py"), ("fmu_src/fmi_slave.py", "fmi_slave.py"))

#: the modules around the core (issue 18), each with its fast tests in tests/test_outside_*.py
OUTSIDE = ["DiscBrake7DOF.py", "fmi_slave.py", "harness/validation/validate.py",
           "harness/analysis/time_domain.py", "harness/analysis/calibration.py",
           "harness/analysis/uncertainty.py", "harness/analysis/braking.py",
           "harness/operating_point.py", "harness/parameter_sets.py", "harness/units.py",
           "harness/simulation/ssp.py"]

#: the suites: what is mutated and by which tests. "core" is pyproject.toml's [tool.mutmut];
#: "edge" is the result staging and the time-domain verdict (issue 18) with the FMU-free tests
#: that guard them (-m "not fmu": no FMU is built per mutant)
SUITES = {
    "edge": {"only_mutate": ["harness/presentation/staging.py", "harness/analysis/verdict.py"],
             "pytest_add_cli_args_test_selection": [
                 "-m", "not fmu", "-k", "not closed_pipe", "tests/test_no_silent_wrong_answer.py",
                 "tests/test_user_slips.py", "tests/test_stability.py", "tests/test_edge_units.py"]},
    # the FMI adapter (driven in-process, tests/slave_in_process.py), validate, calibration,
    # uncertainty, braking, operating points, parameter sets, units, SSP: with the fast tests
    # written for them (tests/test_outside_*.py, found when the stage is made) and the FMU-free
    # unit tests of the edge; no FMU is built per mutant
    "outside": {"only_mutate": OUTSIDE,
                "source_paths": ["discbrake7dof", "harness", "DiscBrake7DOF.py", "fmi_slave.py"],
                "pytest_add_cli_args_test_selection": [
                    "-m", "not fmu", "tests/test_edge_units.py", "tests/test_outside_*.py"]},
}

#: the newer code no mutation run had covered (issue 23 s.7): the design verbs' analysis (modes,
#: sensitivity, countermeasure), the friction fit's statistics, the brake's resolution and its
#: physics check, the shared options, cross-check and the parallel engine; each with the fast
#: tests written against its mutants (tests/test_design_*.py) and the FMU-free tests that name it
DESIGN = ["harness/analysis/modes.py", "harness/analysis/sensitivity.py",
          "harness/analysis/countermeasure.py", "harness/analysis/friction_fit.py",
          "harness/options.py", "harness/brake.py", "harness/analysis/plausibility.py",
          "harness/commands/cross_check.py", "harness/simulation/engine.py"]
SUITES["design"] = {
    "only_mutate": DESIGN,
    "pytest_add_cli_args_test_selection": [
        "-m", "not fmu", "tests/test_design_*.py", "tests/test_modes.py", "tests/test_mode_tracking.py",
        "tests/test_sensitivity.py", "tests/test_countermeasure.py", "tests/test_friction_fit.py",
        "tests/test_plausibility.py", "tests/test_brake_object.py", "tests/test_engine.py",
        "tests/test_edge_units.py"]}

#: mutmut status -> counted as
KILLED = {"killed", "timeout", "segfault"}
SURVIVED = {"survived", "suspicious"}


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {v!r} to TOML")


def stage(dest: Path, only=None, suite: str = "core", tests=None) -> None:
    """A fresh stage: the core at the top level and the mutmut/pytest configuration."""
    if dest.exists():
        shutil.rmtree(dest)
    dest.mkdir(parents=True)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", ".hypothesis", ".pytest_cache")
    for src, name in STAGE:
        if (ROOT / src).is_dir():
            shutil.copytree(ROOT / src, dest / name, ignore=ignore)
        else:
            shutil.copy2(ROOT / src, dest / name)
    write_config(dest, only, suite, tests)


def only_mutate() -> list:
    """The checkout's [tool.mutmut] only_mutate (stage paths)."""
    return tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["mutmut"]["only_mutate"]


def write_config(dest: Path, only=None, suite: str = "core", tests=None) -> None:
    """The stage's pyproject.toml: the checkout's [tool.mutmut] and [tool.pytest.ini_options]
    (only: a subset of only_mutate to mutate instead of all of it; suite: SUITES' settings
    instead of the core's; tests: test files to run instead of the suite's, its options kept)."""
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]
    config["mutmut"].update(SUITES.get(suite, {}))
    selection = []
    chosen = config["mutmut"]["pytest_add_cli_args_test_selection"]
    if tests:
        chosen = select_tests(chosen, tests)
    for arg in chosen:
        if "*" in arg:  # a glob of test files, expanded in the checkout
            selection += sorted(str(f.relative_to(ROOT)) for f in ROOT.glob(arg))
        else:
            selection.append(arg)
    config["mutmut"]["pytest_add_cli_args_test_selection"] = selection
    if only:
        config["mutmut"]["only_mutate"] = list(only)
    lines = []
    for section in ("mutmut", "pytest.ini_options"):
        table = config
        for key in section.split("."):
            table = table[key]
        lines.append(f"[tool.{section}]")
        lines += [f"{k} = {_toml_value(v)}" for k, v in table.items()]
        lines.append("")
    (dest / "pyproject.toml").write_text("\n".join(lines))


def select_tests(selection: list, tests) -> list:
    """selection's options (``-m EXPR``, ``-k EXPR``, any ``-x``) with tests as its files."""
    kept, args = [], list(selection)
    while args:
        arg = args.pop(0)
        if arg in ("-m", "-k"):
            kept += [arg, args.pop(0)]
        elif arg.startswith("-"):
            kept.append(arg)
    return kept + list(tests)


def stale_sources(dest: Path) -> list:
    """Staged sources (everything but tests/) that differ from the checkout's: a --resume over
    them would test the old code's mutants with the new tests (whose run may fail for it)."""
    import filecmp

    stale = []
    for src, name in STAGE:
        if name == "tests":
            continue
        a, b = ROOT / src, dest / name
        if a.is_file():
            if not b.is_file() or not filecmp.cmp(a, b, shallow=False):
                stale.append(src)
            continue
        for f in sorted(a.rglob("*.py")):
            g = b / f.relative_to(a)
            if "__pycache__" not in f.parts and (not g.is_file() or not filecmp.cmp(f, g, shallow=False)):
                stale.append(str(f.relative_to(ROOT)))
    return stale


def refresh_tests(dest: Path) -> None:
    """The checkout's tests into an existing stage (the staged sources and results stay)."""
    shutil.rmtree(dest / "tests")
    shutil.copytree(ROOT / "tests", dest / "tests",
                    ignore=shutil.ignore_patterns("__pycache__", "*.pyc", ".hypothesis", ".pytest_cache"))


def run_mutmut(dest: Path, max_children: int, timeout: float, names=()) -> bool:
    """mutmut run in the stage (names: re-test just these mutants, whatever their last verdict)."""
    env = dict(os.environ, DISCBRAKE_NORMAL_EXIT="1")  # see tests/conftest.py (os._exit after fmpy)
    log = dest / "mutmut-run.log"
    t0 = time.monotonic()
    with open(log, "a") as out:
        try:
            proc = subprocess.run([str(MUTMUT), "run", "--max-children", str(max_children), *names], cwd=dest,
                                  env=env, stdout=out, stderr=subprocess.STDOUT, timeout=timeout)
        except subprocess.TimeoutExpired:
            print(f"mutmut did not finish within {timeout:.0f} s (log: {log}); partial results follow")
            drop_broken_results(dest)
            return False
    print(f"mutmut run: exit {proc.returncode} after {time.monotonic() - t0:.0f} s (log: {log})")
    return proc.returncode == 0


def drop_broken_results(dest: Path) -> None:
    """A killed mutmut can leave a results file (mutants/<module>.meta) half written; drop it
    with its mutants, so that --resume generates and tests that module again."""
    import json

    for meta in (dest / "mutants").rglob("*.meta"):
        try:
            json.loads(meta.read_text())
        except ValueError:
            print(f"dropping the unreadable {meta} (its module is tested again on --resume)")
            for suffix in (".meta", ".spans", ""):
                Path(str(meta)[: -len(".meta")] + suffix).unlink(missing_ok=True)


def results(dest: Path) -> dict:
    """{mutant name: status} of every mutant."""
    out = subprocess.run([str(MUTMUT), "results", "--all", "true"], cwd=dest, capture_output=True,
                         text=True, env=dict(os.environ, DISCBRAKE_NORMAL_EXIT="1"), check=True).stdout
    status = {}
    for line in out.splitlines():
        name, sep, st = line.strip().rpartition(": ")
        if sep and "__mutmut_" in name:
            status[name] = st.strip()
    return status


def module_of(name: str) -> str:
    return name.split(".x")[0]


def report(dest: Path, show_diffs: bool = True) -> None:
    status = results(dest)
    if not status:
        print("no mutmut results in", dest)
        return
    per = collections.defaultdict(collections.Counter)
    for name, st in status.items():
        per[module_of(name)][st] += 1
    total = collections.Counter()
    print(f"{'module':36s} {'mutants':>8s} {'killed':>7s} {'survived':>9s} {'no tests':>9s} {'score':>7s}")
    for mod in sorted(per):
        c = per[mod]
        total.update(c)
        k = sum(c[s] for s in KILLED)
        s = sum(c[s] for s in SURVIVED)
        print(f"{mod:36s} {sum(c.values()):8d} {k:7d} {s:9d} {c['no tests']:9d} {100 * k / max(k + s, 1):6.1f}%")
    k = sum(total[s] for s in KILLED)
    s = sum(total[s] for s in SURVIVED)
    print(f"{'all':36s} {sum(total.values()):8d} {k:7d} {s:9d} {total['no tests']:9d} {100 * k / max(k + s, 1):6.1f}%")
    other = {st: n for st, n in total.items() if st not in KILLED | SURVIVED | {"no tests"}}
    if other:
        print("other statuses:", other)
    for label, wanted in (("survived", SURVIVED), ("no tests", {"no tests"})):
        names = sorted((n for n, st in status.items() if st in wanted),
                       key=lambda n: (module_of(n), n.split("__mutmut_")[0], int(n.rsplit("_", 1)[1])))
        print(f"\n== {label}: {len(names)}")
        sources = {}
        for name in names:
            print(name)
            if show_diffs:
                for line in mutant_diff(dest, name, sources):
                    print("    " + line)


def mutant_diff(dest: Path, name: str, cache: dict) -> list:
    """The changed lines of one mutant ('- original', '+ mutated'), read from mutmut's
    generated module (the same as `mutmut show`, without starting mutmut for every mutant)."""
    import ast
    import difflib

    module, _, func = name.partition(".x")
    func = "x" + func
    path = dest / "mutants" / (module.replace(".", "/") + ".py")
    if path not in cache:
        text = path.read_text()
        lines = text.splitlines()
        cache[path] = {node.name: "\n".join(lines[node.lineno - 1:node.end_lineno])
                       for node in ast.walk(ast.parse(text))
                       if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))}
    defs = cache[path]
    orig = defs.get(func.rpartition("__mutmut_")[0] + "__mutmut_orig")
    mutated = defs.get(func)
    if orig is None or mutated is None:
        return ["(source not found)"]
    a = orig.splitlines()[1:]
    b = mutated.splitlines()[1:]
    return [("- " if l[0] == "-" else "+ ") + l[1:].strip()
            for l in difflib.unified_diff(a, b, lineterm="", n=0)
            if l[:1] in "+-" and l[:3] not in ("+++", "---")]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--stage", type=Path, default=ROOT / "build" / "mutation",
                    help="stage folder (default build/mutation, git-ignored)")
    ap.add_argument("--max-children", type=int, default=2, help="parallel mutmut workers (default 2)")
    ap.add_argument("--timeout", type=float, default=1500.0, help="limit for the mutmut run [s]")
    ap.add_argument("--report-only", action="store_true", help="only report the stage's last run")
    ap.add_argument("--resume", action="store_true",
                    help="keep the staged sources and results, refresh the tests, run the mutants "
                         "not yet checked")
    ap.add_argument("--recheck", action="store_true",
                    help="with --resume: re-test the survivors (and untested mutants) of the last run "
                         "against the current tests")
    ap.add_argument("--no-diffs", action="store_true", help="list survivors without their diffs")
    ap.add_argument("--suite", choices=["core", *SUITES], default="core",
                    help="core (default: pyproject.toml's [tool.mutmut]), edge (staging and "
                         "verdict with the FMU-free tests) or outside (the FMI adapter, validate, "
                         "calibration, uncertainty, braking, operating points, parameter sets, "
                         "units, SSP with tests/test_outside_*.py); give each its own --stage")
    ap.add_argument("--only", nargs="+", metavar="PATH",
                    help="mutate only these of pyproject.toml's only_mutate paths (stage paths, "
                         "e.g. discbrake7dof/stepper.py; default: all of them)")
    ap.add_argument("--tests", nargs="+", metavar="FILE",
                    help="run these test files instead of the suite's (its -m/-k selection kept; "
                         "checkout paths, e.g. tests/test_design_engine.py)")
    args = ap.parse_args(argv)
    allowed = SUITES[args.suite]["only_mutate"] if args.suite in SUITES else only_mutate()
    unknown = [p for p in args.only or () if p not in allowed]
    if unknown:
        ap.error(f"--only: {', '.join(unknown)} not in the suite's only_mutate {allowed}")
    missing = [f for f in args.tests or () if not (ROOT / f).is_file()]
    if missing:
        ap.error(f"--tests: no such test file {', '.join(missing)} (paths from the checkout's root)")
    ok = True
    if not args.report_only:
        names = ()
        if args.resume and (args.stage / "mutants").is_dir():
            stale = stale_sources(args.stage)
            if stale:
                print(f"--resume: the checkout's sources changed since {args.stage} was staged "
                      f"({', '.join(stale[:5])}{' ...' if len(stale) > 5 else ''}): its mutants "
                      "are of the old code, and the new tests may fail on it; stage again "
                      "(without --resume)", file=sys.stderr)
                return 2
            refresh_tests(args.stage)
            write_config(args.stage, args.only, args.suite, args.tests)
            if args.recheck:
                status = results(args.stage)
                names = sorted(n for n, st in status.items() if st in SURVIVED | {"not checked", "no tests"})
                # modules without results yet (never generated, or dropped after a kill)
                done = {module_of(n) for n in status}
                for path in tomllib.loads((args.stage / "pyproject.toml").read_text())["tool"]["mutmut"]["only_mutate"]:
                    module = path[: -len(".py")].replace("/", ".")
                    if module not in done:
                        names.append(module + ".*")
                print(f"re-testing {len(names)} survivors / unchecked mutants (patterns)")
        else:
            stage(args.stage, args.only, args.suite, args.tests)
        ok = run_mutmut(args.stage, args.max_children, args.timeout, names)
    report(args.stage, show_diffs=not args.no_diffs)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
