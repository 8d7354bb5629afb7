"""The options verbs share, declared once: parent parsers, argparse types with units.

A verb picks the groups it needs::

    p = sub.add_parser("history", parents=[options.COMMON, options.OUTPUT, options.FMU,
                                           options.PARAMETERS, options.POINT, options.span()])

and reads them back with the helpers below (``fmu_path(args)``, ``output_dir(args, ...)``,
``operating_point(args)``, ``grid(args)``, ``overrides(args)``), so every verb finds its
FMU, names its output folder, converts units and runs workers the same way.

Units are converted here, at the edge: ``--pressure`` and ``--pressures`` are MPa,
``--force(s)`` N, ``--rpm``/``--speeds`` rpm, ``--speed-kmh``/``--speeds-kmh`` km/h
(with ``--rolling-radius`` m). Grids are comma lists (``300,500,1000``), ranges
``start:stop:num`` (``0:300:7``, inclusive, like numpy.linspace) or a mix of both.
"""
from __future__ import annotations

import argparse
import math
import re
from pathlib import Path

from harness import units
from harness.errors import UsageError
from harness.paper import ROLLING_RADIUS
from harness.limits import DEFAULT_MAX_ROWS



# --------------------------------------------------------------------------- argparse types

def number(text: str, what: str = "value", unit: str = "", minimum: float | None = None,
           strict: bool = False) -> float:
    """A finite float from text, checked against a minimum; argparse error otherwise."""
    u = f" {unit}" if unit else ""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number ({what} in{u or ' SI'})") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number ({what}{u})")
    if minimum is not None and (v <= minimum if strict else v < minimum):
        op = ">" if strict else ">="
        raise argparse.ArgumentTypeError(f"{what} must be {op} {minimum:g}{u}, got {text}")
    return v


def quantity(what: str, unit: str, minimum: float | None = None, strict: bool = False):
    """argparse type: one number in `unit` (kept in that unit; converted by the helpers)."""
    def parse(text):
        return number(text, what, unit, minimum, strict)
    parse.__name__ = what
    return parse


def whole_number(what: str, minimum: int = 1):
    """argparse type: a whole number >= minimum."""
    def parse(text):
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{what} must be a whole number, got {text!r}") from None
        if v < minimum:
            raise argparse.ArgumentTypeError(f"{what} must be >= {minimum}, got {v}")
        return v
    parse.__name__ = what
    return parse


def positive_int(what: str):
    """argparse type: a whole number >= 1."""
    return whole_number(what, 1)


_RANGE = re.compile(r"^\s*([^:]+):([^:]+):([^:]+)\s*$")


def parse_values(text: str, what: str, unit: str, minimum: float | None = 0.0,
                 example: str = "") -> list[float]:
    """Numbers from 'a,b,c', 'start:stop:num' (inclusive) or a mix ('0:100:5,150')."""
    parts = [s for s in re.split(r"[,\s]+", text.strip()) if s]
    if not parts:
        hint = f", e.g. {example}" if example else ""
        raise argparse.ArgumentTypeError(f"empty list: give at least one {what} in {unit}{hint}")
    values: list[float] = []
    for part in parts:
        m = _RANGE.match(part)
        if m:
            a = number(m.group(1), what, unit)
            b = number(m.group(2), what, unit)
            try:
                n = int(m.group(3))
            except ValueError:
                raise argparse.ArgumentTypeError(
                    f"range {part!r}: the count {m.group(3)!r} must be a whole number "
                    "(start:stop:num)") from None
            if n < 1:
                raise argparse.ArgumentTypeError(f"range {part!r}: num must be >= 1")
            values += [a] if n == 1 else [a + (b - a) * i / (n - 1) for i in range(n)]
        else:
            values.append(number(part, what, unit))
    if minimum is not None:
        bad = [v for v in values if v < minimum]
        if bad:
            raise argparse.ArgumentTypeError(f"{what} {bad[0]:g} {unit} is below {minimum:g} {unit}")
    return values


def values_type(what: str, unit: str, minimum: float | None = 0.0, example: str = ""):
    """argparse type for a grid: comma list and/or start:stop:num ranges in `unit`."""
    def parse(text):
        return parse_values(text, what, unit, minimum, example)
    parse.__name__ = f"{what} list"
    return parse


