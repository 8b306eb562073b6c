"""One runner for parameter sweeps on Dask, with a per-case disk cache (Beyond the thesis).

Every sweep of the workbook (the controller benchmark of Paper A, the Paper E robustness study, the Paper F accuracy
study, Paper C's configuration grids) is a list of *cases* -- dicts of plain values -- and a top-level function
``fn(**case) -> dict`` of results. :func:`run_sweep` evaluates the cases

* on a ``dask.distributed.LocalCluster`` on the loopback interface (default),
* on an existing cluster when a scheduler address is given (argument ``scheduler`` or the environment variable
  ``FLEXLIB_DASK_SCHEDULER``; start one with ``dask scheduler --host 127.0.0.1`` and
  ``dask worker tcp://127.0.0.1:8786``), or
* in-process, one case after the other (``scheduler="synchronous"`` or ``n_workers=0``), for debugging,

and returns one table row per case: the case columns, the result columns, ``ok`` and ``error``. A case that raises is
recorded (``ok=False`` with the error text) and the sweep goes on.

Each finished case is written at once to ``build/cache/sweeps/<name>/<key>.json``, where the key hashes the function
name, the case and the code version (by default a hash of the flexlib source files), so an interrupted sweep resumes
where it stopped and any edit of the library invalidates the cache. An entry whose JSON does not parse, whose
checksum does not match its content, or whose case differs from the one asked for is recomputed, never trusted.

Examples
--------
>>> import tempfile
>>> df = run_sweep(demo_case, [{"x": 1.0}, {"x": 2.0, "fail": True}], scheduler="synchronous",
...                cache_dir=tempfile.mkdtemp(), progress=False)
>>> df[["x", "y", "ok"]].to_dict("list")
{'x': [1.0, 2.0], 'y': [1.0, nan], 'ok': [True, False]}
>>> df["error"][1]
'ValueError: demo_case asked to fail at x=2.0'
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import platform
import re
import time
import traceback
from functools import lru_cache
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping

import numpy as np
from threadpoolctl import threadpool_limits

from flexlib.config import cache_dir as _cache_root
from flexlib.config import repo_root

__all__ = ["run_sweep", "save_results", "load_results", "case_key", "code_version", "library_versions",
           "SchedulerUnreachableError", "SCHEDULER_ENV", "demo_case"]

#: Infrastructure module (tests/test_docstrings.py holds it to the parameter rule only).
THESIS_SCOPE = "infrastructure"

#: Environment variable naming the scheduler of an existing Dask cluster (e.g. ``tcp://127.0.0.1:8786``).
SCHEDULER_ENV = "FLEXLIB_DASK_SCHEDULER"

#: Seconds to wait for an existing scheduler before giving up with :class:`SchedulerUnreachableError`.
CONNECT_TIMEOUT_S = 5.0

_RESERVED = ("ok", "error")
_SYNC = {"synchronous", "sync", "serial", "local-process", "inprocess", "in-process"}


class SchedulerUnreachableError(ConnectionError):
    """No Dask scheduler answered at the given address within the connect timeout (Beyond the thesis)."""


# --------------------------------------------------------------------------------------------- keys and versions

def _plain(value):
    """``value`` with numpy scalars/arrays turned into Python numbers/lists (JSON-ready)."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    return value


def _canonical(obj) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=True)


@lru_cache(maxsize=1)
def _source_hash() -> str:
    root = repo_root() / "flexlib"
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        if "__pycache__" in path.parts:
            continue
        digest.update(path.relative_to(root).as_posix().encode())
        digest.update(b"\0")
        digest.update(path.read_bytes())
        digest.update(b"\0")
    return digest.hexdigest()[:16]


def code_version() -> str:
    """A short hash of every flexlib source file: the default code version of a sweep cache key.

    Returns
    -------
    str
        16 hexadecimal digits; changes whenever any ``flexlib/**/*.py`` file changes (Beyond the thesis).
    """
    return _source_hash()


def _fn_name(fn: Callable) -> str:
    return f"{getattr(fn, '__module__', '?')}.{getattr(fn, '__qualname__', repr(fn))}"


def case_key(fn: Callable, case: Mapping, version: str) -> str:
    """The cache key of one case: a hash of the function name, the case and the code version.

    Parameters
    ----------
    fn : callable
        The sweep function (its module and qualified name enter the key).
    case : mapping
        Keyword arguments of ``fn`` (plain values).
    version : str
        Code version (see :func:`code_version`).

    Returns
    -------
    str
        24 hexadecimal digits (Beyond the thesis).
    """
    payload = _canonical({"fn": _fn_name(fn), "case": _plain(dict(case)), "code": str(version)})
    return hashlib.sha256(payload.encode()).hexdigest()[:24]


