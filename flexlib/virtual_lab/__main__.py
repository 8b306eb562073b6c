"""``python -m flexlib.virtual_lab [--only NAME ...] [--seed N] [--manifest-only]``: regenerate the datasets."""
from __future__ import annotations

import argparse
import shutil
import sys
import time

from ..config import data_dir
from flexlib.workbook.datasets import write_manifest
from . import generators, write_index


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m flexlib.virtual_lab", description=__doc__)
    parser.add_argument("--only", nargs="+", metavar="MODULE", help="generator modules to run (default: all)")
    parser.add_argument("--seed", type=int, default=20220101, help="base random seed (default %(default)s)")
    parser.add_argument("--manifest-only", action="store_true", help="only rewrite data/MANIFEST.sha256")
    args = parser.parse_args(argv)
    root = data_dir()
    root.mkdir(parents=True, exist_ok=True)
    if not args.manifest_only:
        gens = generators()
        chosen = args.only or sorted(gens)
        unknown = sorted(set(chosen) - set(gens))
        if unknown:
            parser.error(f"unknown generator module(s) {unknown}; available: {sorted(gens)}")
        for name in chosen:
            start = time.perf_counter()
            print(f"[virtual_lab] {name}: generating ...", flush=True)
            written = gens[name](root, args.seed)
            print(f"[virtual_lab] {name}: wrote {', '.join(written)} in {time.perf_counter() - start:.1f} s",
                  flush=True)
    readme = write_index(root)
    manifest = write_manifest(root)
    total = sum(p.stat().st_size for p in root.rglob("*") if p.is_file())
    print(f"[virtual_lab] manifest {manifest} ({total / 2**20:.1f} MB in data/)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
