"""Wall time of the Paper A model comparison: TMM vs LPM, AMM and FEM at the resolution reaching 1 %.

The tables that `make figures` writes count cost in DOF only (byte-identical re-runs); wall times live here.
Prints, per structure, the time for the first three frequencies and the static deflection, as ratios to the TMM
in the same run, plus the time of the whole comparison (the issue's 60 s budget).
"""
import time

from _timing import best_of as _time
from flexlib.studies import comparison as cmp


def main():
    t0 = time.perf_counter()
    conv = cmp.convergence(fast=False)
    total = time.perf_counter() - t0
    win = cmp.winners(conv).set_index(["structure", "method"])
    runners = {"LPM": cmp.lpm_result, "AMM": cmp.amm_result, "FEM": cmp.fem_result}
    print(f"{'structure':>8} {'method':>6} {'n':>4} {'dof':>5} {'time':>10} {'/TMM':>7}")
    for name, s in cmp.structures().items():
        t_ref = _time(lambda: cmp.reference(s))
        print(f"{name:>8} {'TMM':>6} {'-':>4} {'-':>5} {t_ref * 1e3:8.2f}ms {1.0:7.2f}")
        for method, run in runners.items():
            n = win.loc[(name, method), "n_both"]
            if n == "":
                continue
            t = _time(lambda: run(s, int(n)))
            print(f"{name:>8} {method:>6} {int(n):4d} {win.loc[(name, method), 'dof_both']:5d} {t * 1e3:8.2f}ms "
                  f"{t / t_ref:7.2f}")
    print(f"whole comparison (all structures, methods, resolutions): {total:.1f} s (budget 60 s)")


if __name__ == "__main__":
    main()