def library_versions() -> dict[str, str]:
    """Versions of Python and the libraries a sweep result depends on.

    Returns
    -------
    dict
        Package name -> version string (Beyond the thesis).
    """
    from importlib import metadata

    out = {"python": platform.python_version()}
    for dist in ("flexlib", "numpy", "scipy", "pandas", "numba", "control", "dask", "distributed"):
        try:  # read from the installed metadata: importing scipy/control here would cost seconds
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:  # pragma: no cover - optional package missing
            out[dist] = "not installed"
    return out


# --------------------------------------------------------------------------------------------- one case

def demo_case(x: float, *, fail: bool = False, marker: str | None = None, sleep_s: float = 0.0) -> dict:
    """A tiny sweep function for examples and tests: ``y = x**2``.

    Parameters
    ----------
    x : float
        Input value.
    fail : bool
        Raise ``ValueError`` instead of returning (to show how failures are recorded).
    marker : str or None
        If given, a file to which one line is appended per call (lets a test count the calls).
    sleep_s : float
        Seconds to sleep before returning (simulates work).

    Returns
    -------
    dict
        ``{"y": x**2}`` (Beyond the thesis).
    """
    if marker:
        with open(marker, "a") as fh:
            fh.write(f"{x}\n")
    if sleep_s:
        time.sleep(sleep_s)
    if fail:
        raise ValueError(f"demo_case asked to fail at x={x}")
    return {"y": float(x) ** 2}


def _run_one(fn: Callable, case: dict) -> dict:
    """Evaluate one case; never raises (the exception becomes ``ok=False`` with its text).

    The case runs with one BLAS/OpenMP thread wherever it runs (a Dask worker's nanny sets the same through
    ``OPENBLAS_NUM_THREADS=1``; an in-process run or a worker without a nanny would otherwise use every core), so a
    threaded reduction cannot make the in-process and the distributed result differ.
    """
    t0 = time.perf_counter()
    try:
        with threadpool_limits(limits=1):
            result = fn(**case)
        if not isinstance(result, Mapping):
            raise TypeError(f"sweep function {_fn_name(fn)} must return a dict, got {type(result).__name__}")
        result = _plain(dict(result))
        clash = sorted(set(result) & (set(case) | set(_RESERVED)))
        if clash:
            raise ValueError(f"result keys {clash} collide with case parameters or the columns ok/error")
        json.dumps(result, allow_nan=True)  # must be storable
        return {"ok": True, "error": "", "result": result, "compute_s": time.perf_counter() - t0}
    except Exception as exc:  # a failing case is data, not a crash of the sweep
        tb = traceback.extract_tb(exc.__traceback__)
        where = f" [{Path(tb[-1].filename).name}:{tb[-1].lineno}]" if tb else ""
        return {"ok": False, "error": f"{type(exc).__name__}: {exc}", "where": where, "result": {},
                "compute_s": time.perf_counter() - t0}


# --------------------------------------------------------------------------------------------- cache

def _entry_checksum(entry: Mapping) -> str:
    body = {k: v for k, v in entry.items() if k != "checksum"}
    return hashlib.sha256(_canonical(body).encode()).hexdigest()


def _write_entry(path: Path, key: str, case: dict, outcome: dict, version: str) -> None:
    entry = {"key": key, "case": case, "code_version": version, "ok": outcome["ok"], "error": outcome["error"],
             "result": outcome["result"]}
    entry["checksum"] = _entry_checksum(entry)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    # keys in the order the case function gave them (the checksum is order-free): a table assembled from the
    # cache then has the same columns, in the same order, as one computed afresh
    tmp.write_text(json.dumps(entry, allow_nan=True))
    os.replace(tmp, path)  # atomic: a crash never leaves half an entry under the real name


def _read_entry(path: Path, key: str, case: dict) -> dict | None:
    """The cached outcome, or None when missing or not trustworthy (bad JSON, checksum, key or case)."""
    if not path.exists():
        return None
    try:
        entry = json.loads(path.read_text())
        if (not isinstance(entry, dict) or entry.get("checksum") != _entry_checksum(entry)
                or entry.get("key") != key or entry.get("case") != case):
            raise ValueError("checksum/key/case mismatch")
        return {"ok": bool(entry["ok"]), "error": str(entry["error"]), "result": dict(entry["result"])}
    except (ValueError, KeyError, TypeError, UnicodeDecodeError):
        path.unlink(missing_ok=True)
        return None