def _setting(text: str) -> tuple[str, float | str]:
    """NAME=VALUE of --set: a number for a physics parameter; an FMU setting keeps its text
    (a Boolean is 0/1 or true/false: harness.brake.parse_setting reads it by its type)."""
    from harness.brake import SETTING_TYPES

    name, sep, value = text.partition("=")
    if not sep or not name.strip():
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE, got {text!r}")
    if name.strip() in SETTING_TYPES:
        return name.strip(), value.strip()
    return name.strip(), number(value.strip(), name.strip())


# --------------------------------------------------------------------------- FMU settings

#: a verb's ``settings_apply`` (set_defaults): the FMU settings it honours, with how; a setting
#: given through --set/--parameters that the verb does not list is refused with the reason
#: (harness.brake.check_settings), never dropped
ALL_SETTINGS = {"max_step": "the FMU's longest internal substep",
                "start_at_equilibrium": "the FMU runs start at the sliding equilibrium (eq. 9)"}
MAX_STEP_ONLY = {"max_step": ALL_SETTINGS["max_step"]}


class SettingsWhen:
    """A verb's ``settings_apply`` that depends on its arguments: `applies` when the option
    `flag` has `value` (the verb runs the FMU: stability --time-domain, countermeasure without
    --no-fmu), else `otherwise` (default none); a setting given that does not apply is refused,
    not dropped, with `why` as the reason where given. Picklable."""

    def __init__(self, flag: str, value, applies: dict = MAX_STEP_ONLY, otherwise: dict | None = None,
                 why: str = ""):
        self.flag, self.value, self.applies = flag, value, dict(applies)
        self.otherwise, self.why = dict(otherwise or {}), why

    def holds(self, args) -> bool:
        return getattr(args, self.flag, None) == self.value

    def __call__(self, args) -> dict:
        return dict(self.applies if self.holds(args) else self.otherwise)


#: the settings of a verb that runs the FMU's Co-Simulation or (--interface me) its Model
#: Exchange, where the host's integrator takes the steps and max_step has no part
def settings_by_interface(cs: dict) -> SettingsWhen:
    me = {n: v for n, v in cs.items() if n != "max_step"}
    return SettingsWhen("interface", "me", me, otherwise=cs,
                        why="with --interface me the host's integrator (fmpy's CVode) takes the "
                            "steps: the FMU's internal substep max_step has no part in them")


def settings_apply(args) -> dict:
    """{setting: how it applies} for the verb and arguments of args (set_defaults'
    settings_apply, a dict or a SettingsWhen)."""
    applies = getattr(args, "settings_apply", None) or {}
    return applies(args) if callable(applies) else dict(applies)


def settings_refused_why(args) -> str:
    """The reason a SettingsWhen gives for the settings it does not let apply ("": none)."""
    return getattr(getattr(args, "settings_apply", None), "why", "") or ""


# --------------------------------------------------------------------------- parent parsers

def _parent() -> argparse.ArgumentParser:
    return argparse.ArgumentParser(add_help=False)


COMMON = _parent()
_g = COMMON.add_argument_group("common options")
_g.add_argument("--no-progress", action="store_true", help="no progress bars")
_g.add_argument("--debug", action="store_true", help="show the traceback of an internal error")
_g.add_argument("--allow-implausible", action="store_true",
                help="run values outside the plausible ranges of a disc brake (harness.units."
                     "PLAUSIBLE: pressures to 25 MPa, forces to 50 kN, speeds to 3000 rpm, mu to "
                     "1.5, each parameter) instead of refusing them as a likely unit slip")

def given_path(option: str):
    """argparse type of a path option: the text as given, refused when empty (an empty
    --output-dir or --fmu would otherwise read as not given: the default folder or build)."""
    def parse(text: str) -> str:
        if not text.strip():
            raise argparse.ArgumentTypeError(f"{option} needs a path, got an empty one")
        return text
    return parse


OUTPUT = _parent()
OUTPUT.add_argument("--output-dir", metavar="DIR", default=None, type=given_path("--output-dir"),
                    help="folder for this verb's files (default: artifacts/<verb>/ in the current "
                         "folder); created if its parent exists")

FMU = _parent()
FMU.add_argument("--fmu", metavar="PATH", default=None, type=given_path("--fmu"),
                 help="the FMU to run; it must exist. Without --fmu the default build "
                      "artifacts/DiscBrake7DOF.fmu is used, built first if it is missing")

