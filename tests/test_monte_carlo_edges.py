"""The Monte Carlo of ``uncertainty`` and ``countermeasure --probability`` at its edges (an
outside audit): the seed, a friction fit's fitted delta, the confirmation count, the size
of a run and the units of the CSV headers."""
from __future__ import annotations

import numpy as np
import pytest

from discbrake7dof.physics import DEFAULT
from harness.analysis import uncertainty as unc
from harness.cli import main
from harness.errors import UsageError


# --------------------------------------------------------------------------- --seed

@pytest.mark.parametrize("verb", [
    ["uncertainty", "--forces", "800", "--speeds", "150", "--samples", "5"],
    ["countermeasure", "--free", "c6", "--probability", "5%", "--samples", "5", "--no-fmu"],
])
def test_a_negative_seed_is_refused_at_the_edge(verb, tmp_path, capsys):
    """--seed -1 is exit 2 naming the option (it was exit 3, numpy's ValueError)."""
    rc = main(verb + ["--seed", "-1", "--output-dir", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert "--seed must be >= 0, got -1" in err and "internal error" not in err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("seed", [-1, 1.5, True])
def test_draw_samples_refuses_a_seed_that_is_not_a_whole_number_from_0(seed):
    with pytest.raises(UsageError, match="the seed must be a whole number >= 0"):
        unc.draw_samples(3, seed, unc.parse_spread(None), DEFAULT)


# --------------------------------------------------------------------------- --covariance

@pytest.fixture(scope="module")
def fit_with_delta(tmp_path_factory):
    """fit-friction's friction_fit.json of a mu-over-rpm CSV whose delta (1.3) is fitted."""
    import csv

    from harness.analysis import friction_fit as ff
    from discbrake7dof.physics import RPM

    d = tmp_path_factory.mktemp("fit")
    data = ff.sample_paper_curve(n=400, noise=0.004, seed=1, p=DEFAULT.with_values(delta=1.3))
    with open(d / "fric.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["rpm", "mu"])
        w.writerows((repr(float(v / RPM)), repr(float(m))) for v, m in zip(data.speed, data.mu))
    assert main(["fit-friction", str(d / "fric.csv"), "--output-dir", str(d / "ff")]) == 0
    import json

    record = json.loads((d / "ff" / "friction_fit.json").read_text())
    assert "delta" in record["free"] and abs(record["parameters"]["delta"] - 1.0) > 0.05
    return d / "ff" / "friction_fit.json", record["parameters"]


def test_uncertainty_is_centred_on_the_fitted_delta_too(fit_with_delta, tmp_path, capsys):
    """--covariance takes all four fitted values: the run is the one with --set delta=<fit>,
    not the one with the build's delta = 1 (which it silently was)."""
    path, fitted = fit_with_delta
    argv = ["uncertainty", "--forces", "800", "--speeds", "25,150", "--samples", "40",
            "--scheduler", "serial", "--no-plot", "--no-progress", "--covariance", str(path)]

    def crit(name, *extra):
        assert main(argv + list(extra) + ["--output-dir", str(tmp_path / name)]) == 0
        return (tmp_path / name / "critical_force.csv").read_text()

    plain = crit("plain")
    assert plain == crit("explicit", "--set", f"delta={fitted['delta']!r}")
    assert plain != crit("one", "--set", "delta=1")
    capsys.readouterr()


def test_countermeasure_ssv_carries_the_fitted_delta(fit_with_delta, tmp_path, capsys):
    from harness.parameter_sets import read_ssv

    path, fitted = fit_with_delta
    out = tmp_path / "cm"
    rc = main(["countermeasure", "--free", "c6", "--probability", "5%", "--samples", "40",
               "--no-fmu", "--no-progress", "--covariance", str(path), "--output-dir", str(out)])
    capsys.readouterr()
    assert rc in (0, 1)
    ssv = read_ssv(out / "countermeasure.ssv")
    for name in ("mu_c", "delta_mu", "omega_s", "delta"):
        assert ssv[name] == pytest.approx(fitted[name], rel=1e-12), name


def test_a_fit_file_with_a_parameter_that_is_not_stribeck_is_refused(tmp_path):
    """A value the Monte Carlo would drop is named, not dropped."""
    import json

    path = tmp_path / "fit.json"
    path.write_text(json.dumps({"parameters": {"mu_c": 0.3, "k2": 7e5},
                                "covariance": {"names": ["mu_c"], "matrix": [[1e-6]]}}))
    with pytest.raises(UsageError, match="parameters k2 are not Stribeck parameters"):
        unc.read_covariance(path)


# --------------------------------------------------------------------------- CSV headers

def _header(path):
    return path.read_text().splitlines()[0].split(",")


def test_uncertainty_csv_headers_carry_their_units(tmp_path):
    """name[unit] in every column with a unit, as history's CSVs: no bare F, F_N, rpm,
    dFcrit_domega_s or linear_growth (an outside audit); each header reads back with
    harness.units.split_header."""
    from harness import units
    from harness.presentation import tables

    base = DEFAULT.with_values(k2=7.0e5)
    res = unc.monte_carlo(20, 1, forces=[800.0], speeds=[25.0, 150.0], base=base,
                          scheduler="serial")
    sens = unc.sensitivities(res.speeds, base)
    prob = _header(tables.write_probability_csv(res, tmp_path / "probability.csv"))
    crit = _header(tables.write_critical_csv(res, sens, tmp_path / "critical_force.csv"))
    row = {"sample": 3, "F": 800.0, "rpm": 150.0, "mu_c": 0.27, "delta_mu": 0.14,
           "omega_s": 27.0, "k2": 7.0e5, "linear_growth": 0.5, "linear_unstable": True,
           "td_verdict": "growing", "td_growth": 0.4, "td_sticks_late": False,
           "td_unstable": True, "agree": True}
    conf = _header(tables.write_confirmation_csv([row], tmp_path / "confirmation.csv"))
    assert prob[:4] == ["disc_speed[rpm]", "force[N]", "brake_pressure[MPa]",
                        "vehicle_speed[km/h]"]
    assert crit[:8] == ["disc_speed[rpm]", "F_crit_nominal[N]", "F_crit_mc_mean[N]",
                        "F_crit_mc_std[N]", "F_crit_q05[N]", "F_crit_q50[N]", "F_crit_q95[N]",
                        "F_crit_linearized_std[N]"]
    assert "dFcrit_domega_s[N/(rad/s)]" in crit and "dFcrit_dmu_c[N]" in crit
    assert "dFcrit_per_se_omega_s[N]" in crit
    assert conf == ["sample", "force[N]", "disc_speed[rpm]", "mu_c", "delta_mu",
                    "omega_s[rad/s]", "k2[N/m]", "linear_growth[1/s]", "linear_unstable",
                    "td_verdict", "td_growth[1/s]", "td_sticks_late", "td_unstable", "agree"]
    for h in prob + crit + conf:
        units.split_header(h)
        assert h not in ("F", "F_N", "rpm", "linear_growth", "td_growth", "omega_s") \
            and not h.endswith("_N") and not h.endswith("omega_s"), h


# --------------------------------------------------------------------------- --confirm

def test_confirmation_pairs_are_distinct_and_prefer_uncertain_cells_before_the_rest():
    """More runs than the uncertain cells hold: all their pairs, then pairs of the decided
    cells; never a pair twice (confirmation.csv repeated pairs: '96 of 100 runs' of 50)."""
    res = unc.monte_carlo(8, 5, spread="3", base=DEFAULT.with_values(A_piston=5e-4),
                          scheduler="serial", speeds=[25.0, 150.0],
                          forces=[300.0, 500.0, 800.0, 1500.0])
    P = res.probability
    uncertain = {(res.speeds[iv], res.forces[iF]) for iv, iF in np.argwhere((P > 0) & (P < 1))}
    assert 0 < len(uncertain) < P.size
    n_uncertain = 8 * len(uncertain)
    items = unc.confirmation_items(res, n_uncertain + 3)
    pairs = [(it.rpm, it.F, it.sample) for it in items]
    assert len(set(pairs)) == len(pairs) == n_uncertain + 3
    assert sum((r, F) in uncertain for r, F, _ in pairs) == n_uncertain
    every = unc.confirmation_items(res, 8 * P.size)
    assert len({(it.rpm, it.F, it.sample) for it in every}) == 8 * P.size
    with pytest.raises(UsageError, match=r"8 samples x 8 cells = 64"):
        unc.confirmation_items(res, 8 * P.size + 1)


def test_more_confirmations_than_pairs_are_refused_before_the_monte_carlo(tmp_path, capsys,
                                                                          monkeypatch):
    """--confirm 100 with 50 samples on one cell: exit 2 naming the 50 pairs, before the
    Monte Carlo or any FMU run starts, and nothing written."""
    def no_run(*a, **k):
        raise AssertionError("the Monte Carlo ran")

    monkeypatch.setattr(unc, "monte_carlo", no_run)
    out = tmp_path / "u"
    rc = main(["uncertainty", "--forces", "800", "--speeds", "150", "--samples", "50",
               "--confirm", "100", "--scheduler", "serial", "--output-dir", str(out)])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert ("--confirm 100 asks for more runs than there are (sample, cell) pairs: 50 samples "
            "x 1 cell = 50") in err
    assert not out.exists()


# --------------------------------------------------------------------------- size and signals

def _cli(argv, timeout=120, memory_gib=3):
    """The CLI in a child process held to memory_gib of address space (a run the size check
    misses dies of MemoryError, exit 3, instead of eating the machine)."""
    import resource
    import subprocess
    import sys

    def limit():
        resource.setrlimit(resource.RLIMIT_AS, (memory_gib * 2**30, memory_gib * 2**30))

    return subprocess.run([sys.executable, "-m", "harness", *argv], capture_output=True,
                          text=True, timeout=timeout, preexec_fn=limit)


@pytest.mark.parametrize("verb, numbers", [
    (["uncertainty", "--samples", "200000000", "--workers", "1"],
     "2e+08 samples x 72 cells (8 speeds x 9 forces) = 53.7 GiB in memory (limit: 2 GiB)"),
    (["countermeasure", "--free", "c6", "--probability", "5%", "--samples", "1000000000",
      "--no-fmu"], "1e+09 samples x 4 cells (2 speeds x 2 forces) = 134 GiB in memory"),
])
def test_a_monte_carlo_too_large_to_hold_is_refused_before_it_starts(verb, numbers, tmp_path):
    """Exit 2 at once with samples x cells and the GiB (it grew to 14.8 GB in 30 s and was
    deaf to SIGTERM); nothing written, no staging folder left."""
    import time

    t = time.perf_counter()
    r = _cli(verb + ["--output-dir", str(tmp_path / "big")])
    assert r.returncode == 2, r.stderr
    assert numbers in r.stderr and "raise the limit (--max-memory GIB" in r.stderr
    assert time.perf_counter() - t < 30
    assert list(tmp_path.iterdir()) == []


def test_max_memory_raises_the_limit_and_the_estimate_counts_samples_speeds_and_chunks():
    need = unc.check_memory(2000, 8, 9)               # the default run: far below the limit
    assert need == unc.memory_needed(2000, 8, 9) < 2**30
    assert unc.memory_needed(10, 8, 9) - unc.memory_needed(9, 8, 9) \
        == unc.BYTES_PER_SAMPLE + 8 * unc.BYTES_PER_SAMPLE_SPEED + 72 * unc.BYTES_PER_CHUNK_CELL
    assert unc.memory_needed(10**6, 8, 9, chunk_size=100, workers=2) - \
        unc.memory_needed(10**6, 8, 9, chunk_size=100, workers=1) \
        == 100 * 72 * unc.BYTES_PER_CHUNK_CELL
    with pytest.raises(UsageError, match=r"1e\+08 samples x 72 cells .* \(limit: 2 GiB\)"):
        unc.check_memory(10**8, 8, 9)
    assert unc.check_memory(10**8, 8, 9, max_memory=100) > 2 * 2**30
    # a huge --chunk-size is held as a chunk per worker: refused too
    with pytest.raises(UsageError, match="GiB in memory"):
        unc.check_memory(10**7, 8, 9, chunk_size=10**7)
    with pytest.raises(UsageError, match=r"\(limit: 0.01 GiB\)"):  # from Python too
        unc.monte_carlo(10**6, 0, base=DEFAULT, scheduler="serial", max_memory=0.01)


def test_the_draw_in_blocks_gives_the_numbers_of_one_draw(monkeypatch):
    """Blocks of rows (so that a signal is acted on between them) are the same numbers."""
    sd = unc.parse_spread(None)
    whole = unc.draw_samples(1000, 4, sd, DEFAULT)
    monkeypatch.setattr(unc, "_DRAW_BLOCK", 7)
    blocks = unc.draw_samples(1000, 4, sd, DEFAULT)
    z = np.random.default_rng(4).standard_normal((1000, 3))
    for j, name in enumerate(unc.FIT_PARAMETERS):
        assert np.array_equal(blocks.values[name], whole.values[name])
        assert np.array_equal(whole.values[name], getattr(DEFAULT, name) + sd[name] * z[:, j])


def _rss_mib(pid: int) -> float:
    """Resident memory of process pid [MiB] (Linux /proc)."""
    with open(f"/proc/{pid}/status") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return 0.0


@pytest.mark.skipif(not __import__("os").path.exists("/proc/self/status"), reason="Linux /proc")
def test_sigterm_ends_a_long_draw_promptly(tmp_path):
    """A legitimately large run (the limit raised) ends within a second of SIGTERM, exit 143,
    nothing left: one (n, 3) draw of 1e8 samples held the signal ~5 s inside numpy."""
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "u"
    proc = subprocess.Popen([sys.executable, "-m", "harness", "uncertainty", "--samples",
                             "100000000", "--max-memory", "50", "--workers", "1", "--forces",
                             "800", "--speeds", "150", "--no-progress", "--output-dir", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().startswith("brake:")  # the verb starts: then the draw
        deadline = time.perf_counter() + 60
        while _rss_mib(proc.pid) < 600:  # the draw is filling its 2.4 GB of normals
            assert proc.poll() is None and time.perf_counter() < deadline
            time.sleep(0.02)
        t = time.perf_counter()
        proc.send_signal(signal.SIGTERM)
        rc = proc.wait(timeout=30)
        waited = time.perf_counter() - t
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert rc == 143 and "terminated (SIGTERM)" in proc.stderr.read()
    assert waited < 1.5, waited
    assert list(tmp_path.iterdir()) == []
