"""Gather every figures/<paper>/scorecard.csv into figures/REPRODUCTION.md and refresh the README's blocks.

Usage: python tools/aggregate_scorecard.py [--no-readme]
    --no-readme   write figures/REPRODUCTION.md only (README.md untouched) and print the summary table
"""
import sys

from flexlib.config import repo_root
from flexlib.workbook.scorecard import aggregate

if __name__ == "__main__":
    args = sys.argv[1:]
    if any(a != "--no-readme" for a in args):
        sys.exit(f"unknown argument(s) {args}; usage: aggregate_scorecard.py [--no-readme]")
    no_readme = "--no-readme" in args
    out = aggregate(readme=None if no_readme else repo_root() / "README.md")
    print(out)
    if no_readme:
        lines = out.read_text().splitlines()
        start = next(i for i, line in enumerate(lines) if line.startswith("| paper | rows"))
        end = next(i for i in range(start, len(lines)) if not lines[i].startswith("|"))
        print("\n".join(lines[start:end]))