#: --interface of a verb that runs the brake FMU through fmpy (validate, history)
INTERFACE = _parent()
INTERFACE.add_argument("--interface", choices=("cs", "me"), default="cs",
                       help="the FMI interface to run: cs, Co-Simulation (default; the FMU steps "
                            "itself), or me, Model Exchange (fmpy's CVode integrates the native "
                            "twin, FMI 2.0 or 3.0 build; without --fmu the default twin "
                            "artifacts/DiscBrake7DOF-native.fmu, built first if missing). docs/hosting.md")


def interface_fmu_path(args) -> Path:
    """fmu_path for a verb with --interface: with --interface me and no --fmu, the default
    native twin (the pythonfmu build has no Model Exchange)."""
    if getattr(args, "interface", "cs") == "me" and not getattr(args, "fmu", None):
        from harness import paths
        from harness.building.native_build import ensure_native

        return fmu_path(args, default=paths.DEFAULT_NATIVE_FMU, ensure=ensure_native)
    return fmu_path(args)


#: --fmu of a verb that only analyses a brake (modes, sensitivity, calibrate, fit-friction): the
#: build's brake is read from its start values; nothing is run
BRAKE_FMU = _parent()
BRAKE_FMU.add_argument("--fmu", metavar="PATH", default=None, type=given_path("--fmu"),
                       help="a build whose brake this verb analyses (the start values of its "
                            "modelDescription: a build with a baked parameter set is that brake); "
                            "it must exist; --parameters and --set apply on top. Default: the "
                            "paper's brake")

PARAMETERS = _parent()
_g = PARAMETERS.add_argument_group("brake parameters")
_g.add_argument("--set", dest="overrides", action="append", type=_setting, default=[],
                metavar="NAME=VALUE", help="FMU parameter value in SI (repeatable), e.g. "
                                           "--set k2=787500; wins over --parameters")
_g.add_argument("--parameters", metavar="FILE.ssv", default=None, type=given_path("--parameters"),
                help="an SSP 1.0 parameter set (.ssv) with the brake's parameter values")

WORKERS = _parent()
_g = WORKERS.add_argument_group("parallel runs")
_g.add_argument("--workers", type=positive_int("--workers"), default=None,
                help="worker processes (default: all cores)")
_g.add_argument("--scheduler", default=None,
                help="engine: processes (default), serial, dask-local:N, an integer N (local "
                     "Dask cluster) or tcp://host:port (needs the 'dask' extra)")

_SPEED_HELP = "disc speed [rpm]"
POINT = _parent()
_g = POINT.add_argument_group("operating point (SI inside; give one of each pair)")
_x = _g.add_mutually_exclusive_group()
_x.add_argument("--force", type=quantity("--force", "N", 0.0), metavar="N",
                help="clamp force on each lining [N]")
_x.add_argument("--pressure", type=quantity("--pressure", "MPa", 0.0), metavar="MPa",
                help="brake line pressure [MPa]; F = p * A_piston")
_x = _g.add_mutually_exclusive_group()
_x.add_argument("--rpm", type=quantity("--rpm", "rpm"), metavar="RPM", help=_SPEED_HELP)
_x.add_argument("--speed-kmh", type=quantity("--speed-kmh", "km/h"), metavar="KMH",
                help="vehicle speed [km/h] (with --rolling-radius)")

GRID = _parent()
_g = GRID.add_argument_group("grid (comma lists or start:stop:num ranges)")
_x = _g.add_mutually_exclusive_group()
_x.add_argument("--forces", type=values_type("force", "N", 0.0, "--forces 300,500,1000"),
                metavar="LIST", help="clamp forces [N] (default: the paper's Table 3)")
_x.add_argument("--pressures", type=values_type("pressure", "MPa", 0.0, "--pressures 0.5:4:8"),
                metavar="LIST", help="line pressures [MPa]; F = p * A_piston")
_x = _g.add_mutually_exclusive_group()
_x.add_argument("--speeds", type=values_type("speed", "rpm", None, "--speeds 15,150"),
                metavar="LIST", help="disc speeds [rpm] (default: the paper's Table 3); "
                                     "negative: reverse rotation")
_x.add_argument("--speeds-kmh", type=values_type("speed", "km/h", None, "--speeds-kmh 3,10,30"),
                metavar="LIST", help="vehicle speeds [km/h] (with --rolling-radius)")

RADIUS = _parent()
RADIUS.add_argument("--rolling-radius", type=quantity("--rolling-radius", "m", 0.0, strict=True),
                    default=ROLLING_RADIUS, metavar="M",
                    help=f"tyre rolling radius [m] for km/h (default {ROLLING_RADIUS})")


