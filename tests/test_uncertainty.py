"""Monte Carlo uncertainty of the stability map and the execution engines (issue 6)."""
from __future__ import annotations

import logging
import time

import numpy as np
import pytest

from discbrake7dof.physics import DEFAULT, FIT_STANDARD_ERROR, RPM
from harness.simulation import engine
from harness.analysis import linear
from harness.analysis import uncertainty as unc
from harness.analysis.boundary import critical_force
from harness.cli import main as cli_main


def _mc(n=300, seed=11, **kw):
    kw.setdefault("scheduler", "serial")
    kw.setdefault("base", DEFAULT)
    return unc.monte_carlo(n, seed, **kw)


# --------------------------------------------------------------------------- reproducibility

def test_same_seed_same_numbers_other_seed_other_numbers():
    a, b, c = _mc(seed=11), _mc(seed=11), _mc(seed=12)
    for name in unc.FIT_PARAMETERS:
        np.testing.assert_array_equal(a.samples.values[name], b.samples.values[name])
    np.testing.assert_array_equal(a.k_unstable, b.k_unstable)
    np.testing.assert_array_equal(a.f_crit, b.f_crit)
    assert not np.array_equal(a.f_crit, c.f_crit)
    # the chunking does not change any number
    d = _mc(seed=11, chunk_size=7)
    np.testing.assert_array_equal(a.f_crit, d.f_crit)
    np.testing.assert_array_equal(a.count_hist, d.count_hist)


def test_draws_of_a_parameter_do_not_depend_on_what_else_varies():
    all3 = unc.draw_samples(50, 3, unc.parse_spread(None), DEFAULT)
    one = unc.draw_samples(50, 3, unc.parse_spread(None, vary=("delta_mu",)), DEFAULT)
    np.testing.assert_array_equal(all3.values["delta_mu"], one.values["delta_mu"])
    assert np.all(one.values["omega_s"] == DEFAULT.omega_s)
    assert np.all(one.values["mu_c"] == DEFAULT.mu_c)
    # the draws have the fit's spread
    big = unc.draw_samples(20000, 1, unc.parse_spread(None), DEFAULT)
    for name in unc.FIT_PARAMETERS:
        assert big.values[name].std() == pytest.approx(FIT_STANDARD_ERROR[name], rel=0.03)
        assert big.values[name].mean() == pytest.approx(getattr(DEFAULT, name),
                                                        abs=4 * FIT_STANDARD_ERROR[name] / 141)


def test_spread_specs():
    se = FIT_STANDARD_ERROR
    sd = unc.parse_spread(["2", "omega_s=15rpm", "delta_mu=0.004abs"])
    assert sd["mu_c"] == pytest.approx(2 * se["mu_c"])
    assert sd["omega_s"] == pytest.approx(15 * RPM)
    assert sd["delta_mu"] == pytest.approx(0.004)
    assert unc.parse_spread("0", vary=("mu_c",)) == {"mu_c": 0.0}
    for bad in ("-1", "mu_c=-0.5", "nan", "foo=1", "mu_c=1rpm", "two"):
        with pytest.raises(ValueError):
            unc.parse_spread(bad)
    with pytest.raises(ValueError):
        unc.parse_spread("omega_s=1", vary=("mu_c",))
    with pytest.raises(ValueError):
        unc.draw_samples(0, 1, {"mu_c": 0.01}, DEFAULT)
    with pytest.raises(ValueError, match="physical range"):
        unc.draw_samples(100, 1, {"omega_s": 100 * DEFAULT.omega_s}, DEFAULT)


# --------------------------------------------------------------------------- physics of the shortcut

def test_y_block_reproduces_the_full_jacobian():
    """Batched 6x6 y-block == harness.analysis.linear's 14x14 analysis, sample by sample."""
    s = unc.draw_samples(6, 2, unc.parse_spread("5"), DEFAULT)
    block = unc.y_block(DEFAULT)
    assert block.x_unstable == 0 and block.x_growth < 0
    speeds = (15.0, 83.0, 250.0)
    n1 = unc.unit_negative_damping(s, speeds)
    for i in range(s.n):
        p = s.parameters(i)
        for j, rpm in enumerate(speeds):
            for F in (300.0, 700.0, 1500.0):
                g, c = unc.batched_growth(block, np.array([F * n1[i, j]]))
                ref = linear.spectrum(F, rpm, p)
                assert g[0] == pytest.approx(ref.growth_rate, abs=1e-9)
                assert c[0] + block.x_unstable == ref.n_unstable