# --------------------------------------------------------------------------------------------- schedulers

def _check_address(address: str) -> str:
    addr = address.strip()
    if "://" not in addr:
        addr = "tcp://" + addr
    if not re.fullmatch(r"(tcp|tls|inproc|ucx|ws|wss)://[^\s:/]+(:\d+)?/?", addr):
        raise ValueError(f"scheduler must be an address like 'tcp://127.0.0.1:8786', 'synchronous' or None, "
                         f"got {address!r}")
    return addr


def _unreachable(addr: str, why: str) -> SchedulerUnreachableError:
    return SchedulerUnreachableError(
        f"no Dask scheduler answered at {addr} within {CONNECT_TIMEOUT_S:g} s (scheduler argument or "
        f"${SCHEDULER_ENV}); start one with `dask scheduler --host 127.0.0.1` and `dask worker {addr}`, "
        f"or pass scheduler=None for a local cluster ({why})")


def _connect(address: str):
    """A ``distributed.Client`` on an existing scheduler, or a clear error within the connect timeout."""
    import socket

    from distributed import Client

    addr = _check_address(address)
    m = re.fullmatch(r"tcp://([^\s:/]+):(\d+)/?", addr)
    if m:  # plain TCP probe first: a refused or filtered port fails at once, without Dask's retry loop
        try:
            socket.create_connection((m.group(1), int(m.group(2))), timeout=CONNECT_TIMEOUT_S).close()
        except OSError as exc:
            raise _unreachable(addr, f"{type(exc).__name__}: {exc}") from None
    try:
        return Client(addr, timeout=f"{CONNECT_TIMEOUT_S}s", set_as_default=False)
    except Exception as exc:  # a timeout, or something that is not a Dask scheduler on that port
        raise _unreachable(addr, f"{type(exc).__name__}: {str(exc)[:200]}") from None


def _local_client(n_workers: int):
    from distributed import Client, LocalCluster

    cluster = LocalCluster(host="127.0.0.1", n_workers=n_workers, threads_per_worker=1, processes=True,
                           dashboard_address=None)
    return Client(cluster, set_as_default=False), cluster


def _progress_bar(total: int, initial: int, name: str, enabled: bool):
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, desc=name, unit="case", disable=not enabled, leave=False)


# --------------------------------------------------------------------------------------------- the runner