def brake_pressure(parser, default_pa: float) -> None:
    """--pressure MPa with a default for verbs that brake at one pressure (stop, drag)."""
    parser.add_argument("--pressure", type=quantity("--pressure", "MPa", 0.0, True),
                        default=units.mpa_from_pa(default_pa), metavar="MPa",
                        help=f"brake line pressure [MPa] (default {units.mpa_from_pa(default_pa):g})")


def span(stop_time: float | None = 3.0, output_interval: float = 1e-4) -> argparse.ArgumentParser:
    """Run length, communication step and the row limit (defaults per verb)."""
    p = _parent()
    g = p.add_argument_group("run length")
    g.add_argument("--stop-time", type=quantity("--stop-time", "s", 0.0, strict=True),
                   default=stop_time, metavar="S",
                   help="end of each run [s]" + (f" (default {stop_time:g})" if stop_time else ""))
    g.add_argument("--output-interval", type=quantity("--output-interval", "s", 0.0, strict=True),
                   default=output_interval, metavar="S",
                   help=f"communication step = output interval [s] (default {output_interval:g})")
    g.add_argument("--max-rows", type=positive_int("--max-rows"), default=DEFAULT_MAX_ROWS,
                   metavar="N", help="refuse a run that records more time points than this "
                                     f"(default {DEFAULT_MAX_ROWS:.0e})")
    return p


# --------------------------------------------------------------------------- reading them back

def fmu_path(args, build: bool = True, option: str = "fmu", default: Path | None = None,
             ensure=None) -> Path:
    """The FMU a verb runs: an explicit --fmu must exist (else UsageError, nothing built or
    created); without --fmu the default build, built first if missing (when `build`).

    option/default/ensure name another FMU option (the vehicle FMU: --vehicle-fmu, its
    default path and its ensure-built function)."""
    path = _fmu_path(args, build, option, default, ensure)
    if Path(path).is_file():
        record_fmu(args, path)
    return path


def record_fmu(args, path) -> None:
    """Record a build this run ran for its result's manifest (harness.cli.run_record), at its
    final path when it was written inside the result folder (staging.final_path); once each."""
    from harness.presentation.staging import final_path

    try:
        used = args.__dict__.setdefault("_fmus_used", [])
    except AttributeError:  # not an argparse.Namespace
        return
    if str(final_path(path)) not in used:
        used.append(str(final_path(path)))


def _fmu_path(args, build, option, default, ensure) -> Path:
    from harness import paths

    flag = "--" + option.replace("_", "-")
    default = paths.DEFAULT_FMU if default is None else default
    if getattr(args, option, None):
        path = Path(getattr(args, option))
        if not path.is_file():
            what = "is a folder, not an FMU file" if path.is_dir() else "does not exist"
            raise UsageError(f"{flag} {path}: {what} (an FMU given by name is never built; omit "
                             f"{flag} to use the default build {default})")
        from harness.simulation.fmu import check_is_fmu

        return check_is_fmu(path, flag)
    if not build:
        return default
    if ensure is None:
        from harness.building.pythonfmu import ensure_fmu as ensure
    return ensure(default)


def unwritable(path, create_parents: bool = False) -> str | None:
    """Why the file or folder `path` cannot be written where it is named, or None; nothing is
    created. Its parent must be a folder (create_parents: its nearest existing ancestor, the
    folders between are made by the writer), which this user can write into: os.access, the
    file system's read-only flag, and an unnamed O_TMPFILE (Linux: it has no name and is gone
    when closed) for the cases os.access cannot see (root on /sys: access says yes, every
    mkdir fails). The reason names the component that is a file, if one is."""
    import errno
    import os

    path = Path(path)
    parent = path.parent
    nearest = parent
    while not nearest.exists() and nearest != nearest.parent:
        nearest = nearest.parent
    if nearest.exists() and not nearest.is_dir():
        return f"{nearest} is a file, not a folder"
    if nearest != parent and not create_parents:
        return f"its parent folder {parent} does not exist (nothing was created)"
    folder = nearest
    try:
        read_only = bool(os.statvfs(folder).f_flag & os.ST_RDONLY)
    except (OSError, AttributeError):
        read_only = False
    if read_only:
        return f"the folder {folder} is on a read-only file system"
    if not os.access(folder, os.W_OK | os.X_OK):
        return f"the folder {folder} is not writable by this user (permission denied)"
    tmpfile = getattr(os, "O_TMPFILE", None)
    if tmpfile is None:
        return None
    try:
        os.close(os.open(folder, tmpfile | os.O_WRONLY, 0o600))
    except PermissionError:
        return f"the folder {folder} is not writable by this user (permission denied)"
    except OSError as exc:
        if exc.errno == errno.EROFS:
            return f"the folder {folder} is on a read-only file system"
        try:  # O_TMPFILE not supported here: a file system with no blocks and no inodes
            st = os.statvfs(folder)  # holds no files (/sys, /proc)
        except OSError:
            return None
        if st.f_blocks == 0 and st.f_files == 0:
            return (f"the folder {folder} can hold no files (a kernel pseudo file system such "
                    "as /sys or /proc)")
    return None


