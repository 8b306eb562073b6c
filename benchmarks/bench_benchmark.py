"""Speed of the controller benchmark (issue 11): closed loop vs real time, grid throughput with 1 and 2 workers,
and the ModeTable lookup (issue 17: the compiled scalar ``at`` against a plain-numpy bilinear baseline and
scipy's RegularGridInterpolator, plus the 10 deg grid's accuracy against the direct clamped-mass solution).
Ratios in one run; nothing asserts a time.
``python benchmarks/bench_benchmark.py --no-grid`` skips the Dask part (the 16-case grid on 1 and 2 workers and the
full nominal grid on 2).
"""
from __future__ import annotations

import math
import sys
import tempfile
import time

import numpy as np

import flexlib as fl
from _timing import best_of, best_per_call


def closed_loop_speed() -> None:
    """One 5 s closed loop at 1 kHz per controller: the compiled loop alone, ``run_case`` end to end, and the same
    PD law as a Python controller on the same loop (the baseline). Targets: loop >= 100x, end to end >= 50x."""
    B = fl.benchmark
    task = B.Task("hold5", "joint", duration_s=5.0, move_s=2.0, joint_delta=tuple(np.radians([10, -10, 10])))
    for name in B.CONTROLLERS:
        sim = B.simulate_case(name, task, 2.0, "D_start")   # compiles (or loads) the kernels once
        model, ctrl, sensor = sim["truth_model"], sim["controller"], sim["sensor"]
        y0 = np.r_[sim["run"].q[0], sim["run"].qd[0]]

        def run():
            ctrl.reset()
            sensor.reset()
            fl.control.loop.closed_loop(model, ctrl, 5.0, y0, Ts=1e-3, sensor=sensor, torque_limit=sim["limits"])

        loop = best_of(run, 3)
        e2e = best_of(lambda: B.run_case(name, task, 2.0, "D_start"), 3)
        line = (f"{name:13s} 5 s at 1 kHz: compiled loop {loop * 1e3:6.1f} ms = {5.0 / loop:5.0f}x real time "
                f"(target >= 100x); run_case end to end {e2e * 1e3:6.1f} ms = {5.0 / e2e:4.0f}x (target >= 50x)")
        if name == "pd":
            py = lambda t, m: ctrl(t, m)                      # noqa: E731 -- same law, called from Python
            py.__qualname__ = "python-pd"
            ctrl.reset()
            slow = best_of(lambda: (ctrl.reset(), fl.control.loop.closed_loop(
                model, py, 5.0, y0, Ts=1e-3, sensor=sensor, torque_limit=sim["limits"])), 3)
            line += f"; Python controller on the same loop {slow * 1e3:.0f} ms (ratio {slow / loop:.1f})"
        print(line)


def _plain_at(tab, q2: float, q3: float) -> list:
    """Baseline: the same bilinear lookup in plain Python + numpy on the table's public arrays (data, boundary)."""
    step = math.radians(tab.step_deg)
    last = tab.grid_deg.size - 2
    u = ((q2 + math.pi) % (2 * math.pi)) / step
    w = ((q3 + math.pi) % (2 * math.pi)) / step
    a, b = min(int(u), last), min(int(w), last)
    fa, fb = u - a, w - b
    c = ((1 - fa) * (1 - fb), (1 - fa) * fb, fa * (1 - fb), fa * fb)

    def blend(arr):
        return c[0] * arr[a, b] + c[1] * arr[a, b + 1] + c[2] * arr[a + 1, b] + c[3] * arr[a + 1, b + 1]

    out = []
    for i in range(3):
        m_D, J_D, M_D = blend(tab.boundary[i]).tolist()
        out.append(fl.modes.ModeSample(**{f: blend(tab.data[f][i]) for f in tab.data}, m_D=m_D, J_D=J_D, M_D=M_D))
    return out


