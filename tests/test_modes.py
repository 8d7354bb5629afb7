"""``discbrake modes``: the 14 eigenvalues and mode shapes, checked against numpy directly, the
FMU's live stability outputs and ``discbrake stability`` at the same points (issue 17, item 1)."""
from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from discbrake7dof import physics
from discbrake7dof.physics import DEFAULT, RPM
from harness.analysis import linear
from harness.analysis import modes as M
from harness.cli import main
from harness.operating_point import OperatingPoint


def random_brakes(n, seed=17):
    """Valid asymmetric brakes (m1 != m2, delta != 1) around the paper's."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        scale = {f: float(np.exp(rng.uniform(-0.3, 0.3))) for f in DEFAULT.as_dict()}
        values = {k: v * scale[k] for k, v in DEFAULT.as_dict().items()}
        values["m2"] = values["m1"] * float(rng.uniform(1.1, 1.5))
        values["delta"] = float(rng.uniform(0.7, 1.8))
        out.append(DEFAULT.with_values(**values).validated())
    return out


POINTS = [(1000.0, 150.0), (500.0, 15.0), (700.0, 42.0), (300.0, 250.0)]


@pytest.mark.parametrize("p", [DEFAULT] + random_brakes(3), ids=["paper", "r0", "r1", "r2"])
@pytest.mark.parametrize("F,rpm", POINTS)
def test_every_mode_is_an_eigenpair_of_the_jacobian_and_its_shape_is_numpys(p, F, rpm):
    A = np.array(physics.jacobian(F, rpm * RPM, p))
    ref = np.linalg.eigvals(A)
    pt = M.analyse(F, rpm, p)
    assert len(pt.modes) == 14
    lam = np.array([m.eigenvalue for m in pt.modes])
    # the same 14 eigenvalues as numpy's eigvals (one-to-one), least stable first
    assert np.allclose(np.sort_complex(lam), np.sort_complex(ref), rtol=1e-9, atol=1e-9)
    assert np.all(np.diff(lam.real) <= 1e-12)
    scale = np.linalg.norm(A, 2)
    for m in pt.modes:
        v = m.vector
        assert np.linalg.norm(A @ v - m.eigenvalue * v) <= 1e-9 * scale
        # the shape: the displacement half of v relative to its largest entry
        q = v[:7]
        k = int(np.argmax(np.abs(q)))
        assert m.magnitude[k] == pytest.approx(1.0) and m.phase_deg[k] == pytest.approx(0.0)
        rebuilt = m.magnitude * np.exp(1j * np.radians(m.phase_deg))
        assert np.allclose(rebuilt, q / q[k], atol=1e-9)
        # velocities are lambda times displacements
        assert np.allclose(v[7:], m.eigenvalue * q, atol=1e-9 * (1 + abs(m.eigenvalue)))
        assert m.frequency == pytest.approx(abs(m.eigenvalue.imag) / (2 * np.pi))
        assert m.damping_ratio == pytest.approx(-m.eigenvalue.real / abs(m.eigenvalue))
        assert m.unstable == (m.eigenvalue.real > linear.ZERO_TOL)
    s = linear.spectrum(F, rpm, p)
    assert (pt.n_unstable, pt.growth_rate, pt.frequency) == pytest.approx(
        (s.n_unstable, s.growth_rate, s.frequency), rel=1e-9, abs=1e-9)


def test_the_unstable_mode_of_the_paper_is_the_in_phase_tangential_mode():
    """1000 N, 150 rpm: the one unstable pair near 77 Hz moves y1 and y2 in phase with the caliper."""
    pt = M.analyse(1000.0, 150.0, DEFAULT)
    m = pt.least_stable
    assert pt.n_unstable == 2 and m.unstable and 70 < m.frequency < 85
    i = {d: k for k, d in enumerate(M.DOFS)}
    assert m.magnitude[i["y1"]] == pytest.approx(m.magnitude[i["y2"]], rel=1e-6)
    assert abs(m.phase_deg[i["y1"]] - m.phase_deg[i["y2"]]) < 1.0
    assert m.magnitude[i["yc"]] > 0.5
    assert max(m.magnitude[i[d]] for d in ("x1", "x2", "xc", "xd")) == 0.0  # y and x decouple


LIVE = ["n_unstable", "growth_rate", "unstable_frequency"]


@pytest.mark.parametrize("F,rpm,k", [(1000.0, 150.0, None), (500.0, 15.0, None),
                                     (1500.0, 42.0, 0), (400.0, 83.0, 1)])
def test_modes_agree_with_the_fmu_live_outputs(runner, F, rpm, k):
    p = DEFAULT if k is None else random_brakes(2, seed=5)[k]
    res = runner.run(OperatingPoint(F, rpm * RPM, p).start_values(), stop_time=0.005,
                     output_interval=1e-3, outputs=LIVE)
    pt = M.analyse(F, rpm, p)
    scale = max(abs(m.eigenvalue) for m in pt.modes)
    row = res[-1]
    assert int(row["n_unstable"]) == pt.n_unstable
    assert abs(row["growth_rate"] - pt.growth_rate) <= 1e-8 * scale
    # the FMU's unstable_frequency is the least-stable mode's while it is unstable, else 0
    assert row["unstable_frequency"] == (pytest.approx(pt.frequency, rel=1e-8) if pt.n_unstable
                                         else 0.0)


def test_modes_verb_agrees_with_the_stability_verb_at_the_same_points(tmp_path):
    forces, speeds = "300,600,1200", "15,100,250"
    argv = ["--forces", forces, "--speeds", speeds, "--set", "m2=0.42", "--set", "delta=1.3",
            "--no-progress"]
    assert main(["stability", *argv, "--output-dir", str(tmp_path / "s")]) == 0
    assert main(["modes", *argv, "--no-animation", "--output-dir", str(tmp_path / "m")]) == 0
    with open(tmp_path / "s" / "grid.csv", newline="") as f:
        grid = {(float(r["F_N"]), float(r["rpm"])): r for r in csv.DictReader(f)}
    data = json.loads((tmp_path / "m" / "modes.json").read_text())
    assert len(data["points"]) == len(grid) == 9
    n_unstable_seen = set()
    for pt in data["points"]:
        r = grid[(pt["force"], pt["rpm"])]
        eig = pt["eigenvalues"]
        top = max(eig, key=lambda e: e["real"])
        n = sum(e["unstable"] for e in eig)
        assert n == int(r["n_unstable"])
        assert top["real"] == pytest.approx(float(r["growth_rate_1_s"]), rel=1e-8, abs=1e-8)
        assert top["frequency"] == pytest.approx(float(r["frequency_Hz"]), rel=1e-8)
        assert top["damping_ratio"] == pytest.approx(float(r["damping_ratio"]), rel=1e-7, abs=1e-9)
        n_unstable_seen.add(n)
    assert len(n_unstable_seen) >= 3  # the grid spans stable and several unstable counts


def test_modes_files_have_the_issue_keys_and_units(tmp_path):
    out = tmp_path / "m"
    assert main(["modes", "--pressure", "1.5", "--speed-kmh", "3", "--output-dir", str(out)]) == 0
    assert {f.name for f in out.iterdir() if not f.name.startswith(".")} == {"modes.json", "modes.csv", "stability_diagram.png",
                                              "mode_shape.png", "mode_animation.gif"}
    data = json.loads((out / "modes.json").read_text())
    assert set(data) == {"points"}
    (pt,) = data["points"]
    assert set(pt) == {"force", "rpm", "stuck", "eigenvalues"}
    assert pt["force"] == pytest.approx(1.5e6 * DEFAULT.A_piston)
    assert pt["rpm"] == pytest.approx(3.0 / 3.6 / 0.318 / RPM)
    assert len(pt["eigenvalues"]) == 14
    for e in pt["eigenvalues"]:
        assert set(e) == {"real", "imag", "frequency", "damping_ratio", "unstable", "shape"}
        assert list(e["shape"]) == list(physics.COORDINATES)
        assert all(set(s) == {"magnitude", "phase_deg"} for s in e["shape"].values())
    with open(out / "modes.csv", newline="") as f:
        rows = list(csv.reader(f))
    header = rows[0]
    assert {"force[N]", "disc_speed[rpm]", "real[1/s]", "frequency[Hz]", "y1_phase[deg]"} <= set(header)
    assert len(rows) == 15
    # the GIF is an animation of the mode, not a still
    from PIL import Image

    with Image.open(out / "mode_animation.gif") as im:
        assert im.n_frames > 10
    # a second run into the same folder without the GIF leaves no GIF of the first run behind,
    # and a refused run leaves the folder as it was
    assert main(["modes", "--force", "800", "--rpm", "50", "--no-animation",
                 "--output-dir", str(out)]) == 0
    assert not (out / "mode_animation.gif").exists()
    before = (out / "modes.json").read_bytes()
    assert main(["modes", "--set", "delta=-0.5", "--output-dir", str(out)]) == 2
    assert (out / "modes.json").read_bytes() == before
    assert sorted(f.name for f in out.parent.iterdir()) == ["m"]  # no staging folder left


def test_modes_refuses_a_value_and_a_sweep_of_the_same_quantity(tmp_path, capsys):
    rc = main(["modes", "--force", "500", "--forces", "300,500", "--output-dir", str(tmp_path / "x")])
    assert rc == 2 and "not both" in capsys.readouterr().err
    assert not (tmp_path / "x").exists() or not any((tmp_path / "x").iterdir())


def test_zero_speed_with_delta_below_one_is_the_stuck_brake_not_a_refusal(tmp_path, capsys):
    """At 0 rpm with F > 0 the linings stick (issue 23, one rule for 0 rpm): the unbounded
    friction slope of delta < 1 does not enter the stuck brake's modes."""
    rc = main(["modes", "--rpm", "0", "--set", "delta=0.8", "--no-animation",
               "--output-dir", str(tmp_path / "m")])
    assert rc == 0
    assert "linings stick" in capsys.readouterr().out
    pt = json.loads((tmp_path / "m" / "modes.json").read_text())["points"][0]
    assert pt["stuck"] and len(pt["eigenvalues"]) == 10
    assert not any(e["unstable"] for e in pt["eigenvalues"])


def test_a_result_folder_is_whole_or_unchanged(tmp_path, monkeypatch):
    """An interrupted modes run leaves the earlier result as it was; a finished one replaces
    it whole (the animation of the first run does not stay beside a run without one)."""
    from harness.presentation import modes_plots

    out = tmp_path / "r"
    base = ["modes", "--force", "1000", "--rpm", "150", "--output-dir", str(out)]
    assert main(base) == 0
    before = {f.name: f.read_bytes() for f in out.iterdir()}
    assert "mode_animation.gif" in before

    def broken(*a, **k):
        raise KeyboardInterrupt

    # a Ctrl-C while the verb writes its files, and (figures drawn in the verb's own
    # process) while it draws one
    for name, serial in (("write_modes_csv", "0"), ("plot_mode_shape", "1")):
        with monkeypatch.context() as m:
            m.setattr(modes_plots, name, broken)
            m.setenv("DISCBRAKE_SERIAL_FIGURES", serial)
            assert main(base[:3] + ["--rpm", "100"] + base[5:]) == 130
        assert {f.name: f.read_bytes() for f in out.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r"]
    assert main(base + ["--no-animation"]) == 0
    assert not (out / "mode_animation.gif").exists()