def result_path(args, default_name: str) -> Path:
    """Where this run's results go, checked and not created: --output-dir D (UsageError if it
    is a file, its parent is not a folder, or that parent is not writable: before any work)
    or artifacts/<default_name>/."""
    from harness import paths

    if getattr(args, "output_dir", None):
        out = Path(args.output_dir)
        if out.exists() and not out.is_dir():
            raise UsageError(f"--output-dir {out} is a file, not a folder")
        why = unwritable(out)
        if why:
            raise UsageError(f"--output-dir {out}: {why}")
        return out
    return paths.ARTIFACTS / default_name


def output_dir(args, default_name: str) -> Path:
    """The folder this run writes into: a staging folder for --output-dir D (created if its
    parent exists) or artifacts/<default_name>/, moved into place by the command line when
    the verb has returned, removed when it failed or was interrupted (a result folder is
    whole or absent: harness.presentation.staging). Messages name the final paths
    (staging.final_path)."""
    from harness import paths
    from harness.presentation import staging

    out = result_path(args, default_name)
    if not getattr(args, "output_dir", None):
        why = unwritable(paths.ARTIFACTS, create_parents=True) if not paths.ARTIFACTS.is_dir() \
            else unwritable(paths.ARTIFACTS / default_name)
        if why:
            raise UsageError(f"the default output folder {paths.ARTIFACTS}: {why} (give "
                             "--output-dir DIR, or run from a folder you can write)")
        paths.ensure_dir(paths.ARTIFACTS)
    if not hasattr(args, "_stages"):
        args._stages = []
    return staging.stage_into(args._stages, out)


def brake(args):
    """The run's brake (harness.brake.Brake), resolved once at the edge from the --fmu build,
    --parameters and --set (and a verb's --covariance fit), checked as a whole; every layer
    below receives it (or its parameters)."""
    from harness.brake import resolve

    return resolve(args)


def overrides(args) -> dict:
    """{name: value} the user's layers gave above the base brake (--parameters FILE.ssv, then
    --set NAME=VALUE, which wins): physics values as floats, FMU settings typed (a Boolean
    start_at_equilibrium is a bool). What a host applies on top of a build's start values."""
    return dict(brake(args).given)


#: option dest -> (quantity, unit, option) of the values the plausibility check reads back
_CHECKED = {"pressure": ("pressure", "MPa", "--pressure"), "pressures": ("pressure", "MPa", "--pressures"),
            "force": ("force", "N", "--force"), "forces": ("force", "N", "--forces"),
            "rpm": ("speed", "rpm", "--rpm"), "speeds": ("speed", "rpm", "--speeds"),
            "speed_kmh": ("vehicle_speed", "km/h", "--speed-kmh"),
            "speeds_kmh": ("vehicle_speed", "km/h", "--speeds-kmh"),
            "rolling_radius": ("rolling_radius", "m", "--rolling-radius")}


def check_plausible(args) -> None:
    """UsageError naming the first load or speed option whose value is outside the plausible
    range of harness.units.PLAUSIBLE (a unit slip: Pa typed where MPa is meant), unless
    --allow-implausible. Run by the command line before the verb."""
    if getattr(args, "allow_implausible", False):
        return
    for dest, (quantity, unit, option) in _CHECKED.items():
        value = getattr(args, dest, None)
        if value is None:
            continue
        for v in (value if isinstance(value, list) else [value]):
            units.check_value(quantity, v, unit, option, f"give {option} in {unit}")
    from harness.brake import SETTING_TYPES

    for name, value in getattr(args, "overrides", None) or ():
        if name not in SETTING_TYPES:
            units.check_parameter(name, value, f"--set {name}")


def brake_parameters(args):
    """physics.Parameters of this run: brake(args).parameters."""
    return brake(args).parameters


