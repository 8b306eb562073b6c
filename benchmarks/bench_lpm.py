"""Cost of the lumped beam vs n_s (Paper B: "accuracy and computational cost increase with n_s").

Times a 1 s drop simulation (LSODA) and a static solve for several n_s; prints ratios to n_s = 2 measured in
the same run, next to the static-deflection error against Eq. (B.3).
"""
import time

import flexlib as fl
from _timing import best_of as _time
from flexlib.models.lpm import LumpedBeam


def main():
    beam = fl.lab.paper_b_beam()
    exact = beam.end_load_tip_deflection(4.5 * 9.81)
    base_sim = base_static = None
    print(f"{'n_s':>4} {'sim 1 s':>9} {'ratio':>6} {'static':>9} {'ratio':>6} {'defl. error':>12}")
    for n in (2, 5, 10, 20):
        lb = LumpedBeam(beam, n, segment_damping=2.2e-4 * 2 * beam.EI / (beam.length / n), tip_mass_kg=2.5)
        t_sim = _time(lambda: lb.drop_response(7.0, 2.5, t_end=1.0, dt=2e-3), repeat=1)
        t_st = _time(lambda: lb.static_tip_deflection(4.5, self_weight=False))
        base_sim = base_sim or t_sim
        base_static = base_static or t_st
        err = lb.static_tip_deflection(4.5, self_weight=False, linear=True) / exact - 1
        print(f"{n:4d} {t_sim:8.3f}s {t_sim / base_sim:6.1f} {t_st * 1e3:7.2f}ms {t_st / base_static:6.1f} {err:12.2e}")


if __name__ == "__main__":
    main()
