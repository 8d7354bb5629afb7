"""``discbrake uncertainty``: probability of instability under the Stribeck fit's standard errors.

Writes to the output folder (default artifacts/uncertainty/; CSV headers name[unit]):
  probability.csv       per (speed, force) cell: unstable samples, P, Wilson interval,
                        nominal and paper Table 3 counts, histogram of unstable-eigenvalue counts
  critical_force.csv    per speed: deterministic F_crit, Monte Carlo spread, sensitivities
  confirmation.csv      (with --confirm N) the time-domain runs against the linear verdict
  probability_map.png   P map with the P = 0.5 contour, the deterministic boundary and the
                        paper's Table 3 boundary
"""
from __future__ import annotations

import time

from discbrake7dof.physics import FIT_STANDARD_ERROR

from harness import options
from harness.presentation.staging import final_path
from harness.paper import NOT_COMPARED, PAPER_FORCES, PAPER_SPEEDS, paper_count
from harness.errors import UsageError
from harness.limits import DEFAULT_MAX_MEMORY_GIB


def register(sub):
    p = sub.add_parser("uncertainty",
                       help="Monte Carlo probability of instability from the Stribeck fit's errors",
                       description=__doc__.split("\n\n")[0],
                       parents=[options.COMMON, options.OUTPUT, options.FMU, options.PARAMETERS,
                                options.GRID, options.RADIUS, options.WORKERS])
    p.add_argument("--samples", type=options.positive_int("--samples"), default=2000,
                   help="Monte Carlo samples (default 2000)")
    p.add_argument("--seed", type=seed_type("--seed"), default=0,
                   help="random seed, a whole number >= 0 (default 0)")
    p.add_argument("--vary", default=",".join(FIT_STANDARD_ERROR),
                   help="comma list of fit parameters to vary (default mu_c,delta_mu,omega_s)")
    p.add_argument("--spread", action="append", default=None, metavar="[NAME=]VALUE[se|abs|rpm]",
                   help="standard deviation: a multiple of the fit's standard error (default 1, "
                        "unit se), an absolute SI value (abs) or rpm for omega_s; repeatable, "
                        "e.g. --spread 2 --spread omega_s=15rpm")
    p.add_argument("--covariance", metavar="friction_fit.json", default=None,
                   type=options.given_path("--covariance"),
                   help="sample mu_c, delta_mu, omega_s from this fit's full covariance "
                        "(correlated; what discbrake fit-friction writes), centred on every "
                        "value the fit records, its exponent delta included (--set/--parameters "
                        "win); default: Table 1's "
                        "independent standard errors")
    p.add_argument("--confidence", type=float, default=0.95,
                   help="confidence level of the Wilson intervals (default 0.95)")
    p.add_argument("--confirm", type=int, default=0, metavar="N",
                   help="run N distinct sampled (parameter set, cell) pairs through the FMU "
                        "in the time domain and compare with the linear verdict (default 0; "
                        "at most --samples x cells, else exit 2)")
    p.add_argument("--stop-time", type=options.quantity("--stop-time", "s", 0.0, True), default=2.0,
                   metavar="S", help="length of each confirmation run [s] (default 2)")
    p.add_argument("--chunk-size", type=options.positive_int("--chunk-size"), default=2000,
                   help="samples per work chunk (default 2000: a few seconds of eigenvalues, "
                        "enough to pay for starting a spawn process pool)")
    p.add_argument("--max-memory", type=options.quantity("--max-memory", "GiB", 0.0, True),
                   default=DEFAULT_MAX_MEMORY_GIB, metavar="GIB",
                   help="refuse a Monte Carlo that would hold more memory than this "
                        f"(default {DEFAULT_MAX_MEMORY_GIB:g} GiB: about 8e6 samples on the "
                        "paper's 8 speeds)")
    p.add_argument("--no-plot", action="store_true", help="skip the PNG")
    p.set_defaults(func=_main)


def seed_type(what: str):
    """argparse type of a random seed: a whole number >= 0 (numpy's Generator takes no
    negative seed: '--seed -1' is refused here, exit 2, not a ValueError deep inside)."""
    return options.whole_number(what, 0)


def _vary(text: str):
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    if not names:
        raise UsageError("--vary is empty: give one or more of " + ", ".join(FIT_STANDARD_ERROR))
    return names