def fmu_settings(args) -> dict:
    """The FMU settings (start_at_equilibrium, max_step) the user gave, typed and checked
    against the verb (brake(args).settings)."""
    return dict(brake(args).settings)


def operating_point(args, required: bool = True):
    """OperatingPoint from --force/--pressure and --rpm/--speed-kmh on the brake of
    brake_parameters(args) (with the FMU settings of --set/--parameters); None when neither
    pair is given and not required."""
    from harness.operating_point import OperatingPoint

    f_given = args.force is not None or args.pressure is not None
    s_given = args.rpm is not None or getattr(args, "speed_kmh", None) is not None
    if not f_given and not s_given and not required:
        return None
    if not f_given:
        raise UsageError("give the load with --force N or --pressure MPa")
    if not s_given:
        raise UsageError("give the disc speed with --rpm or --speed-kmh")
    return OperatingPoint.of(F=args.force, pressure_mpa=args.pressure, rpm=args.rpm,
                             speed_kmh=getattr(args, "speed_kmh", None),
                             rolling_radius=getattr(args, "rolling_radius", ROLLING_RADIUS),
                             overrides=fmu_settings(args), parameters=brake_parameters(args))


def grid(args, default_forces, default_speeds, p) -> tuple[list, list]:
    """(forces [N], speeds [rpm]) from the grid options on brake p, converting MPa and km/h."""
    if args.pressures is not None:
        forces = [units.force_from_pressure(units.pa_from_mpa(v), p) for v in args.pressures]
    elif args.forces is not None:
        forces = list(args.forces)
    else:
        forces = [float(f) for f in default_forces]
    if args.speeds_kmh is not None:
        speeds = [units.rpm_from_kmh(v, args.rolling_radius) for v in args.speeds_kmh]
    elif args.speeds is not None:
        speeds = list(args.speeds)
    else:
        speeds = [float(v) for v in default_speeds]
    return forces, speeds


def value_options(parser: argparse.ArgumentParser) -> set:
    """Option strings of a parser (and of every verb's sub-parser in it) that take one value
    (for join_negative_values)."""
    out = set()
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                out |= value_options(sub)
        elif action.option_strings and action.nargs is None:
            out |= {s for s in action.option_strings if s.startswith("--")}
    return out


def join_negative_values(argv: list[str], value_options: set[str]) -> list[str]:
    """['--speeds', '-50,50'] -> ['--speeds=-50,50'] for options that take a value.

    argparse reads a token that starts with '-' as an option unless it looks like one
    plain negative number, so '--speeds -50,50' would fail; joining keeps the common
    spelling working for every option that takes a value.
    """
    out: list[str] = []
    i = 0
    while i < len(argv):
        tok = argv[i]
        if (tok in value_options and i + 1 < len(argv)
                and re.match(r"^-(\d|\.\d)", argv[i + 1])):
            out.append(f"{tok}={argv[i + 1]}")
            i += 2
            continue
        out.append(tok)
        i += 1
    return out


def sweep_points(args, p, default_force: float, default_rpm: float) -> tuple[list, list]:
    """(forces [N], speeds [rpm]) of a verb that takes one point or a sweep: one of
    --force/--pressure or --forces/--pressures, one of --rpm/--speed-kmh or
    --speeds/--speeds-kmh (MPa and km/h converted with the brake p and --rolling-radius);
    the defaults where neither is given. UsageError if a single value and a list are both given."""
    radius = getattr(args, "rolling_radius", ROLLING_RADIUS)
    single_f = args.force is not None or args.pressure is not None
    single_v = args.rpm is not None or getattr(args, "speed_kmh", None) is not None
    if single_f and (args.forces is not None or args.pressures is not None):
        raise UsageError("give the load as one value (--force/--pressure) or as a sweep "
                         "(--forces/--pressures), not both")
    if single_v and (args.speeds is not None or args.speeds_kmh is not None):
        raise UsageError("give the speed as one value (--rpm/--speed-kmh) or as a sweep "
                         "(--speeds/--speeds-kmh), not both")
    forces, speeds = grid(args, [default_force], [default_rpm], p)
    if args.force is not None:
        forces = [float(args.force)]
    elif args.pressure is not None:
        forces = [units.force_from_pressure(units.pa_from_mpa(args.pressure), p)]
    if args.rpm is not None:
        speeds = [float(args.rpm)]
    elif getattr(args, "speed_kmh", None) is not None:
        speeds = [units.rpm_from_kmh(args.speed_kmh, radius)]
    return forces, speeds
