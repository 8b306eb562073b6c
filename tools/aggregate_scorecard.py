"""Gather every figures/<paper>/scorecard.csv into figures/REPRODUCTION.md and refresh the README's blocks."""
from flexlib.config import repo_root
from flexlib.scorecard import aggregate

if __name__ == "__main__":
    print(aggregate(readme=repo_root() / "README.md"))