def run_sweep(fn: Callable[..., Mapping], cases: Iterable[Mapping], *, scheduler=None, n_workers: int | None = None,
              name: str = "sweep", cache_dir: str | Path | None = None, code_version: str | None = None,
              progress: bool = True, timeout_s: float | None = None):
    """Evaluate ``fn(**case)`` for every case, on Dask, with a resumable per-case disk cache (Beyond the thesis).

    Parameters
    ----------
    fn : callable
        A top-level (picklable) function ``fn(**case) -> dict`` of plain values (numbers, strings, lists).
    cases : iterable of mapping
        The cases: dicts of plain, JSON-serialisable values. Order is kept in the table.
    scheduler : None, str or distributed.Client
        ``None``: the cluster named by ``$FLEXLIB_DASK_SCHEDULER`` if set, else a new ``LocalCluster`` on
        127.0.0.1 (one single-threaded worker process per core). A string address (``"tcp://127.0.0.1:8786"``):
        that existing cluster (:class:`SchedulerUnreachableError` within 5 s if nobody answers).
        ``"synchronous"``: in-process, one case after the other. A ``distributed.Client``: used as is.
    n_workers : int or None
        Workers of the local cluster (default ``min(os.cpu_count(), number of cases to compute)``);
        ``0`` runs in-process like ``scheduler="synchronous"``. Ignored for an existing cluster.
    name : str
        Sweep name: the cache folder ``<cache_dir>/<name>/`` and the progress-bar label.
    cache_dir : str, Path or None
        Root of the cache (default ``build/cache/sweeps``).
    code_version : str or None
        Version string entering every cache key (default: :func:`code_version`, a hash of the flexlib sources).
    progress : bool
        Show a tqdm progress bar.
    timeout_s : float or None
        Wall-clock budget of the whole sweep; cases not finished by then are recorded with ``ok=False`` and an
        error ``"timeout"`` (and are not cached, so a rerun computes them).

    Returns
    -------
    pandas.DataFrame
        One row per case: case columns, result columns (union over cases, NaN where a case has none), ``ok``,
        ``error``. ``df.attrs`` holds ``name``, ``code_version``, ``versions`` (:func:`library_versions`),
        ``seeds`` (case values of parameters whose name contains "seed"), ``n_cases``, ``n_cached``,
        ``n_computed``, ``n_failed``, ``scheduler`` and ``wall_s``.

    Raises
    ------
    ValueError
        ``cases`` not a list of dicts of JSON-serialisable values, a bad ``n_workers``, ``timeout_s`` or scheduler
        string.
    SchedulerUnreachableError
        An explicit scheduler address did not answer within the connect timeout.
    """
    import pandas as pd

    if not callable(fn):
        raise ValueError(f"fn must be a callable fn(**case) -> dict, got {fn!r}")
    cases = [c for c in cases]
    for i, case in enumerate(cases):
        if not isinstance(case, Mapping):
            raise ValueError(f"cases[{i}] must be a dict of plain values, got {type(case).__name__}")
        bad = [k for k in case if k in _RESERVED or not isinstance(k, str)]
        if bad:
            raise ValueError(f"cases[{i}] uses reserved or non-string parameter names {bad}")
        try:
            json.dumps(_plain(dict(case)), allow_nan=True)
        except TypeError as exc:
            raise ValueError(f"cases[{i}] must hold plain JSON values (numbers, strings, lists): {exc}") from None
    cases = [_plain(dict(c)) for c in cases]
    if n_workers is not None and (isinstance(n_workers, bool) or not isinstance(n_workers, (int, np.integer))
                                  or n_workers < 0):
        raise ValueError(f"n_workers must be None or an integer >= 0, got {n_workers!r}")
    if timeout_s is not None and not (isinstance(timeout_s, (int, float)) and math.isfinite(timeout_s)
                                      and timeout_s > 0):
        raise ValueError(f"timeout_s must be None or a finite number > 0, got {timeout_s!r}")
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z0-9_.\-]+", name):
        raise ValueError(f"name must be a non-empty string of letters, digits, '_', '.', '-', got {name!r}")

    version = str(code_version) if code_version is not None else _source_hash()
    folder = (Path(cache_dir) if cache_dir is not None else _cache_root("sweeps")) / name
    folder.mkdir(parents=True, exist_ok=True)
    keys = [case_key(fn, c, version) for c in cases]
    outcomes: list[dict | None] = [_read_entry(folder / f"{k}.json", k, c) for k, c in zip(keys, cases)]
    todo = [i for i, o in enumerate(outcomes) if o is None]
    n_cached = len(cases) - len(todo)

    # which executor
    if scheduler is None and os.environ.get(SCHEDULER_ENV, "").strip():
        scheduler = os.environ[SCHEDULER_ENV].strip()
    in_process = n_workers == 0 or (isinstance(scheduler, str) and scheduler.strip().lower() in _SYNC)
    early_client = None
    if isinstance(scheduler, str) and not in_process:
        early_client = _connect(scheduler)  # fail fast on a bad address even when every case is cached
        if not todo:
            early_client.close()
            early_client = None
    t_start = time.perf_counter()
    deadline = None if timeout_s is None else t_start + float(timeout_s)
    kind = "synchronous" if in_process else ("local-cluster" if scheduler is None else "existing-cluster")

    def finish(i: int, outcome: dict) -> None:
        outcomes[i] = {"ok": outcome["ok"], "error": outcome["error"], "result": outcome["result"]}
        _write_entry(folder / f"{keys[i]}.json", keys[i], cases[i], outcome, version)

    bar = _progress_bar(len(cases), n_cached, name, progress)
    try:
        if todo and in_process:
            for i in todo:
                if deadline is not None and time.perf_counter() > deadline:
                    break
                finish(i, _run_one(fn, cases[i]))
                bar.update(1)
        elif todo:
            from distributed import Client, as_completed

            cluster = None
            own_client = True
            if isinstance(scheduler, Client):
                client, own_client = scheduler, False
            elif scheduler is None:
                nw = n_workers if n_workers is not None else max(1, min(os.cpu_count() or 1, len(todo)))
                client, cluster = _local_client(int(nw))
            else:
                client = early_client
            try:
                futures = {client.submit(_run_one, fn, cases[i], key=f"{name}-{keys[i]}", pure=False): i
                           for i in todo}
                remaining = None if deadline is None else max(0.0, deadline - time.perf_counter())
                try:
                    for fut in as_completed(list(futures), loop=client.loop, timeout=remaining):
                        i = futures[fut]
                        try:
                            finish(i, fut.result())
                        except Exception as exc:  # worker died, task lost: recorded, not cached
                            outcomes[i] = {"ok": False, "error": f"{type(exc).__name__}: {exc}", "result": {}}
                        bar.update(1)
                except TimeoutError:
                    pass
                finally:
                    client.cancel([f for f in futures if not f.done()])
            finally:
                if own_client:
                    client.close()
                if cluster is not None:
                    cluster.close()
    finally:
        bar.close()

    rows = []
    n_failed = 0
    for case, outcome in zip(cases, outcomes):
        if outcome is None:
            outcome = {"ok": False, "error": f"timeout: not finished within timeout_s={timeout_s}", "result": {}}
        n_failed += not outcome["ok"]
        rows.append({**case, **outcome["result"], "ok": outcome["ok"], "error": outcome["error"]})
    case_cols = list(dict.fromkeys(k for c in cases for k in c))
    result_cols = list(dict.fromkeys(k for r in rows for k in r if k not in case_cols and k not in _RESERVED))
    df = pd.DataFrame(rows, columns=case_cols + result_cols + list(_RESERVED))
    df["ok"] = df["ok"].astype(bool)
    df["error"] = df["error"].fillna("").astype(str)
    seeds = {k: sorted({_canonical(c[k]) for c in cases if k in c}) for k in case_cols if "seed" in k.lower()}
    df.attrs.update({
        "name": name, "code_version": version, "function": _fn_name(fn), "versions": library_versions(),
        "seeds": {k: [json.loads(v) for v in vals] for k, vals in seeds.items()},
        "n_cases": len(cases), "n_cached": n_cached, "n_computed": len(cases) - n_cached - sum(
            o is None for o in outcomes), "n_failed": n_failed, "scheduler": kind,
        "wall_s": time.perf_counter() - t_start})
    return df


