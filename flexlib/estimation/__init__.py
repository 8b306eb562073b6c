"""What is inferred from sensors.

- :mod:`~flexlib.estimation.imu` — IMU inclination and deflection estimation (Paper D, Eqs. (D.4)-(D.11)), the
  names of its three modules in one place: :mod:`~flexlib.estimation.tilt` ((D.5), (D.6), Kalman),
  :mod:`~flexlib.estimation.imu_chain` ((D.7)-(D.11), (D.4), the fused chain) and
  :mod:`~flexlib.estimation.broad_study` (real BROAD recordings, beyond the thesis);
- :mod:`~flexlib.estimation.identify` — lumped beam parameters from tip tracks (Paper B, Eqs. (B.20)-(B.23));
- :mod:`~flexlib.estimation.modal_fit` — resonances and damping of a real recording (beyond the thesis);
- :mod:`~flexlib.estimation.vision` — camera tip tracking from a checkerboard (Paper B, Sec. B.3.2).
"""
from .._lazy import lazy_submodules

__getattr__, __dir__ = lazy_submodules(__name__, __path__)
