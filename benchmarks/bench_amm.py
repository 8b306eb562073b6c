"""Speed of the assumed-modes model (Paper C): RHS of (C.61), RK4 runs, energy-accurate runs, derivation, scaling.

Every compiled timing is printed next to a plain-numpy baseline measured in the same run (the same generated
code run as plain Python plus ``numpy.linalg.solve``). Targets of the issue are printed beside the measurements;
nothing here asserts a time. ``python benchmarks/bench_amm.py --compiled-scaling`` also compiles every size of
the n = 2..6, n_f = 1..3 grid with numba (slow: one compile per size).
"""
from __future__ import annotations

import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

import flexlib as fl
from _timing import best_of
from flexlib.models.amm import symbolic


def arm_n(n_links: int):
    """An n-link arm made by cycling the three lab links (sections, hubs) of Table C.1/C.2 (benchmark only)."""
    a = fl.lab.three_link_arm()
    cyc = lambda t: tuple(t[i % 3] for i in range(n_links))   # noqa: E731
    return replace(a, length=cyc(a.length), width=cyc(a.width), height=cyc(a.height), wall=cyc(a.wall),
                   rho_A=cyc(a.rho_A), EI=cyc(a.EI), link_mass=cyc(a.link_mass), J_link=cyc(a.J_link),
                   hub_masses_kg=cyc(a.hub_masses_kg), hub_inertias=cyc(a.hub_inertias),
                   damping_ratio=cyc(a.damping_ratio), joint_friction=cyc(a.joint_friction))


def _plain_rhs(model):
    """Baseline: generated code as plain Python + numpy.linalg.solve."""
    gen = model.generated
    N = model.N
    M, c, g = np.empty((N, N)), np.empty(N), np.empty(N)

    def f(t, y, tau=np.zeros(N)):
        q, qd = y[:N], y[N:]
        gen.mcg(q, qd, model.params, M, c, g)
        qdd = np.linalg.solve(M, tau - c - g - model.k_diag * q - model.d_diag * qd)
        return np.concatenate([qd, qdd])

    return f


