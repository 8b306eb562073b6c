"""The shared Dask sweep runner (flexlib.sweep): real clusters on 127.0.0.1, no mocks."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from flexlib.workbook.sweep import SCHEDULER_ENV, SchedulerUnreachableError, case_key, code_version, demo_case, load_results, run_sweep, save_results

CASES = [{"x": float(x)} for x in (0.5, 1.0, 1.5, 2.0, 2.5, 3.0)]


def _calls(marker: Path) -> int:
    return len(marker.read_text().splitlines()) if marker.exists() else 0


@pytest.fixture(scope="module")
def cluster():
    """One real two-worker LocalCluster on the loopback interface, shared by the tests of this module."""
    from distributed import LocalCluster

    with LocalCluster(host="127.0.0.1", n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as lc:
        yield lc.scheduler_address


def test_default_local_cluster_matches_in_process(tmp_path):
    """scheduler=None starts its own LocalCluster; the table equals the in-process run row for row."""
    cases = CASES + [{"x": 4.0, "fail": True}]
    dist = run_sweep(demo_case, cases, n_workers=1, cache_dir=tmp_path / "a", progress=False)
    sync = run_sweep(demo_case, cases, scheduler="synchronous", cache_dir=tmp_path / "b", progress=False)
    assert dist.attrs["scheduler"] == "local-cluster" and sync.attrs["scheduler"] == "synchronous"
    assert list(dist.columns) == ["x", "fail", "y", "ok", "error"]
    assert dist.equals(sync)
    np.testing.assert_allclose(dist["y"][:6], np.array([c["x"] for c in CASES]) ** 2)
    assert dist.attrs["versions"]["dask"] and dist.attrs["code_version"] == sync.attrs["code_version"]


def test_failing_case_is_recorded_and_sweep_continues(tmp_path, cluster):
    cases = [{"x": 1.0}, {"x": 2.0, "fail": True}, {"x": 3.0}]
    df = run_sweep(demo_case, cases, scheduler=cluster, cache_dir=tmp_path, progress=False)
    assert df["ok"].tolist() == [True, False, True]
    assert "ValueError" in df["error"][1] and "x=2.0" in df["error"][1]
    assert np.isnan(df["y"][1]) and df["y"][2] == 9.0
    assert df.attrs["n_failed"] == 1


def test_interrupted_sweep_resumes_from_cache(tmp_path, cluster):
    """A sweep stopped by its time budget keeps the finished cases; the rerun computes only the rest."""
    marker = tmp_path / "calls.txt"
    cases = [{"x": float(i), "marker": str(marker), "sleep_s": 0.3} for i in range(8)]
    first = run_sweep(demo_case, cases, scheduler="synchronous", cache_dir=tmp_path, progress=False,
                      timeout_s=0.5)
    done = int(first["ok"].sum())
    assert 1 <= done < len(cases)
    assert first["error"][~first["ok"]].str.startswith("timeout").all()
    calls_before = _calls(marker)
    second = run_sweep(demo_case, cases, scheduler=cluster, cache_dir=tmp_path, progress=False)
    assert second["ok"].all() and second.attrs["n_cached"] == done
    assert _calls(marker) - calls_before == len(cases) - done  # only the missing cases ran
    third = run_sweep(demo_case, cases, scheduler=cluster, cache_dir=tmp_path, progress=False)
    assert _calls(marker) - calls_before == len(cases) - done  # nothing ran again
    assert third.equals(second)


def test_corrupted_cache_entry_is_recomputed(tmp_path):
    marker = tmp_path / "calls.txt"
    cases = [{"x": float(i), "marker": str(marker)} for i in range(4)]
    run_sweep(demo_case, cases, scheduler="synchronous", cache_dir=tmp_path, name="c", progress=False)
    assert _calls(marker) == 4
    entries = {case_key(demo_case, c, code_version()): c for c in cases}
    files = sorted((tmp_path / "c").glob("*.json"))
    assert {f.stem for f in files} == set(entries)
    files[0].write_text('{"truncated": ')  # broken JSON
    tampered = json.loads(files[1].read_text())
    tampered["result"]["y"] = -1.0  # valid JSON, wrong checksum
    files[1].write_text(json.dumps(tampered))
    df = run_sweep(demo_case, cases, scheduler="synchronous", cache_dir=tmp_path, name="c", progress=False)
    assert _calls(marker) == 6  # exactly the two bad entries were recomputed
    np.testing.assert_allclose(df["y"], [0.0, 1.0, 4.0, 9.0])
    assert df.attrs["n_cached"] == 2


def test_code_version_enters_the_key(tmp_path):
    marker = tmp_path / "calls.txt"
    cases = [{"x": 1.0, "marker": str(marker)}]
    for version in ("v1", "v1", "v2"):
        run_sweep(demo_case, cases, scheduler="synchronous", cache_dir=tmp_path, code_version=version,
                  progress=False)
    assert _calls(marker) == 2


def test_unreachable_scheduler_fails_fast(tmp_path):
    """A closed loopback port: a clear error naming the address, no hang (generous bound, not a speed test)."""
    t0 = time.monotonic()
    with pytest.raises(SchedulerUnreachableError, match=r"127\.0\.0\.1:9.*dask scheduler"):
        run_sweep(demo_case, [{"x": 7.0}], scheduler="tcp://127.0.0.1:9", cache_dir=tmp_path, progress=False)
    assert time.monotonic() - t0 < 20.0


@pytest.mark.parametrize("kwargs, match", [
    ({"scheduler": "not an address"}, "scheduler"),
    ({"n_workers": -1}, "n_workers"),
    ({"timeout_s": 0}, "timeout_s"),
    ({"name": "a/b"}, "name"),
])
def test_bad_arguments(tmp_path, kwargs, match):
    with pytest.raises(ValueError, match=match):
        run_sweep(demo_case, [{"x": 1.0}], cache_dir=tmp_path, progress=False, **kwargs)


def test_bad_cases(tmp_path):
    with pytest.raises(ValueError, match=r"cases\[1\]"):
        run_sweep(demo_case, [{"x": 1.0}, 3], cache_dir=tmp_path, scheduler="synchronous")
    with pytest.raises(ValueError, match=r"cases\[0\].*plain JSON"):
        run_sweep(demo_case, [{"x": object()}], cache_dir=tmp_path, scheduler="synchronous")
    with pytest.raises(ValueError, match="reserved"):
        run_sweep(demo_case, [{"ok": 1}], cache_dir=tmp_path, scheduler="synchronous")


def test_save_results_round_trip_and_byte_identical(tmp_path):
    cases = [{"x": 1.0, "seed": 3}, {"x": 2.0, "seed": 4}]
    df = run_sweep(demo_case_seeded, cases, scheduler="synchronous", cache_dir=tmp_path, progress=False)
    assert df.attrs["seeds"] == {"seed": [3, 4]}
    for suffix in (".csv", ".parquet"):
        p1 = save_results(df, tmp_path / f"r1{suffix}")
        again = run_sweep(demo_case_seeded, cases, scheduler="synchronous", cache_dir=tmp_path, progress=False)
        p2 = save_results(again, tmp_path / f"r2{suffix}")
        assert p1.read_bytes() == p2.read_bytes()
        assert (tmp_path / "r1.meta.json").read_text() == (tmp_path / "r2.meta.json").read_text()
        back = load_results(p1)
        np.testing.assert_allclose(back["y"], df["y"], rtol=1e-9)
        assert back.attrs["versions"]["numpy"] == np.__version__
    with pytest.raises(ValueError, match="parquet or .csv"):
        save_results(df, tmp_path / "r.xlsx")
    with pytest.raises(FileNotFoundError, match="missing.csv"):
        load_results(tmp_path / "missing.csv")


def demo_case_seeded(x: float, seed: int) -> dict:
    return {"y": float(np.random.default_rng(seed).normal() + x)}


def test_cli_cluster_matches_in_process(tmp_path, monkeypatch):
    """`dask scheduler` + `dask worker` on 127.0.0.1 as a user would start them; via the env variable too."""
    from distributed import Client

    bindir = Path(sys.executable).parent
    sched_file = tmp_path / "scheduler.json"
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    procs = [subprocess.Popen([str(bindir / "dask"), "scheduler", "--host", "127.0.0.1", "--port", "0",
                               "--no-dashboard", "--scheduler-file", str(sched_file)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)]
    try:
        for _ in range(300):
            if sched_file.exists() and sched_file.stat().st_size:
                break
            time.sleep(0.1)
        address = json.loads(sched_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        for _ in range(2):  # two single-threaded workers (no nanny: one process each, lighter under test)
            procs.append(subprocess.Popen([str(bindir / "dask"), "worker", address, "--host", "127.0.0.1",
                                           "--nthreads", "1", "--no-nanny", "--no-dashboard"],
                                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env))
        with Client(address, timeout="10s", set_as_default=False) as client:
            client.wait_for_workers(2, timeout=120)  # generous: the test machine is shared
        cases = CASES + [{"x": 9.0, "fail": True}]
        remote = run_sweep(demo_case, cases, scheduler=address, cache_dir=tmp_path / "r", progress=False)
        monkeypatch.setenv(SCHEDULER_ENV, address)
        via_env = run_sweep(demo_case, cases, cache_dir=tmp_path / "e", progress=False)
        local = run_sweep(demo_case, cases, n_workers=0, cache_dir=tmp_path / "l", progress=False)
        assert remote.attrs["scheduler"] == via_env.attrs["scheduler"] == "existing-cluster"
        assert remote.equals(local) and via_env.equals(local)
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in reversed(procs):
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()


def _unsorted_keys(x: float) -> dict:
    return {"z_last_alphabetically": x, "a_first_alphabetically": -x, "m": 2 * x}


def test_columns_are_in_the_same_order_computed_and_from_cache(tmp_path):
    cases = [{"x": 1.0}, {"x": 2.0}]
    fresh = run_sweep(_unsorted_keys, cases, scheduler="synchronous", cache_dir=tmp_path, progress=False)
    cached = run_sweep(_unsorted_keys, cases, scheduler="synchronous", cache_dir=tmp_path, progress=False)
    assert cached.attrs["n_cached"] == 2
    assert list(fresh.columns) == list(cached.columns)
    assert list(fresh.columns).index("z_last_alphabetically") < list(fresh.columns).index("a_first_alphabetically")
