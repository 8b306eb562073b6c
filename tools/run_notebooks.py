"""Execute every notebook into build/notebooks/ (sources stay output-free) — the engine of `make figures`.

Usage: python tools/run_notebooks.py [--jobs N] [NOTEBOOK ...]   (default: every notebooks/*.ipynb)
The notebooks write figures/<paper>/ through flexlib.savefig / save_table / Scorecard.save.

The notebooks are independent (each reads and writes only its own paper's figures/<paper>/; the shared caches --
numba's, the generated model modules, the sweep cache -- are written by atomic replace, as under pytest-xdist),
so N of them run at once, longest first (default N: the number of cores, at most 2; ``--jobs 1`` or
``FLEXLIB_NOTEBOOK_JOBS=1`` runs them one after the other). Each notebook runs in its own kernel either way.
"""
from __future__ import annotations

import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from multiprocessing import get_context
from pathlib import Path

import nbformat
from nbclient import NotebookClient
from nbclient.exceptions import CellExecutionError

ROOT = Path(__file__).resolve().parent.parent


def notebooks(args: list[str]) -> list[Path]:
    if args:
        return [Path(a).resolve() for a in args]
    return sorted(p for p in (ROOT / "notebooks").glob("*.ipynb") if ".part" not in p.name)


def run(path: Path, out_dir: Path, timeout: int = 900) -> float:
    nb = nbformat.read(path, as_version=4)
    start = time.perf_counter()
    client = NotebookClient(nb, timeout=timeout, kernel_name="python3",
                            resources={"metadata": {"path": str(path.parent)}})
    try:
        client.execute()
    finally:
        out_dir.mkdir(parents=True, exist_ok=True)
        nbformat.write(nb, out_dir / path.name)
    return time.perf_counter() - start


#: Wall time of each notebook in a full run on the 2-core reference machine (s), to start the longest first.
_EXPECTED_S = {"F_camera_lidar_fusion": 124, "C_assumed_modes": 86, "B_lumped_parameter": 31,
               "D_deflection_compensation": 25, "E_redundancy_resolution": 22, "A_review": 16}


def _one(path: Path, out_dir: Path):
    """Run one notebook (in a worker process); (seconds, None) or (None, the error's tail)."""
    try:
        return run(path, out_dir), None
    except CellExecutionError as exc:
        return None, str(exc)[-2000:]


def _jobs(argv: list[str]) -> tuple[int, list[str]]:
    jobs = os.environ.get("FLEXLIB_NOTEBOOK_JOBS") or str(min(2, os.cpu_count() or 1))
    if "--jobs" in argv:
        i = argv.index("--jobs")
        if i + 1 >= len(argv):
            raise SystemExit("--jobs needs a number")
        jobs = argv[i + 1]
        argv = argv[:i] + argv[i + 2:]
    if not jobs.isdigit() or int(jobs) < 1:
        raise SystemExit(f"--jobs / FLEXLIB_NOTEBOOK_JOBS must be a whole number >= 1, got {jobs!r}")
    return int(jobs), argv


def main(argv: list[str]) -> int:
    jobs, argv = _jobs(argv)
    out_dir = ROOT / "build" / "notebooks"
    paths = sorted(notebooks(argv), key=lambda p: -_EXPECTED_S.get(p.stem, 60))
    failed = []
    start = time.perf_counter()

    def report(path, seconds, err):
        if err is None:
            print(f"[figures]   {path.name} done in {seconds:.0f} s -> build/notebooks/{path.name}", flush=True)
        else:
            failed.append(path.name)
            print(f"[figures]   {path.name} FAILED: {err}", flush=True)

    if jobs == 1 or len(paths) == 1:
        for path in paths:
            print(f"[figures] executing {path.relative_to(ROOT)} ...", flush=True)
            report(path, *_one(path, out_dir))
    else:
        print(f"[figures] executing {len(paths)} notebooks, {jobs} at a time: "
              + ", ".join(p.name for p in paths), flush=True)
        with ProcessPoolExecutor(max_workers=jobs, mp_context=get_context("spawn")) as pool:
            futures = {pool.submit(_one, path, out_dir): path for path in paths}
            for fut in as_completed(futures):
                report(futures[fut], *fut.result())
    print(f"[figures] all notebooks in {time.perf_counter() - start:.0f} s", flush=True)
    if failed:
        print(f"[figures] failed notebooks: {failed}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
