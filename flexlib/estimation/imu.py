"""IMU-based inclination and deflection estimation of Paper D (Eqs. (D.4)-(D.11)), plus a Kalman filter.

The names live in three modules, one concern each, and are all importable from here (``fl.imu``):
:mod:`~flexlib.estimation.tilt` (the log checks, (D.5), (D.6), the three-axis filter and the Kalman filter),
:mod:`~flexlib.estimation.imu_chain` (the readings (D.7)-(D.11), their compensation, (D.4), the low-pass and the
fused chain) and :mod:`~flexlib.estimation.broad_study` (the study on the real BROAD recordings and its figures).
The data-sheet figures (:class:`ImuNoise`, :data:`STIM300`) are those of :mod:`flexlib.lab`; the BROAD copy
under ``data/`` is written by ``write_broad_dataset`` of the ingest package (``flexlib/ingest/broad.py``).

Conventions (planar arm of Table D.1, base frame with ``Y_0`` pointing up):

* Link frame ``i`` is the DH frame at the end of link ``i`` (``x_i`` along the link, ``z_i`` the joint axis), so
  ``r_{i-1,i} = [l_i, 0, 0]`` in frame ``i`` and the IMU offset ``r_{i,ia}`` of Sec. D.4 points from the link's end
  back to the sensor (``x < 0``).
* The accelerometer frame is that of (D.11): ``^{ia}R_i`` maps link axes ``(x, y, z)`` to sensor axes
  ``(y, z, x)``. The sensor's x-axis is the joint axis, its y-axis points along the link, its z-axis is normal to
  the link in the plane of motion.
* Accelerometers measure specific force ``a - g``. With gravity ``g = [0, -9.81, 0]`` in the base frame the
  recursion starts from ``^0a_0 = [0, 9.81, 0]`` (D.7-D.11); a sensor at rest on a link at absolute angle
  ``phi = q_1 + ... + q_i`` then reads ``(0, g sin(phi), g cos(phi))``, so (D.5) ``theta = atan2(a_y, a_z)`` returns
  ``phi`` and the gyro's x-axis measures ``d(phi)/dt``. This is also the roll convention of the ``ahrs`` package
  (``roll = atan2(a_y, a_z)``, rate ``omega_x``), which the tests use as an independent reference.

Errata of Paper D found here are listed in :data:`ERRATA` (dicts with the keyword arguments of
``Scorecard.erratum``: ``where, thesis, correct, evidence``); the trajectory erratum is in
``flexlib.trajectory.ERRATA``.

Examples
--------
>>> import numpy as np
>>> round(inclination(9.81 * np.sin(0.3), 9.81 * np.cos(0.3)), 12)
0.3
"""
from __future__ import annotations

from flexlib.lab import STIM300_NOISE as STIM300
from flexlib.lab import ImuNoise

from .attitude import madgwick_imu, mahony_imu, quaternion_from_accelerometer, vertical_from_quaternion
from .broad_study import (BROAD_COLUMNS, BROAD_TRIALS, BROAD_WINDOW_S, BroadTrial, acceleration_magnitude,
                          broad_parameter_choice, broad_planar_estimates, broad_tilt_study, broad_trials,
                          kalman_noise_from_rest, plot_filter_comparison, plot_kalman_vs_complementary,
                          plot_tilt_vs_tau, reference_up)
from .imu_chain import (accelerometer_readings, compensate, deflection, estimate_inclination,
                        joint_induced_acceleration, joint_inclination, lowpass)
from .tilt import (angle_between, check_log, complementary_alpha, complementary_filter, inclination,
                   kalman_noise_from_spec, kalman_tilt, tilt_complementary)

__all__ = ["ERRATA", "ImuNoise", "STIM300", "check_log", "inclination", "complementary_alpha",
           "complementary_filter", "accelerometer_readings", "joint_induced_acceleration", "compensate",
           "joint_inclination", "deflection", "lowpass", "kalman_tilt", "kalman_noise_from_spec",
           "estimate_inclination", "BROAD_COLUMNS", "BROAD_TRIALS", "BROAD_WINDOW_S", "BroadTrial",
           "broad_trials", "reference_up", "tilt_complementary", "angle_between",
           "kalman_noise_from_rest", "broad_tilt_study", "broad_planar_estimates", "plot_tilt_vs_tau",
           "broad_parameter_choice", "plot_filter_comparison", "acceleration_magnitude", "madgwick_imu",
           "mahony_imu", "quaternion_from_accelerometer", "vertical_from_quaternion",
           "plot_kalman_vs_complementary"]

ERRATA = [
    dict(where="Eq. (D.5), cases a_z > 0 and a_z <= 0",
         thesis="2 arctan(a_y / sqrt(a_z^2 + a_y^2 + a_z)) and 2 arctan(sqrt(a_z^2 + a_y^2 - a_z) / a_y): "
                "a_z inside the square root",
         correct="2 arctan(a_y / (sqrt(a_z^2 + a_y^2) + a_z)) and 2 arctan((sqrt(a_z^2 + a_y^2) - a_z) / a_y), "
                 "i.e. atan2(a_y, a_z) mapped to (-pi, pi]",
         evidence="the half-angle identity needs the radius sqrt(a_y^2 + a_z^2) outside the root; at a_y = a_z = 1 "
                  "the printed form gives 60 deg instead of atan2 = 45 deg, and for |a| = 9.81 m/s^2 its error "
                  "over the circle reaches 23.7 deg (at +-43.6 and +-136.4 deg; tests/test_imu.py::"
                  "test_printed_d5_is_not_atan2 checks both numbers); the printed radicand adds m^2/s^4 to m/s^2, "
                  "so it is not even dimensionally consistent. Source caveat: the thesis is read from a text "
                  "transcription, which also drops accents elsewhere (the dot of 'angular acceleration' in the "
                  "prose before (D.7)); where the radical ends is exactly what a transcription can get wrong, so a "
                  "transcription error cannot be excluded and the printed PDF may be right"),
    dict(where="Eq. (D.9), first cross product",
         thesis="^i a_i = ^{i-1}R_i^T ^{i-1}a_{i-1} + ^i omega_i x ^i r_{i-1,i} + ^i omega_i x (^i omega_i x "
                "^i r_{i-1,i})",
         correct="the tangential term uses the angular ACCELERATION: ^i omegadot_i x ^i r_{i-1,i} (as in (D.10)); "
                 "the initial condition printed '^0 omega_0 = ^0 omega_0 = 0' likewise means ^0 omega_0 = "
                 "^0 omegadot_0 = 0",
         evidence="against the second time derivative of the forward kinematics of each sensor (central "
                   "differences) plus gravity, the corrected recursion agrees to < 1e-5 m/s^2 while the printed "
                   "one errs by up to 5.0 m/s^2 on the 1-s move of Sec. D.4; compensating with it leaves maximum "
                   "inclination errors of 9.7/17.4/26.4 deg on links 1/2/3, worse than no compensation "
                   "(7.7/10.9/19.9 deg), while the corrected recursion leaves < 1e-14 rad (noise-free readings; "
                   "tests/test_imu.py::test_printed_d9_fails_finite_differences checks each number); the printed "
                   "term is not even dimensionally an acceleration (rad/s x m). Source caveat: the thesis is read "
                   "from a text transcription, which keeps the dot in (D.8) and (D.10) but drops it in the prose "
                   "('angular acceleration (i omega_i)' before (D.7)) and in the initial condition, so a "
                   "transcription error cannot be excluded: the printed PDF may have the dot")]