def test_sampled_critical_force_matches_brentq_on_the_full_model():
    res = _mc(n=40, seed=4, spread="3")
    for i in (0, 17, 39):
        p = res.samples.parameters(i)
        for j, rpm in enumerate(res.speeds[::3]):
            assert res.f_crit[i, 3 * j] == pytest.approx(critical_force(rpm, 2, p=p), rel=1e-8)
    # nominal boundary: 489 N at 25 rpm and 612 N at 83 rpm (MODEL_SPEC.md)
    assert critical_force(25.0, p=DEFAULT) == pytest.approx(488.46, abs=0.05)
    assert critical_force(83.0, p=DEFAULT) == pytest.approx(611.72, abs=0.05)
    np.testing.assert_array_equal(res.deterministic, [critical_force(v, p=DEFAULT) for v in res.speeds])


def test_critical_force_statistics_are_exact():
    """mean, std (ddof = 1: the sample standard deviation) and quantiles of the sampled
    critical forces, against numpy and the textbook formula on the samples themselves."""
    res = _mc(n=40, seed=6, spread="2", speeds=np.array([25.0, 150.0]))
    st = res.f_crit_stats()
    f = res.f_crit
    n = f.shape[0]
    mean = f.sum(axis=0) / n
    np.testing.assert_allclose(st["mean"], mean, rtol=1e-13)
    np.testing.assert_allclose(st["std"], np.sqrt(((f - mean) ** 2).sum(axis=0) / (n - 1)),
                               rtol=1e-12)
    np.testing.assert_array_equal(st["std"], np.std(f, axis=0, ddof=1))
    for q in (5, 50, 95):
        np.testing.assert_array_equal(st[f"q{q:02d}"], np.quantile(f, q / 100, axis=0))
    # the first-order spread of the verb's critical_force.csv
    sens = unc.sensitivities(res.speeds, DEFAULT)
    lin = np.sqrt(sum((s.derivative * res.samples.sd[s.name]) ** 2 for s in sens))
    np.testing.assert_allclose(unc.linearized_sd(res, sens), lin, rtol=1e-14)


def test_probability_is_0_or_1_far_from_the_boundary_and_between_near_it():
    res = _mc(n=400, seed=1)
    F, V = list(res.forces), list(res.speeds)
    P = res.probability
    assert np.all(P[:, F.index(300.0)] == 0) and np.all(P[:, F.index(400.0)] == 0)
    assert np.all(P[:, F.index(1500.0)] == 1)
    assert P[V.index(15.0), F.index(1000.0)] == 1 and P[V.index(250.0), F.index(800.0)] == 0
    # nominal F_crit 488 N at 25 rpm, 793 N at 150 rpm: 500 N / 800 N are within one sigma
    for rpm, force in ((25.0, 500.0), (150.0, 800.0), (83.0, 600.0)):
        p = P[V.index(rpm), F.index(force)]
        assert 0.05 < p < 0.95, (rpm, force, p)
        lo, hi = res.lower[V.index(rpm), F.index(force)], res.upper[V.index(rpm), F.index(force)]
        assert lo < p < hi and hi - lo < 0.15
    # the eigenvalue verdict per cell and the critical force per sample tell the same story
    k_from_fcrit = (res.f_crit[:, :, None] < res.forces[None, None, :]).sum(axis=0)
    np.testing.assert_array_equal(k_from_fcrit, res.k_unstable)
    # counts of unstable eigenvalues are 0, 2, 4, 6 only and add up to the sample count
    assert res.count_hist[[1, 3, 5]].sum() == 0
    np.testing.assert_array_equal(res.count_hist.sum(axis=0), res.samples.n)
    # with no spread the probability is the nominal verdict
    zero = _mc(n=20, seed=1, spread="0")
    np.testing.assert_array_equal(zero.probability, (zero.nominal_count > 0).astype(float))