# --------------------------------------------------------------------------------------------- results on disk

_VOLATILE = ("wall_s", "n_cached", "n_computed", "scheduler")


def save_results(df, path: str | Path, *, float_format: str = "%.10g") -> Path:
    """Write a sweep table to Parquet (``.parquet``) or CSV (``.csv``) plus a sidecar ``<stem>.meta.json``.

    The sidecar holds the sweep's ``attrs`` without run-dependent entries (wall time, cache counts), so writing
    the same results twice gives byte-identical files.

    Parameters
    ----------
    df : pandas.DataFrame
        A table from :func:`run_sweep` (its ``attrs`` carry versions and seeds).
    path : str or Path
        Output file; the suffix selects the format.
    float_format : str
        printf format of floats in CSV output.

    Returns
    -------
    Path
        The table's path (Beyond the thesis).
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".parquet", ".csv"):
        raise ValueError(f"path must end in .parquet or .csv, got {str(path)!r}")
    path.parent.mkdir(parents=True, exist_ok=True)
    meta = _plain({k: v for k, v in dict(df.attrs).items() if k not in _VOLATILE})
    meta["columns"] = [str(c) for c in df.columns]
    meta["n_rows"] = int(len(df))
    out = df.copy()
    out.attrs = {}  # pandas would store attrs (with the wall time) inside the Parquet file
    if suffix == ".parquet":
        out.to_parquet(path, index=False)
    else:
        out.to_csv(path, index=False, float_format=float_format)
    path.with_name(path.stem + ".meta.json").write_text(
        json.dumps(meta, indent=1, sort_keys=True, allow_nan=True) + "\n")
    return path


def load_results(path: str | Path):
    """Read a table written by :func:`save_results`, with its sidecar metadata in ``df.attrs``.

    Parameters
    ----------
    path : str or Path
        The ``.parquet`` or ``.csv`` file.

    Returns
    -------
    pandas.DataFrame
        The table (Beyond the thesis).

    Raises
    ------
    FileNotFoundError
        The table does not exist (message names the file).
    ValueError
        The table or its sidecar cannot be parsed (message names the file).
    """
    import pandas as pd

    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"sweep results {path} do not exist")
    try:
        df = pd.read_parquet(path) if path.suffix.lower() == ".parquet" else pd.read_csv(path, keep_default_na=True)
    except Exception as exc:
        raise ValueError(f"sweep results {path} cannot be read: {exc}") from None
    if "error" in df.columns:
        err = df["error"].astype(object)
        df["error"] = err.where(err.notna(), "").astype(str)
    side = path.with_name(path.stem + ".meta.json")
    if side.exists():
        try:
            df.attrs.update(json.loads(side.read_text()))
        except ValueError as exc:
            raise ValueError(f"sweep metadata {side} is not valid JSON: {exc}") from None
    return df