def main(compiled_scaling: bool = False):
    arm = fl.lab.three_link_arm()
    print("building 3-link, 2-mode model (numba kernels; first run compiles, later runs load the disk cache)")
    t0 = time.perf_counter()
    model = fl.amm.AssumedModesModel(arm, 2, structural_damping=False)
    y0 = model.initial_state(q_f=[0, 0, 0, 0, 0.1, 0.002])
    model.simulate(0.01, y0, energies=False)
    print(f"  build + first compiled run: {time.perf_counter() - t0:.2f} s")
    N = model.N
    fast = model.kernels
    out, tau = np.empty(2 * N), np.zeros(N)
    plain = _plain_rhs(model)
    np.testing.assert_allclose(plain(0, y0), model.rhs(0, y0), rtol=1e-10, atol=1e-9)

    # 1. one RHS evaluation of (C.61)
    n_call = 20000
    t_call = best_of(lambda: [fast.rhs(y0, tau, model.theta, out) for _ in range(n_call)], 3) / n_call
    t_plain = best_of(lambda: [plain(0, y0) for _ in range(500)], 3) / 500
    r = model.simulate(2.0, y0, dt=1e-3, energies=False)
    t_rk4 = best_of(lambda: model.simulate(2.0, y0, dt=1e-3, energies=False), 5)
    t_in_loop = t_rk4 / (4 * 2000)
    print("\n1. one RHS evaluation of (C.61) (M, c, g, Cholesky solve), 3 links x 2 modes   [target <= 5 us]")
    print(f"   compiled, inside the RK4 loop : {t_in_loop * 1e6:7.2f} us")
    print(f"   compiled, called from Python  : {t_call * 1e6:7.2f} us")
    print(f"   plain numpy baseline          : {t_plain * 1e6:7.1f} us   (ratio {t_plain / t_in_loop:.0f}x)")

    # 2. 2 s free vibration with RK4 at 1 ms
    t_plain_run = best_of(lambda: fl.simulate.rk4(plain, y0, 0.1, 1e-3), 1) * 20
    print("\n2. 2 s free vibration, RK4 at 1 ms (2000 steps)                               [target <= 20 ms]")
    print(f"   compiled loop                 : {t_rk4 * 1e3:7.1f} ms")
    print(f"   plain numpy baseline          : {t_plain_run * 1e3:7.0f} ms  (0.1 s run x 20; ratio "
          f"{t_plain_run / t_rk4:.0f}x)")

    # 3. 2 s with total-energy drift <= 1e-4
    print("\n3. 2 s with total-energy drift <= 1e-4                                          [target <= 100 ms]")
    print("   drift_T = max|E - E0| / max T (datum-free),  drift_E0 = max|E - E0| / E0 (U_g = 0 at the start height)")
    for dt in (2.5e-4, 2e-4, 1.25e-4, 1e-4):
        t_run = best_of(lambda: model.simulate(2.0, y0, dt=dt, energies=False), 3)
        res = model.simulate(2.0, y0, dt=dt)
        E = res.energies["total"]
        print(f"   RK4 h = {dt * 1e3:5.3f} ms compiled : {t_run * 1e3:7.1f} ms   drift_T {res.energy_drift():.1e}   "
              f"drift_E0 {np.max(np.abs(E - E[0])) / abs(E[0]):.1e}")
    model.simulate(0.01, y0, dt=5e-4, method="rk8", energies=False)              # warm-up (compile)
    for dt in (6.25e-4, 5e-4, 4e-4):
        t_run = best_of(lambda: model.simulate(2.0, y0, dt=dt, method="rk8", energies=False), 3)
        res = model.simulate(2.0, y0, dt=dt, method="rk8")
        E = res.energies["total"]
        print(f"   RK8 (DOP853 tableau, fixed) h = {dt * 1e3:5.3f} ms : {t_run * 1e3:7.1f} ms   "
              f"drift_T {res.energy_drift():.1e}   drift_E0 {np.max(np.abs(E - E[0])) / abs(E[0]):.1e}")
    model.simulate(0.01, y0, dt=1e-3, method="DOP853", rtol=1e-8, atol=1e-10)    # warm-up (compile)
    t_ref = time.perf_counter()
    ref = model.simulate(2.0, y0, dt=1e-3, method="DOP853", rtol=1e-8, atol=1e-10)
    t_ref = time.perf_counter() - t_ref
    print(f"   scipy DOP853 rtol 1e-8 + compiled RHS : {t_ref * 1e3:6.0f} ms   drift_T {ref.energy_drift():.1e}   "
          f"({ref.info['nfev']} RHS calls)")
    print(f"   (thesis RK4 1 ms for comparison: drift_T {model.simulate(2.0, y0).energy_drift():.1e})")

    # 4. symbolic derivation and cache
    t_cold = best_of(lambda: symbolic.generate_source(symbolic.derive(3, 2)), 2)
    code = ("import time; t = time.perf_counter(); from flexlib.amm import symbolic; "
            "m = symbolic.load_generated(3, 2); print(time.perf_counter() - t)")
    t_load = float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout)
    code2 = ("import time, numpy as np; import flexlib as fl; arm = fl.lab.three_link_arm(); "
             "t = time.perf_counter(); m = fl.amm.AssumedModesModel(arm, 2); m.rhs(0, np.zeros(18)); "
             "print(time.perf_counter() - t)")
    t_jit = float(subprocess.run([sys.executable, "-c", code2], capture_output=True, text=True, check=True).stdout)
    print("\n4. symbolic model, 3 links x 2 modes                      [targets: cold <= 10 s, cache load <= 1 s]")
    print(f"   cold derivation + code generation : {t_cold:6.2f} s")
    print(f"   cache load (fresh process)        : {t_load * 1e3:6.1f} ms")
    print(f"   model build incl. modes + numba cache load + first call (fresh process): {t_jit:.2f} s")

    # 5. 6 links x 3 modes: derivable and simulable
    arm6 = arm_n(6)
    t0 = time.perf_counter()
    sym6 = symbolic.derive(6, 3)
    src6 = symbolic.generate_source(sym6)
    t_d6 = time.perf_counter() - t0
    m6 = fl.amm.AssumedModesModel(arm6, 3, backend="python", structural_damping=False)
    y6 = m6.initial_state(q_f=np.r_[np.zeros(15), 0.01, 0.0, 0.0])
    t0 = time.perf_counter()
    r6 = m6.simulate(0.05, y6, dt=1e-4, method="rk4")
    t_s6 = time.perf_counter() - t0
    t0 = time.perf_counter()
    m6c = fl.amm.AssumedModesModel(arm6, 3, modes=m6.modes, structural_damping=False)
    m6c.simulate(1e-3, y6, dt=1e-4, energies=False)
    t_c6 = time.perf_counter() - t0
    r6c = m6c.simulate(1.0, y6, dt=1e-4)
    print("\n5. 6 links x 3 modes (N = 24)")
    print(f"   cold derivation + code generation: {t_d6:.2f} s ({src6.count(chr(10))} lines)")
    print(f"   0.05 s RK4 (h = 0.1 ms) plain Python: {t_s6:.2f} s, energy drift_T {r6.energy_drift():.1e}")
    print(f"   numba build (compile on first run, disk cache later): {t_c6:.1f} s; 1 s RK4 (h = 0.1 ms) compiled: "
          f"{r6c.wall_s:.2f} s ({r6c.wall_s / 4e4 * 1e6:.1f} us per RHS), drift_T {r6c.energy_drift():.1e}")

    # 5b. the new simulation modes: closed loop at 1 kHz and prescribed joint motion (E.8)
    closed_loop_and_prescribed(arm)

    # 6. scaling grid
    print("\n6. scaling: n = 2..6, n_f = 1..3 (cold derivation, RHS cost)")
    print(f"   {'n':>2} {'n_f':>3} {'N':>3} {'derive':>8} {'codegen':>8} {'lines':>6} {'RHS plain':>10}"
          + (f" {'RHS numba':>10} {'compile':>8}" if compiled_scaling else ""))
    rows = []
    for n in range(2, 7):
        armn = arm_n(n)
        for nf in (1, 2, 3):
            t0 = time.perf_counter()
            s = symbolic.derive(n, nf)
            t1 = time.perf_counter()
            src = symbolic.generate_source(s)
            t2 = time.perf_counter()
            mdl = fl.amm.AssumedModesModel(armn, nf, backend="python")
            yy = np.zeros(2 * mdl.N)
            f = _plain_rhs(mdl)
            t_pl = best_of(lambda: f(0, yy), 20)
            row = [n, nf, mdl.N, t1 - t0, t2 - t1, src.count("\n"), t_pl]
            extra = ""
            if compiled_scaling:
                t0 = time.perf_counter()
                mc = fl.amm.AssumedModesModel(armn, nf, modes=mdl.modes)
                mc.rhs(0, yy)
                t_comp = time.perf_counter() - t0
                r_ = mc.simulate(0.2, yy, dt=1e-4, energies=False)
                t_nb = r_.wall_s / (4 * 2000)
                row += [t_nb, t_comp]
                extra = f" {t_nb * 1e6:8.2f}us {t_comp:7.1f}s"
            rows.append(row)
            print(f"   {n:2d} {nf:3d} {mdl.N:3d} {t1 - t0:7.2f}s {t2 - t1:7.2f}s {src.count(chr(10)):6d} "
                  f"{t_pl * 1e6:8.0f}us" + extra)
    rows = np.array(rows)
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fl.use_style()
    fig, axs = plt.subplots(1, 2, figsize=(10, 3.8))
    for nf in (1, 2, 3):
        sel = rows[:, 1] == nf
        axs[0].semilogy(rows[sel, 0], rows[sel, 3] + rows[sel, 4], "o-", label=f"$n_f$ = {nf}")
        axs[1].semilogy(rows[sel, 0], rows[sel, 6] * 1e6, "o-", label=f"plain, $n_f$ = {nf}")
        if compiled_scaling:
            axs[1].semilogy(rows[sel, 0], rows[sel, 7] * 1e6, "s--", label=f"numba, $n_f$ = {nf}")
    axs[0].set(xlabel="number of links n", ylabel="derivation + codegen (s)", title="cold symbolic derivation")
    axs[1].set(xlabel="number of links n", ylabel="one RHS evaluation (µs)", title="cost of (C.61)")
    for ax in axs:
        ax.legend(fontsize=8)
    fig.tight_layout()
    out_dir = fl.config.repo_root() / "build" / "bench"
    out_dir.mkdir(parents=True, exist_ok=True)
    import pandas as pd
    cols = ["n", "n_f", "N", "derive_s", "codegen_s", "lines", "rhs_plain_s"] + (["rhs_numba_s", "compile_s"]
                                                                                 if compiled_scaling else [])
    pd.DataFrame(rows, columns=cols).to_csv(out_dir / "amm_derivation_cost.csv", index=False)
    fig.savefig(out_dir / "amm_scaling.png", dpi=110)
    print("   table + figure (timings, not tracked):", out_dir / "amm_derivation_cost.csv", out_dir / "amm_scaling.png")