def test_wilson_interval():
    lo, hi = unc.wilson_interval(0, 10)
    z = 1.959963984540054
    assert lo == 0 and hi == pytest.approx(z * z / (10 + z * z))
    lo, hi = unc.wilson_interval(50, 100)
    assert lo == pytest.approx(1 - hi) and lo == pytest.approx(0.4038, abs=1e-4)
    with pytest.raises(ValueError):
        unc.wilson_interval(3, 2)


def test_sensitivities_of_the_critical_force():
    speeds = (25.0, 150.0, 250.0)
    sens = {s.name: s for s in unc.sensitivities(speeds, DEFAULT)}
    # mu_c does not enter the linearization
    np.testing.assert_array_equal(sens["mu_c"].derivative, 0.0)
    # F_crit is proportional to 1/delta_mu (the negative damping is linear in delta_mu)
    fc = np.array([critical_force(v, p=DEFAULT) for v in speeds])
    # (central difference of c/x with step h: -c/(x^2 - h^2), exactly)
    x, h = DEFAULT.delta_mu, sens["delta_mu"].step
    np.testing.assert_allclose(sens["delta_mu"].derivative, -fc * x / (x * x - h * h), rtol=1e-7)
    # F_crit = C omega_s exp(v0/omega_s): compare with the central difference of that form
    w, h = DEFAULT.omega_s, sens["omega_s"].step
    v0 = np.array(speeds) * RPM
    C = fc / (w * np.exp(v0 / w))
    expected = C * ((w + h) * np.exp(v0 / (w + h)) - (w - h) * np.exp(v0 / (w - h))) / (2 * h)
    np.testing.assert_allclose(sens["omega_s"].derivative, expected, rtol=1e-6)
    assert sens["omega_s"].derivative[0] == pytest.approx(fc[0] * (1 / w - v0[0] / w ** 2),
                                                          rel=1e-3)
    # first-order propagation matches the Monte Carlo spread
    res = _mc(n=3000, seed=2, speeds=speeds)
    lin_sd = np.sqrt(sum((s.derivative * res.samples.sd[s.name]) ** 2 for s in sens.values()))
    np.testing.assert_allclose(res.f_crit_stats()["std"], lin_sd, rtol=0.08)


# --------------------------------------------------------------------------- engines

@pytest.fixture(scope="module")
def dask_client():
    distributed = pytest.importorskip("distributed")
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       dashboard_address=None, host="127.0.0.1",
                                       silence_logs=logging.ERROR)
    client = distributed.Client(cluster, set_as_default=False)  # as engine.session does
    yield client
    client.close()
    cluster.close()


def test_dask_cluster_gives_the_serial_numbers(dask_client):
    assert len(dask_client.scheduler_info()["workers"]) == 2
    kw = dict(n=240, seed=9, chunk_size=40, spread="3",
              forces=np.linspace(400, 900, 6), speeds=np.array([25.0, 100.0, 200.0]))
    serial = _mc(**kw)
    dask = unc.monte_carlo(kw.pop("n"), kw.pop("seed"), scheduler=dask_client, base=DEFAULT, **kw)
    np.testing.assert_array_equal(serial.k_unstable, dask.k_unstable)
    np.testing.assert_array_equal(serial.count_hist, dask.count_hist)
    np.testing.assert_array_equal(serial.f_crit, dask.f_crit)
    assert 0 < serial.k_unstable.sum() < serial.k_unstable.size * 240
    # and the work really ran on both worker processes
    pids = engine.map_chunks(_pid_chunk, list(range(8)), scheduler=dask_client, chunk_size=1,
                             progress=False)
    import os
    workers = {pid for pid, _ in pids}
    assert [i for _, i in pids] == list(range(8))
    assert os.getpid() not in workers and len(workers) == 2


def _pid_chunk(items):
    import os
    time.sleep(0.2)
    return [(os.getpid(), i) for i in items]


