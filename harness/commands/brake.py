"""``discbrake brake``: the brake in force, printed and written as a parameter set to edit.

    discbrake brake                                   # the paper's brake
    discbrake brake --fmu my-build.fmu                # the brake a build carries
    discbrake brake --parameters MY.ssv --set k2=8e5  # a brake of your own, checked

Resolves the brake exactly as every other verb does (the --fmu build's start values, else the
paper's; then --parameters, then --set), checks it as a whole (docs/cli.md, "The brake checked
as a whole") and prints every parameter with its unit, the paper's value and where the value
came from. Writes brake.ssv (an SSP 1.0 parameter set: edit it, pass it back with
--parameters, or bake it with ``python build_fmu.py --parameters brake.ssv --output X.fmu``)
and brake.json (the same with the sources) to artifacts/brake/ (or --output-dir).
"""
from __future__ import annotations

from harness import options
from harness.presentation.staging import final_path


def register(sub):
    p = sub.add_parser("brake", help="the brake in force (defaults, an FMU's start values, an "
                                     ".ssv, --set): printed with each value's source, written "
                                     "as an .ssv to edit",
                       description=__doc__.split("\n\n")[0],
                       parents=[options.COMMON, options.OUTPUT, options.BRAKE_FMU,
                                options.PARAMETERS],
                       epilog="Exit codes: 0 done; 2 unusable input (an implausible brake, an "
                              "unknown parameter, a file that is not a parameter set or FMU); 3 "
                              "internal error.")
    p.set_defaults(func=_main, settings_apply={
        "max_step": "written to the parameter set for the verbs that run the FMU",
        "start_at_equilibrium": "written to the parameter set for the verbs that run the FMU"})


def table_lines(brake) -> list[str]:
    """One line per parameter: name, value and unit, the paper's value, the source, meaning."""
    from discbrake7dof import interface
    from discbrake7dof.physics import DEFAULT as PAPER

    rows = [("parameter", "value", "unit", "paper", "source", "meaning")]
    for name, value in brake.values(settings=False).items():
        unit, _, meaning = interface.PARAMETERS[name]
        paper = getattr(PAPER, name)
        rows.append((name, f"{value:.8g}", unit, "" if paper == value else f"{paper:.8g}",
                     brake.sources.get(name, "paper"), meaning.split(": ", 1)[-1]))
    for name, value in brake.settings.items():
        unit = interface.SETTINGS[name][1] or "1"
        text = ("true" if value else "false") if isinstance(value, bool) else f"{value:.8g}"
        rows.append((name, text, unit, "", brake.setting_sources.get(name, ""), "FMU setting"))
    widths = [max(len(r[k]) for r in rows) for k in range(5)]
    return ["  ".join(c.ljust(w) for c, w in zip(r[:5], widths)) + "  " + r[5] for r in rows]


def _main(args) -> int:
    from harness.parameter_sets import write_ssv
    from harness.presentation.design_files import write_json

    brake = options.brake(args)
    out = options.output_dir(args, "brake")
    for line in table_lines(brake):
        print(line)
    description = brake.headline().removeprefix("brake: ")
    ssv = write_ssv(brake.values(), out / "brake.ssv", name="DiscBrake7DOF",
                    description=description[:500])
    js = write_json(brake.record(), out / "brake.json")
    print(f"wrote {final_path(ssv)} and {final_path(js)}")
    return 0