def closed_loop_and_prescribed(arm):
    """Closed loop (trivial Python PD at Ts = 1 ms, 5 s) and prescribed motion (2 s) speeds.

    3 x 3 modes needs 4 RK4 steps per 1 ms sample: its third link modes are beyond RK4's stability limit at 1 ms.
    """
    print("\n5b. closed loop at 1 kHz (Python PD, RK4) and prescribed joint motion (E.8)")
    for nf, sub, target_x in ((2, 1, 50), (3, 4, 10)):
        m = fl.amm.AssumedModesModel(arm, nf)
        N = m.N
        goal = np.array([0.5, -0.3, 0.2])

        def pd(t, y):
            return 60.0 * (goal - y[:3]) - 4.0 * y[N:N + 3]

        m.simulate_closed_loop(pd, 0.01, m.initial_state(), substeps=sub)          # compile / cache load
        c0 = time.process_time()
        t_cl = best_of(lambda: m.simulate_closed_loop(pd, 5.0, m.initial_state(), substeps=sub), 3)
        c_cl = (time.process_time() - c0) / 3
        print(f"   3 links x {nf} modes, 5 s at Ts = 1 ms, {sub} RK4 step(s) per sample: {t_cl * 1e3:7.1f} ms wall "
              f"= {5.0 / t_cl:5.0f}x real time (CPU {c_cl * 1e3:.0f} ms = {5.0 / c_cl:.0f}x)   [target >= {target_x}x]")
    m = fl.amm.AssumedModesModel(arm, 2)
    t = np.arange(2001) * 1e-3
    s_ = np.clip(t / 0.5, 0, 1)
    prof = 10 * s_**3 - 15 * s_**4 + 6 * s_**5
    dprof = np.where(t < 0.5, (30 * s_**2 - 60 * s_**3 + 30 * s_**4) / 0.5, 0.0)
    ddprof = np.where(t < 0.5, (60 * s_ - 180 * s_**2 + 120 * s_**3) / 0.25, 0.0)
    d = np.array([0.6, -0.4, 0.3])
    QR, QDR, QDDR = np.outer(prof, d), np.outer(dprof, d), np.outer(ddprof, d)
    m.simulate_prescribed(t[:11], QR[:11], QDR[:11], QDDR[:11])                       # compile / cache load
    t_p = best_of(lambda: m.simulate_prescribed(t, QR, QDR, QDDR), 3)
    print(f"   prescribed quintic, 2 s on a 1 ms grid, RK4: {t_p * 1e3:7.1f} ms wall")


if __name__ == "__main__":
    main(compiled_scaling="--compiled-scaling" in sys.argv)
