"""Monte Carlo studies on Dask: the touchdown on the direct model against the closed
form, the statistics of a dispersed mass against its exact propagation, the same table
whatever the cluster (a LocalCluster of 1 or 2 processes, or a scheduler and a worker
started as separate processes and reached by address), failed runs kept, and the
results folder written whole or not at all.

The reference of a terminal descent in constant density (rigid risers, canopies
merged, no wind) is V = sqrt(2 W / (rho S C_A)), W = (m_capsule + sum m_canopy) g,
S C_A the canopies' drag area: reached from any start within a few V / (2 g) ≈ 0.5 s.
"""

import math
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import integrate, stats

from conftest import CASES, mode, umask
from parafmu.model import load_case
from parafmu.model.simulation import DomainError, Simulator
from parafmu.montecarlo import load_dispersions, run_study, write_study
from parafmu.montecarlo.descent import descend
from parafmu.montecarlo.statistics import describe

G0 = 9.80665
SMALL_CASE = (CASES / "case01_constant_density.toml").read_text().replace(
    'h = "5000 ft"', 'h = "1000 ft"').replace('stop_time = "140 s"', 'stop_time = "60 s"')
MASS = """
["capsule.mass"]
dist = "normal"
mean = "9463 kg"
std = "400 kg"
"""


@pytest.fixture(scope="module")
def small_case(tmp_path_factory):
    """Case 1 from 1000 ft (about 29 s of descent, 300 steps of 0.1 s)."""
    path = tmp_path_factory.mktemp("case") / "case01_small.toml"
    path.write_text(SMALL_CASE)
    return load_case(path)


@pytest.fixture(scope="module")
def client():
    """A LocalCluster of 2 worker processes, 1 thread each."""
    from distributed import Client, LocalCluster
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=":0") as cluster, Client(cluster) as c:
        yield c


def dispersions(tmp_path, text, name="d.toml"):
    path = tmp_path / name
    path.write_text(text)
    return load_dispersions(path)


def terminal_speed(params, capsule_mass):
    drag_area = sum(c.CA * c.area for c in params.chutes)
    weight = (capsule_mass + sum(c.mass for c in params.chutes)) * G0
    return math.sqrt(2.0 * weight / (params.atmosphere.rho0 * drag_area))


def test_touchdown_on_the_direct_model(small_case):
    """From the terminal state the capsule lands at t = h0 / V with speed V."""
    params = small_case.params
    v = terminal_speed(params, params.capsule.mass)
    assert v == pytest.approx(params.init.v_d, rel=1e-6)  # the case starts at it (34.1927 ft/s)
    status, m = descend(params, small_case.stop_time, small_case.step)
    assert status == "ok"
    assert m["touchdown_speed"] == pytest.approx(v, rel=1e-12)
    # the start speed is the rounded 34.192733 ft/s, 7e-8 m/s above V: it relaxes in
    # V / (2 g) = 0.53 s, 4e-8 m ahead, 4e-9 s earlier; the search ends within 1e-9 s
    assert m["touchdown_time"] == pytest.approx(params.init.h / v, abs=1e-8)
    assert m["touchdown_time"] != pytest.approx(params.init.h / v, abs=1e-10)
    assert m["landing_n"] == m["landing_e"] == 0.0
    chute = params.chutes[0]
    drag = 0.5 * params.atmosphere.rho0 * params.init.v_d**2 * chute.CA * chute.area
    assert m["peak_tension[1]"] == pytest.approx(drag - chute.mass * G0, rel=1e-9)


def test_the_run_to_the_ground_keeps_its_history(small_case):
    """DomainError from Simulator.run carries the outputs to the last step before the
    ground, bit for bit those of a run stopped there."""
    params = small_case.params
    with pytest.raises(DomainError) as info:
        Simulator(params).run(60.0, 0.1)
    partial = info.value.partial
    assert info.value.status == 2     # integrator.GROUND
    last = partial["time"][-1]
    assert last == pytest.approx(29.2, abs=1e-9)   # 304.8 m / 10.42194 m/s = 29.246 s
    whole = Simulator(params).run(last, 0.1)
    assert np.array_equal(whole.view(float), partial.view(float))


