"""Speed of the Paper E pipeline: one CLIK solution (Fig. E.1, forward Euler at 1e-4 s, compiled) plus the 2 s
flexible response (E.8), and the robustness study over the self-motion manifold.

Targets (issue 17): one CLIK + 2 s flexible response <= 20 ms for LMJA and GMKE; the full robustness study over
16 configurations <= 10 s on two cores (issue 9 had 0.2 s and 60 s). Baselines measured in the same run: the same CLIK with the plain-numpy case equations
(``redundancy.case_acceleration``) in a Python Euler loop (timed on 0.1 s and scaled). Nothing here asserts a time.
"""
from __future__ import annotations

import tempfile
import time

import numpy as np

import flexlib as fl
from _timing import best_of
from flexlib.control import redundancy as R


def main(full_study: bool = True) -> dict:
    arm = fl.lab.three_link_arm()
    L, rigid = np.asarray(arm.length), R.rigid_arm(arm)
    q0 = R.self_motion(R.THESIS_X0, L, 0.3, -1)
    des = R.cartesian_quintic(R.THESIS_X0, R.THESIS_XF, R.THESIS_T_MOVE)
    model = fl.amm.AssumedModesModel(arm, n_modes=2, q_r0=q0)
    out = {}
    for method in ("LMJA", "GMKE"):
        st = R.CLIKSettings(method)
        run = lambda: R.clik(q0, des, R.THESIS_T_END, lengths=L, settings=st, rigid=rigid)   # noqa: E731
        res = run()
        model.simulate_prescribed(res.t, res.q, res.qd, res.qdd)      # warm-up (compile / load)
        t_clik = best_of(run)
        t_flex = best_of(lambda: model.simulate_prescribed(res.t, res.q, res.qd, res.qdd))

        def plain():
            x, xd, xdd = des(np.arange(1001) * 1e-4)
            q, qd = q0.copy(), np.zeros(3)
            for k in range(1000):
                a = R.case_acceleration(q, qd, x[k], xd[k], xdd[k], lengths=L, settings=st, rigid=rigid)
                q, qd = q + 1e-4 * qd, qd + 1e-4 * a
        t_plain = best_of(plain, repeat=1) * 20          # 1000 of the 20000 steps
        out[method] = {"clik_s": t_clik, "flex_s": t_flex, "total_s": t_clik + t_flex, "plain_clik_s": t_plain}
        print(f"{method}: CLIK (Euler 1e-4 s, 2 s) {t_clik * 1e3:.1f} ms (plain numpy {t_plain:.2f} s, "
              f"x{t_plain / t_clik:.0f}); flexible response RK4 1 ms {t_flex * 1e3:.1f} ms; total "
              f"{(t_clik + t_flex) * 1e3:.1f} ms (target <= 20 ms)")
    n_cfg = 16 if full_study else 4
    cases = R.robustness_cases(R.study_configs(n_cfg), methods=("LMJA", "LMKE", "GMKE", "LMEE"))
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as cache:       # a fresh sweep cache: every case is computed
        R.robustness_study(cases, scheduler=None if full_study else "serial",
                           **({"cache_dir": cache} if full_study else {}))
    wall = time.perf_counter() - t0
    out["study_s"] = wall
    print(f"robustness study, {n_cfg} configurations, {len(cases)} rows: {wall:.1f} s "
          f"({'Dask local cluster' if full_study else 'serial'}; target for 16 configurations <= 10 s on 2 cores)")
    return out


if __name__ == "__main__":
    import sys

    main(full_study="--quick" not in sys.argv)