def lookup_speed() -> None:
    """ModeTable.at (scalar, 10 deg grid): compiled vs a plain-numpy baseline and scipy, and the grid's accuracy."""
    from scipy.interpolate import RegularGridInterpolator

    arm = fl.lab.three_link_arm(2.0)
    t0 = time.perf_counter()
    tab = fl.modes.ModeTable(arm, n_modes=2, step_deg=10.0)
    build = time.perf_counter() - t0
    g = np.deg2rad(tab.grid_deg)
    interp = {f: RegularGridInterpolator((g, g), np.moveaxis(tab.data[f], 0, 2)) for f in tab.data}
    rng = np.random.default_rng(0)
    pts = rng.uniform(-math.pi, math.pi, (500, 2))
    floats = [(float(q2), float(q3)) for q2, q3 in pts]
    for q2, q3 in floats[:20]:
        for s, r in zip(tab.at(q2, q3), _plain_at(tab, q2, q3)):
            for f in s._fields:
                np.testing.assert_allclose(getattr(s, f), getattr(r, f), rtol=1e-12, atol=1e-15)

    def scipy_at(q2, q3):
        p = np.array([q2, q3])                             # inside [-pi, pi] already
        for f in interp:
            interp[f](p)

    t = best_per_call({"at": tab.at, "freq": tab.freq_hz_at, "plain": lambda q2, q3: _plain_at(tab, q2, q3)},
                      floats[:100], 40)
    t_at, t_freq, t_plain = t["at"], t["freq"], t["plain"]
    t_at_np = best_per_call({"at": tab.at}, pts[:100], 40)["at"]      # rows of an array: numpy float64 angles
    t_sp = best_per_call({"scipy": scipy_at}, floats[:20], 5)["scipy"]
    t_vec = best_of(lambda: tab.at(pts[:, 0], pts[:, 1]), 7) / len(pts)
    print(f"ModeTable 10 deg build {build:.1f} s")
    print(f"  at (scalar, Python floats)   : {t_at * 1e6:6.2f} us   [target <= 5 us]")
    print(f"  at (numpy float64 angles)    : {t_at_np * 1e6:6.2f} us")
    print(f"  plain numpy baseline         : {t_plain * 1e6:6.1f} us   (ratio {t_plain / t_at:.1f}x)")
    print(f"  scipy interpolators          : {t_sp * 1e6:6.0f} us   (ratio {t_sp / t_at:.0f}x)")
    print(f"  freq_hz_at {t_freq * 1e6:.2f} us; vectorised at {t_vec * 1e6:.2f} us/lookup")
    worst = 0.0
    for q2, q3 in pts[:12]:
        direct = np.array([m.freq_hz for m in fl.modes.arm_modes(arm, [0.0, q2, q3], 2)])
        worst = max(worst, float(np.max(np.abs(tab.freq_hz_at(q2, q3) - direct) / direct)))
    print(f"10 deg grid: largest relative frequency error off the grid (12 random configurations) "
          f"{worst * 100:.3f} % (issue: 0.3 %)")


def grid_throughput() -> None:
    """Cases per second of a small grid on a LocalCluster with 1 and 2 workers (cache disabled by fresh dirs)."""
    B = fl.benchmark
    kw = dict(controllers=["pd", "ct", "zv", "lqr"], tasks=["tip_impulse", "joint_small"], payloads=[0.0, 2.0],
              configs=["D_start"], progress=False)
    n = 16
    for workers in (1, 2):
        t0 = time.perf_counter()
        df = B.run_grid(n_workers=workers, cache_dir=tempfile.mkdtemp(), name=f"bench{workers}", **kw)
        wall = time.perf_counter() - t0
        print(f"grid of {n} cases, LocalCluster {workers} worker(s): {wall:.1f} s wall incl. start-up and "
              f"compiles = {n / wall:.2f} cases/s; median case {np.median(df['wall_s']):.2f} s")


def full_grid() -> None:
    """The whole nominal grid of ``make benchmark`` (``FULL_GRID``) on a 2-worker LocalCluster, fresh sweep cache.

    Target (issue 17): <= 60 s. Also the wall time per controller summed over its cases (where the time goes)."""
    B = fl.benchmark
    t0 = time.perf_counter()
    df = B.run_grid(**B.report.FULL_GRID, n_workers=2, cache_dir=tempfile.mkdtemp(), name="bench_full", progress=False)
    wall = time.perf_counter() - t0
    per = df.groupby("controller")["wall_s"].sum().sort_values(ascending=False)
    print(f"full nominal grid, {len(df)} cases, LocalCluster 2 workers, fresh cache: {wall:.1f} s wall incl. start-up "
          f"= {len(df) / wall:.2f} cases/s (target <= 60 s); case time summed per controller (s): "
          + ", ".join(f"{k} {v:.1f}" for k, v in per.items()))


def main() -> None:
    """Run the benchmark timings (printed)."""
    closed_loop_speed()
    lookup_speed()
    if "--no-grid" not in sys.argv:
        grid_throughput()
        full_grid()


if __name__ == "__main__":
    main()