def test_time_domain_confirmation_same_on_dask_and_serial(dask_client, fmu_path):
    res = _mc(n=200, seed=3, speeds=np.array([25.0, 150.0]),
              forces=np.array([300.0, 500.0, 800.0, 1500.0]))
    items = unc.confirmation_items(res, 3)
    assert all(0 < res.probability[list(res.speeds).index(it.rpm),
                                   list(res.forces).index(it.F)] < 1 for it in items)
    # a far-stable and a far-unstable point are added: the time domain must agree there
    p0 = res.samples.parameters(0)
    for F, rpm in ((300.0, 150.0), (1500.0, 25.0)):
        s = linear.spectrum(F, rpm, p0)
        items.append(unc.ConfirmItem(0, F, rpm, tuple((k, getattr(p0, k)) for k in
                                                       unc.FIT_PARAMETERS),
                                     s.growth_rate, s.n_unstable > 0, p=p0))
    settings = unc.ConfirmSettings(fmu_path=str(fmu_path), stop_time=1.5)
    serial = unc.confirm(items, settings, scheduler="serial")
    dask = unc.confirm(items, settings, scheduler=dask_client, chunk_size=3)
    assert serial == dask
    assert serial[-2]["td_unstable"] is False and serial[-1]["td_unstable"] is True
    assert serial[-2]["agree"] and serial[-1]["agree"]
    # away from the limit cycle the envelope grows at the linear rate
    for r in serial:
        if not r["td_sticks_late"]:
            assert r["td_growth"] == pytest.approx(r["linear_growth"], abs=0.05)


def test_confirmation_runs_the_whole_parameter_set(fmu_path):
    """A base that differs from the FMU default beyond the fit (k2, A_piston) reaches the
    time-domain runs, not only the eigen-analysis. At 150 rpm with k2 = 3e5 N/m and
    A_piston = 5e-4 m2: 700 N is unstable (+0.61 1/s; with the default k2 it decays at
    -0.46 1/s) and 500 N stable (-0.77 1/s; at the default area's pressure, 694 N, it
    would grow at +0.57 1/s)."""
    base = DEFAULT.with_values(k2=3.0e5, A_piston=5.0e-4)
    res = _mc(n=50, seed=2, spread="0.5", base=base, speeds=np.array([150.0]),
              forces=np.array([500.0, 700.0]))
    np.testing.assert_array_equal(res.probability, [[0.0, 1.0]])
    items = unc.confirmation_items(res, 4)
    assert {it.F for it in items} == {500.0, 700.0}
    for it in items:
        pars = dict(it.params)
        assert pars["k2"] == 3.0e5 and pars["A_piston"] == 5.0e-4
        assert {"mu_c", "delta_mu", "omega_s"} <= set(pars)
        assert DEFAULT.with_values(**pars) == res.samples.parameters(it.sample)
    rows = unc.confirm(items, unc.ConfirmSettings(fmu_path=str(fmu_path), stop_time=1.5),
                       scheduler="serial")
    for r in rows:
        assert r["k2"] == 3.0e5
        assert r["td_unstable"] is (r["F"] == 700.0), r
        assert r["agree"], r


def test_scheduler_specs_and_an_unreachable_scheduler(monkeypatch):
    assert engine.parse_scheduler(None) == ("process", None)
    assert engine.parse_scheduler("serial") == ("serial", None)
    assert engine.parse_scheduler(3) == ("dask-local", 3)
    assert engine.parse_scheduler("dask-local:2") == ("dask-local", 2)
    assert engine.parse_scheduler("tcp://127.0.0.1:8786") == ("dask", "tcp://127.0.0.1:8786")
    for bad in ("dask-local:0", "dask-local:x", "udp://1.2.3.4:5", "threads", -1, 0, True):
        with pytest.raises(ValueError):
            engine.check_scheduler(bad)
    monkeypatch.setattr(engine, "DASK_CONNECT_TIMEOUT", 1.0)
    t = time.perf_counter()
    with pytest.raises(ValueError, match="cannot connect to the Dask scheduler at tcp://127.0.0.1:1"):
        engine.map_chunks(_pid_chunk, [1, 2], scheduler="tcp://127.0.0.1:1", progress=False)
    assert time.perf_counter() - t < 5