def _main(args) -> int:
    import numpy as np

    from harness.analysis import uncertainty as unc
    from harness.presentation import tables, uncertainty_plots

    if args.confirm < 0:
        raise UsageError(f"--confirm must be >= 0, got {args.confirm}")
    covariance = None
    if args.covariance:
        if args.spread:
            raise UsageError("--spread and --covariance both give the spread: use one")
        fitted, covariance, _ = unc.read_covariance(args.covariance)
    # the brake: the --fmu build's (or the paper's), the fit's values, --parameters, --set
    base = options.brake_parameters(args)
    forces, speeds = options.grid(args, PAPER_FORCES, PAPER_SPEEDS, base)
    forces, speeds = np.asarray(forces, dtype=float), np.asarray(speeds, dtype=float)
    vary = _vary(args.vary)
    if args.confirm:  # every (sample, cell) pair is run at most once: refused before any work
        unc.check_confirmation_count(args.confirm, args.samples, len(forces), len(speeds))
    spread_units: dict = {}
    sd = unc.parse_spread(args.spread, vary, units_out=spread_units)
    spread_note = "" if covariance is not None else unc.paper_spread_note(base, spread_units)
    from harness.simulation import engine

    engine.check_scheduler(args.scheduler)
    # a run too large to hold is refused before it starts (not grown until the machine
    # runs out of memory, deaf to signals inside one long numpy call)
    unc.check_memory(args.samples, len(speeds), len(forces), args.chunk_size,
                     unc.concurrent_workers(args.scheduler, args.workers), args.max_memory)
    fmu = options.fmu_path(args) if args.confirm else None
    if args.confirm:  # before the Monte Carlo: a run too short to judge is refused first
        from harness.analysis import verdict

        verdict.check_span(args.stop_time, verdict.CONFIRM_OUTPUT_INTERVAL)
    out = options.output_dir(args, "uncertainty")
    t0 = time.perf_counter()
    with engine.session(args.scheduler, workers=args.workers) as sched:
        res = unc.monte_carlo(args.samples, args.seed, vary=vary, spread=sd, forces=forces,
                              speeds=speeds, confidence=args.confidence, base=base,
                              scheduler=sched,
                              workers=args.workers, chunk_size=args.chunk_size,
                              progress=not args.no_progress, covariance=covariance,
                              max_memory=args.max_memory)
        t_mc = time.perf_counter() - t0
        sens = unc.sensitivities(speeds, base)
        confirmation = []
        if args.confirm:
            settings = unc.ConfirmSettings(fmu_path=str(fmu), stop_time=args.stop_time)
            items = unc.confirmation_items(res, args.confirm)
            confirmation = unc.confirm(items, settings, scheduler=sched, workers=args.workers,
                                       progress=not args.no_progress)
            res.confirmation = confirmation
    tables.write_probability_csv(res, out / "probability.csv")
    tables.write_critical_csv(res, sens, out / "critical_force.csv")
    if confirmation:
        tables.write_confirmation_csv(confirmation, out / "confirmation.csv")
    if not args.no_plot:
        uncertainty_plots.plot_probability_map(res, out / "probability_map.png")
    print_summary(res, sens, confirmation, t_mc)
    if spread_note:
        print(f"note: {spread_note}")
    print(f"wrote {final_path(out)}")
    return 0


# --------------------------------------------------------------------------- output

def print_summary(res, sens, confirmation, t_mc):
    import math

    from harness.analysis import uncertainty as unc
    from harness.analysis.braking import critical_force_words

    n = res.samples.n
    sd_txt = ", ".join(f"{k}: sd {v:.4g}" + (f" rad/s = {v / unc.RPM:.4g} rpm"
                                             if k == "omega_s" else "")
                       for k, v in res.samples.sd.items())
    print(f"{n} samples, seed {res.samples.seed} ({sd_txt}); "
          f"{len(res.speeds)} x {len(res.forces)} cells in {t_mc:.2f} s")
    ci = f"{100 * res.confidence:g}%"
    print(f"cells with 0 < P < 1 (P [{ci} Wilson interval]):")
    any_mid = False
    for i, v in enumerate(res.speeds):
        for j, F in enumerate(res.forces):
            k = res.k_unstable[i, j]
            if 0 < k < n:
                any_mid = True
                print(f"  {v:6g} rpm {F:7g} N  P = {res.probability[i, j]:.4f} "
                      f"[{res.lower[i, j]:.4f}, {res.upper[i, j]:.4f}]  nominal "
                      f"{res.nominal_count[i, j]} unstable eigenvalues")
    if not any_mid:
        print("  none")
    diff = [(i, j) for i, v in enumerate(res.speeds) for j, F in enumerate(res.forces)
            if res.paper_count(i, j) not in (None, res.nominal_count[i, j])]
    if not res.paper_comparable and any(paper_count(F, v) is not None for v in res.speeds
                                        for F in res.forces):
        print(NOT_COMPARED)
    if diff:
        print("Table 3 cells where the nominal model differs from the paper "
              "(P = share of samples with the paper's count):")
        for i, j in diff:
            print(f"  {res.speeds[i]:6g} rpm {res.forces[j]:7g} N  paper "
                  f"{paper_count(res.forces[j], res.speeds[i])}, nominal "
                  f"{res.nominal_count[i, j]}, P = {res.p_matches_paper(i, j):.6g}")
    st = res.f_crit_stats()
    lin_sd = unc.linearized_sd(res, sens)
    print("critical clamp force [N]: nominal | MC mean, std, 5-95% | linearized std | "
          "dF_crit per standard error: " + ", ".join(s.name for s in sens))
    for i, v in enumerate(res.speeds):
        per = ", ".join(f"{s.per_standard_error[i]:+.2f}" for s in sens)
        if not (math.isfinite(res.deterministic[i]) and res.deterministic[i] > 0):
            print(f"  {v:6g} rpm  {critical_force_words(res.deterministic[i])}")
            continue
        print(f"  {v:6g} rpm  {res.deterministic[i]:8.2f} | {st['mean'][i]:8.2f} "
              f"{st['std'][i]:6.2f}  {st['q05'][i]:8.2f}-{st['q95'][i]:8.2f} | "
              f"{lin_sd[i]:6.2f} | {per}")
    if confirmation:
        agree = sum(r["agree"] for r in confirmation)
        print(f"time-domain confirmation: {agree} of {len(confirmation)} runs (distinct "
              "(sample, cell) pairs) agree with the linear verdict")
        for r in confirmation:
            if not r["agree"]:
                print(f"  differs: sample {r['sample']} at {r['rpm']:g} rpm {r['F']:g} N: "
                      f"linear growth {r['linear_growth']:+.4f} 1/s, envelope growth "
                      f"{r['td_growth']:+.4f} 1/s, sticks late {r['td_sticks_late']}")