def test_dispersed_mass_statistics_against_the_closed_form(tmp_path, small_case, client):
    """Capsule mass ~ N(9463 kg, 400 kg): each run lands at its own terminal speed, and
    over 200 runs the speed's mean and std match E[V] = ∫ V(m) φ(m) dm and
    E[V²] = k (μ + m_c) exactly (quadrature), to the sampling error of 200 runs:
    4 standard errors, σ/√N for the mean (σ = 0.21 m/s: ±0.06 m/s) and σ/√(2(N−1))
    for the std (±20 %); and each run's speed is its own V to 1e-9."""
    d = dispersions(tmp_path, MASS)
    table = run_study(small_case, d, 200, 11, client=client, chunk=30)
    assert (table["status"] == "ok").all()
    params = small_case.params
    exact = np.array([terminal_speed(params, m) for m in table["capsule.mass"]])
    assert table["touchdown_speed"].to_numpy() == pytest.approx(exact, rel=1e-9)
    mu, sigma = 9463.0, 400.0
    k = terminal_speed(params, mu) ** 2 / (mu + sum(c.mass for c in params.chutes))
    density = stats.norm(mu, sigma).pdf
    mean_v = integrate.quad(lambda m: terminal_speed(params, m) * density(m), mu - 10 * sigma,
                            mu + 10 * sigma, epsabs=1e-12)[0]
    std_v = math.sqrt(k * (mu + sum(c.mass for c in params.chutes)) - mean_v**2)
    n = len(table)
    v = table["touchdown_speed"].to_numpy()
    assert abs(v.mean() - mean_v) < 4 * std_v / math.sqrt(n)
    assert abs(v.std(ddof=1) / std_v - 1) < 4 / math.sqrt(2 * (n - 1))
    s = describe(v, seed=11)
    assert s["mean"][0] == pytest.approx(v.mean(), rel=1e-15)
    assert s["p50"][0] == pytest.approx(np.median(v), rel=1e-15)
    assert s["mean"][1] < s["mean"][0] < s["mean"][2]
    # the time: h0 at V after a transient from the nominal speed of about V/(2g) s
    assert table["touchdown_time"].to_numpy() == pytest.approx(params.init.h / exact, abs=0.05)


EXAMPLE = CASES / "dispersions" / "case01_mass_ca.toml"


def test_the_same_table_on_one_or_two_workers(small_case, client):
    """The example dispersions (mass, both canopies' C_A, h from 5000 ft, wind): 24 runs
    in chunks of 50 on a 1-worker cluster and of 5 on the 2-worker one are the same, bit
    for bit."""
    from distributed import Client, LocalCluster
    d = load_dispersions(EXAMPLE)
    two = run_study(small_case, d, 24, 3, client=client, chunk=5, stop_time=200.0)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                      dashboard_address=":0") as cluster, Client(cluster) as one_client:
        one = run_study(small_case, d, 24, 3, client=one_client, chunk=50, stop_time=200.0)
    pd.testing.assert_frame_equal(one, two, check_exact=True)
    assert two["run"].tolist() == list(range(24))
    assert (two["status"] == "ok").all() and two["landing_n"].std() > 10.0   # the wind


NEW_KINDS = """
["capsule.mass"]
dist = "lognormal"
mean = "9463 kg"
sigma = 0.03
["chute.CA"]
dist = "triangular"
low = 0.80
mode = 0.85
high = 0.90
independent = true
["init.h"]
dist = "truncnormal"
mean = "1000 ft"
std = "50 ft"
low = "900 ft"
high = "1100 ft"
["windfield.n"]
dist = "normal"
mean = "5 ft/s"
std = "3 ft/s"
["windfield.e"]
dist = "normal"
mean = "0 ft/s"
std = "3 ft/s"
["init.equilibrium"]
dist = "bernoulli"
p = 0.5
[[correlation]]
pair = ["windfield.n", "windfield.e"]
rho = 0.5
"""