def test_chunk_seeds_depend_on_seed_and_chunk_index_only():
    a = [s.generate_state(2).tolist() for s in engine.chunk_seeds(7, 4)]
    b = [s.generate_state(2).tolist() for s in engine.chunk_seeds(7, 6)][:4]
    assert a == b and len({tuple(x) for x in a}) == 4
    assert a != [s.generate_state(2).tolist() for s in engine.chunk_seeds(8, 4)]


def test_verb_on_a_local_dask_cluster_gives_the_serial_csv(tmp_path, capsys):
    argv = ["uncertainty", "--samples", "200", "--seed", "8", "--speeds", "25,150",
            "--forces", "450,500,800", "--chunk-size", "50", "--no-plot"]
    assert cli_main(argv + ["--scheduler", "serial", "--output-dir", str(tmp_path / "s")]) == 0
    assert cli_main(argv + ["--scheduler", "dask-local:2", "--output-dir", str(tmp_path / "d")]) == 0
    capsys.readouterr()
    for name in ("probability.csv", "critical_force.csv"):
        assert (tmp_path / "s" / name).read_text() == (tmp_path / "d" / name).read_text()


# --------------------------------------------------------------------------- the verb

def test_verb_writes_csv_and_png(tmp_path, capsys):
    out = tmp_path / "unc"
    rc = cli_main(["uncertainty", "--samples", "300", "--seed", "5", "--scheduler", "serial",
                   "--speeds", "25,150", "--forces", "400:600:5", "--output-dir", str(out)])
    text = capsys.readouterr().out
    assert rc == 0, text
    assert (out / "probability_map.png").stat().st_size > 10_000
    rows = (out / "probability.csv").read_text().splitlines()
    assert len(rows) == 1 + 2 * 5
    ref = _mc(n=300, seed=5, speeds=np.array([25.0, 150.0]), forces=np.linspace(400, 600, 5))
    header, cells = rows[0].split(","), [r.split(",") for r in rows[1:]]
    k = header.index("unstable")
    assert [int(c[k]) for c in cells] == list(ref.k_unstable.ravel())
    p_mpa = header.index("brake_pressure[MPa]")  # the user's units beside N and rpm
    assert float(cells[0][p_mpa]) == pytest.approx(400 / 3.6e-4 / 1e6, rel=1e-9)
    crit = (out / "critical_force.csv").read_text().splitlines()
    assert len(crit) == 3 and crit[1].startswith("25,488.46")
    assert "P = " in text and "critical clamp force" in text


@pytest.mark.parametrize("argv, message", [
    (["--samples", "0"], "--samples must be >= 1"),
    (["--spread=-1"], "spread must be a finite number >= 0"),
    (["--spread", "omega_s=-3rpm"], "spread must be a finite number >= 0"),
    (["--vary", "mu_c,k2"], "cannot vary 'k2'"),
    (["--forces", "0,100"], "force grid"),
    (["--scheduler", "dask-local:0"], "dask-local"),
    (["--scheduler", "tcp://127.0.0.1:1"], "cannot connect"),
])
def test_bad_options_fail_fast_with_a_message(argv, message, capsys, tmp_path):
    t = time.perf_counter()
    rc = cli_main(["uncertainty", "--samples", "10", "--output-dir", str(tmp_path)] + argv)
    err = capsys.readouterr().err
    assert rc == 2
    assert message in err
    assert time.perf_counter() - t < 8
    assert not (tmp_path / "probability.csv").exists()


def test_stability_time_domain_sweep_same_on_dask_as_on_local_processes(dask_client, fmu_path):
    """The stability grid's FMU sweep (issue 3) runs on Dask with identical results."""
    from harness.analysis.boundary import evaluate_grid
    from harness.analysis.time_domain import time_domain_sweep

    grid = evaluate_grid([400.0, 1200.0], [25.0, 150.0], p=DEFAULT)
    kw = dict(grid=grid, p=DEFAULT, stop_time=1.0, progress=False, chunk_size=1)
    local = time_domain_sweep(fmu_path, workers=2, **kw)
    dask = time_domain_sweep(fmu_path, scheduler=dask_client, **kw)
    assert [c.td for c in local.cells] == [c.td for c in dask.cells]
    assert [c.status for c in local.cells] == [c.status for c in dask.cells]
