"""Execute every notebook into build/notebooks/ (sources stay output-free) — the engine of `make figures`.

Usage: python tools/run_notebooks.py [NOTEBOOK ...]   (default: every notebooks/*.ipynb)
The notebooks write figures/<paper>/ through flexlib.savefig / save_table / Scorecard.save.
"""
from __future__ import annotations

import sys
import time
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


def main(argv: list[str]) -> int:
    out_dir = ROOT / "build" / "notebooks"
    failed = []
    for path in notebooks(argv):
        print(f"[figures] executing {path.relative_to(ROOT)} ...", flush=True)
        try:
            seconds = run(path, out_dir)
            print(f"[figures]   done in {seconds:.0f} s -> build/notebooks/{path.name}", flush=True)
        except CellExecutionError as exc:
            failed.append(path.name)
            print(f"[figures]   FAILED: {str(exc)[-2000:]}", flush=True)
    if failed:
        print(f"[figures] failed notebooks: {failed}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
