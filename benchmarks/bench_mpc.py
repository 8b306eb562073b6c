"""MPC solve time per 1 ms sample (issue target: p99 <= 1 ms on the 2-core machine) over the benchmark's nominal
cases (every payload and start configuration, the circle once per distinct start, as the grid runs them), and the
time of the same loop under the LQR, in one run.

The timings are the controller's own per-sample wall times (filtered estimate, QP gradient, OSQP solve), kept by
:class:`flexlib.control.mpc.MPC` and summarised by ``run_case``; they never enter the tracked tables.
"""
import numpy as np

from flexlib.studies.benchmark.runner import distinct_configs, simulate_case, run_case
from flexlib.studies.benchmark.tasks import CONFIGS

TASKS = ("joint_large", "cart_short", "tip_impulse", "circle")


def main():
    simulate_case("mpc", "joint_small", 1.0, "D_start")               # warm-up (numba kernels, OSQP import)
    all_t, rows = [], []
    for task in TASKS:
        for payload in (0.0, 1.0, 2.0):
            for config in distinct_configs(task, list(CONFIGS)):
                sim = simulate_case("mpc", task, payload, config)
                t = np.asarray(sim["controller"].solve_times_s) * 1e3
                all_t.append(t)
                rows.append((task, payload, config, sim["stable"], t.size, sim["controller"].n_inexact))
    t = np.concatenate(all_t)
    stable = sum(r[3] for r in rows)
    print(f"MPC over {len(rows)} nominal cases ({stable} stable), {t.size} samples: per-sample solve median "
          f"{np.median(t):.3f} ms, p99 {np.percentile(t, 99):.3f} ms, max {t.max():.3f} ms (target p99 <= 1 ms); "
          f"{sum(r[5] for r in rows)} samples stopped before OSQP's tolerance; {int(np.sum(t > 1.0))} samples over 1 ms")
    for task in TASKS:
        tt = np.concatenate([a for a, r in zip(all_t, rows) if r[0] == task])
        print(f"  {task:12s} median {np.median(tt):.3f} ms  p99 {np.percentile(tt, 99):.3f} ms  max {tt.max():.3f} ms")
    for c in ("lqr", "mpc"):
        r = run_case(c, "joint_large", 1.0, "D_start")
        print(f"run_case({c!r}, 'joint_large', 1 kg, D_start): {r['wall_s']:.2f} s wall for a "
              f"5 s task ({5.0 / r['wall_s']:.1f}x real time, design included)")


if __name__ == "__main__":
    main()