@pytest.mark.slow
def test_the_new_distributions_on_one_or_two_workers(tmp_path, small_case, client):
    """Lognormal, triangular (per canopy), truncnormal, a correlated wind pair and a
    Bernoulli flag: 16 runs in chunks of 3 on the 2-worker cluster and of 50 on a
    1-worker one are the same, bit for bit; every sampled value is a column of
    runs.parquet, as sample() draws it (the flag as a Boolean), with its unit."""
    from distributed import Client, LocalCluster

    from parafmu.montecarlo.dispersions import sample
    d = dispersions(tmp_path, NEW_KINDS)
    two = run_study(small_case, d, 16, 8, client=client, chunk=3)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                      dashboard_address=":0") as cluster, Client(cluster) as one_client:
        one = run_study(small_case, d, 16, 8, client=one_client, chunk=50)
    pd.testing.assert_frame_equal(one, two, check_exact=True)
    assert (two["status"] == "ok").all()
    inputs = ["capsule.mass", "chute.1.CA", "chute.2.CA", "init.h", "windfield.n",
              "windfield.e", "init.equilibrium"]
    assert list(two.columns[2:9]) == inputs
    out = tmp_path / "study"
    write_study(two, d, out, "new distributions")
    back = pd.read_parquet(out / "runs.parquet")
    assert back["init.equilibrium"].dtype == bool
    assert set(back["init.equilibrium"]) == {True, False}
    for run in range(16):
        assert back.loc[run, inputs].to_dict() == sample(d, 8, run, 2)
    import json

    import pyarrow.parquet as pq
    units = json.loads(pq.read_schema(out / "runs.parquet").metadata[b"parafmu.units"])
    assert [units[c] for c in inputs] == ["kg", "1", "1", "m", "m/s", "m/s", "1"]


def test_failed_runs_are_rows_with_their_reason(tmp_path, small_case, client):
    d = dispersions(tmp_path, """
["chute.CA"]
dist = "normal"
mean = 6.0
std = 3.0
["init.h"]
dist = "uniform"
low = "500 ft"
high = "3000 ft"
""")
    table = run_study(small_case, d, 30, 5, client=client, chunk=7)
    assert table["run"].tolist() == list(range(30))
    for _, row in table.iterrows():
        ca, h = row["chute.CA"], row["init.h"]
        t_land = h / terminal_speed(small_case.params.with_values(
            {"chute[1].CA": min(max(ca, 0.1), 10), "chute[2].CA": min(max(ca, 0.1), 10)}),
            9463.25)
        if not 0.0 <= ca <= 10.0:
            assert row["status"].startswith("input out of range: chute[1].CA = ")
            assert "within 0 .. 10" in row["status"]
            assert np.isnan(row["touchdown_time"]) and np.isnan(row["peak_tension[1]"])
        elif t_land > 61.0:   # the stop time is 60 s
            assert row["status"].startswith("ground not reached by t = 60 s (h = ")
            assert np.isnan(row["touchdown_speed"]) and row["peak_tension[1]"] > 0
        elif t_land < 59.0:
            assert row["status"] == "ok"
    statuses = set(table["status"].str.split(":").str[0].str.split(" \\(").str[0])
    assert {"ok", "input out of range", "ground not reached by t = 60 s"} <= statuses
    out = tmp_path / "study"
    write_study(table, d, out, "failures")
    text = (out / "summary.md").read_text()
    assert "| input out of range |" in text
    assert f"{int((table['status'] == 'ok').sum())} landed" in text


def test_results_folder_whole_or_untouched(tmp_path, small_case, monkeypatch):
    from parafmu.montecarlo import figures
    d = dispersions(tmp_path, MASS)
    rows = [{"run": k, "status": "ok", "capsule.mass": 9000.0 + k, "touchdown_time": 29.0 + k,
             "touchdown_speed": 10.0 + 0.01 * k, "touchdown_horizontal_speed": 0.0,
             "landing_n": float(k), "landing_e": float(-k % 3), "peak_tension[1]": 4e4 + k,
             "peak_tension[2]": 4e4 - k, "max_swing": 0.01 * k, "max_flyout": 0.01 * k}
            for k in range(10)]
    table = pd.DataFrame(rows)
    table.attrs.update(case="x", seed=1, runs=10, n_chutes=2, step=0.1, stop_time=60.0)
    out = tmp_path / "study"
    out.mkdir()
    (out / "summary.md").write_text("an earlier study")
    monkeypatch.setattr(figures, "footprint", lambda *a: 1 / 0)
    with pytest.raises(ZeroDivisionError):
        write_study(table, d, out)
    assert [p.name for p in out.iterdir()] == ["summary.md"]
    assert (out / "summary.md").read_text() == "an earlier study"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.toml", "study"]  # no leftovers
    monkeypatch.undo()
    with umask(0o027):
        written = write_study(table, d, out)
    # staged in a private temporary folder, the files still have the umask's mode
    assert sorted(p.name for p in written) == sorted(p.name for p in out.iterdir())
    assert {mode(p) for p in written} == {0o640}
    back = pd.read_parquet(out / "runs.parquet")
    pd.testing.assert_frame_equal(back, table, check_exact=True)
    import json

    import pyarrow.parquet as pq
    units = json.loads(pq.read_schema(out / "runs.parquet").metadata[b"parafmu.units"])
    assert units["capsule.mass"] == "kg" and units["peak_tension[2]"] == "N"
    assert units["max_swing"] == "rad" and units["touchdown_speed"] == "m/s"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.slow
def test_an_existing_cluster_by_its_address(tmp_path, small_case, client):
    """``dask scheduler`` and ``dask worker`` started as processes on 127.0.0.1, reached by
    ``parafmu montecarlo --scheduler tcp://127.0.0.1:PORT``: the table is the
    LocalCluster's."""
    from parafmu.app.cli import main
    bin_dir = Path(sys.executable).parent
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = {**os.environ, "DASK_DISTRIBUTED__WORKER__DAEMON": "False"}
    scheduler = subprocess.Popen([bin_dir / "dask", "scheduler", "--host", "127.0.0.1",
                                  "--port", str(port), "--no-dashboard"], env=env,
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    worker = None
    try:
        worker = subprocess.Popen([bin_dir / "dask", "worker", address, "--nthreads", "1",
                                   "--nworkers", "1", "--host", "127.0.0.1", "--no-dashboard",
                                   "--local-directory", str(tmp_path / "worker")], env=env,
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        from distributed import Client
        deadline = time.monotonic() + 60
        while True:
            try:
                with Client(address, timeout="5s") as c:
                    c.wait_for_workers(1, timeout=60)
                break
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.5)
        disp = tmp_path / "d.toml"
        disp.write_text(EXAMPLE.read_text())
        out = tmp_path / "study"
        code = main(["montecarlo", str(small_case.path), "--dispersions", str(disp),
                     "--runs", "12", "--seed", "4", "--scheduler", address, "--chunk", "5",
                     "--stop-time", "200", "--out", str(out)])
        assert code == 0
    finally:
        for process in (worker, scheduler):
            if process is not None:
                process.terminate()
                process.wait(timeout=30)
    remote = pd.read_parquet(out / "runs.parquet")
    local = run_study(small_case, load_dispersions(disp), 12, 4, client=client, chunk=50,
                      stop_time=200.0)
    local.attrs = {}
    pd.testing.assert_frame_equal(remote, local, check_exact=True)
    assert sorted(p.name for p in out.iterdir()) == sorted(
        ["runs.parquet", "summary.md", "distributions.png", "footprint.png",
         "load_vs_input.png"])


@pytest.mark.parametrize("args, message", [
    (["--dispersions", "MISSING.toml"], "MISSING.toml: cannot be read"),
    (["--runs", "0"], "--runs 0: must be a whole number >= 1"),
    (["--seed", "-1"], "--seed -1: must be a whole number >= 0"),
    (["--scheduler", "tcp://127.0.0.1:1", "--workers", "2"], "--workers is for the local"),
    (["--out", "/nonexistent/dir/out"], "the folder /nonexistent/dir/ does not exist"),
])
def test_cli_errors_are_one_line(tmp_path, capsys, args, message):
    from parafmu.app.cli import main
    base = {"--dispersions": str(EXAMPLE), "--runs": "3", "--seed": "1",
            "--out": str(tmp_path / "o")}
    given = dict(zip(args[::2], args[1::2]))
    argv = ["montecarlo", str(CASES / "case01_constant_density.toml")]
    for key, value in {**base, **given}.items():
        argv += [key, value]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("parafmu montecarlo: error: ") and message in err[-1]
    assert not (tmp_path / "o").exists()


def test_the_example_dispersion_file_fits_case01():
    d = load_dispersions(EXAMPLE)
    assert [x.key for x in d] == ["capsule.mass", "chute.CA", "init.h", "windfield.n",
                                  "windfield.e"]
    from parafmu.montecarlo.dispersions import apply, sample
    case = load_case(CASES / "case01_constant_density.toml")
    drawn = sample(d, 1, 0, 2)
    params = apply(case.params, d, drawn)
    assert params.chutes[1].CA == drawn["chute.2.CA"]
    assert params.windfield.n == drawn["windfield.n"]


def test_peak_tension_per_reefed_stage(tmp_path):
    """A reefed canopy (30 % of its area until 3 s, filling in 1 s): the peak riser
    tension of each stage is the largest tension of the history in that stage, and the
    integrator's running peak (kept at every substep, here every step) is the larger of
    the two stages' — two bookkeepings that agree."""
    text = SMALL_CASE.replace('model = "rigid"', 'model = "elastic"').replace(
        'step = "0.1 s"', 'step = "0.01 s"').replace(
        'CA = 0.85                      # the appendix\'s C_Z',
        'CA = 0.85\nreef_stages = "one"\nreef1_ratio = 0.3\nreef1_CA = 0.85\n'
        'reef1_disreef = "3 s"\nreef1_fill_time = "1 s"')
    path = tmp_path / "reefed.toml"
    path.write_text(text)
    case = load_case(path)
    assert case.params.chutes[0].reef_stages == 1
    status, m = descend(case.params, case.stop_time, case.step, stages=1)
    assert status == "ok"
    with pytest.raises(DomainError) as info:
        Simulator(case.params).run(case.stop_time, case.step)
    history = info.value.partial
    for i in (1, 2):
        tension, stage = history[f"chute[{i}].tension"], history[f"chute[{i}].stage"]
        reefed, full = tension[stage == 1].max(), tension[stage == 2].max()
        assert m[f"peak_tension[{i}].stage1"] == reefed
        assert m[f"peak_tension[{i}].full"] == full
        assert m[f"peak_tension[{i}]"] == max(reefed, full)
        assert full > 1.5 * reefed      # the opening load after the disreef
        assert tension[-1] < 0.8 * full


def test_a_run_leaving_the_domain_or_raising_is_a_row(tmp_path, small_case, monkeypatch):
    """A non-finite state mid-run (made here by a simulator that says so after its
    first 10 steps) and an unexpected exception are rows with their reasons, the
    history's peaks kept; the other runs go on."""
    from parafmu.model.integrator import NON_FINITE
    from parafmu.montecarlo import descent, runner

    class Failing(Simulator):
        def run(self, stop_time, step):
            partial = Simulator.run(self, 10 * step, step)
            raise DomainError("step from t = 1 s over 0.1 s: a state or an output would "
                              "become non-finite", NON_FINITE, partial)

    monkeypatch.setattr(descent, "Simulator", Failing)
    status, m = descend(small_case.params, small_case.stop_time, small_case.step)
    assert status == ("left the domain: step from t = 1 s over 0.1 s: a state or an output "
                      "would become non-finite")
    assert np.isnan(m["touchdown_time"]) and m["peak_tension[1]"] > 4e4
    monkeypatch.undo()

    def sometimes(params, stop_time, step, stages=0):
        if params.capsule.mass > 9463.0:
            raise MemoryError("no memory left")
        return descend(params, stop_time, step, stages)

    monkeypatch.setattr(runner, "descend", sometimes)
    rows = runner.run_chunk(small_case.params, dispersions(tmp_path, MASS), 60.0, 0.1, 3,
                            list(range(6)))
    for row in rows:
        heavy = row["capsule.mass"] > 9463.0
        assert row["status"] == ("error: MemoryError: no memory left" if heavy else "ok")
        assert np.isnan(row["touchdown_speed"]) == heavy
    assert {row["status"] for row in rows} == {"ok", "error: MemoryError: no memory left"}
