"""Writer of ``data/D_broad_imu``: three trials of the BROAD benchmark, trimmed (Beyond the thesis).

Recording: BROAD, the Berlin Robust Orientation Estimation Assessment Dataset, https://github.com/dlaidig/broad
(commit 7e2f818), files ``data_mat/<trial>.mat``: a myon aktos-t IMU (gyroscope and accelerometer at 285.7 Hz)
with the optical (OptiTrack) reference orientation, recorded by Kai Brands, converted by Daniel Laidig.

Licence: CC BY 4.0 (Creative Commons Attribution 4.0 International; full text in ``data/D_broad_imu/LICENSE``).
The copy is changed: trimmed in time (:data:`~flexlib.estimation.broad_study.BROAD_TRIALS`, 40 s windows),
magnetometer and optical position dropped, values rounded below the sensor resolution.

Citation: D. Laidig, M. Caruso, A. Cereatti, T. Seel. BROAD - A Benchmark for Robust Inertial Orientation
Estimation. *Data* 6(7):72, 2021. doi:10.3390/data6070072

The analysis reads the trimmed files with :func:`flexlib.estimation.broad_study.broad_trials`, never this module.
Usage, with a clone of the BROAD repository at ``<broad>`` (``metadata.json`` is kept by hand)::

    from flexlib.ingest.broad import write_broad_dataset
    write_broad_dataset("<broad>/data_mat", "data/D_broad_imu")
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import scipy.io as sio

from flexlib.checks import positive
from flexlib.estimation.broad_study import BROAD_COLUMNS, BROAD_TRIALS, BROAD_WINDOW_S
from flexlib.estimation.tilt import check_log
from flexlib.workbook.datasets import write_csv

__all__ = ["write_broad_dataset"]

_BROAD_FMT = ["%.4f"] * 7 + ["%.5f"] * 4 + ["%d"]    # below the sensor LSBs (1e-3 rad/s, 1e-3 m/s^2)


def write_broad_dataset(mat_dir, out_dir, trials=None, duration_s: float = BROAD_WINDOW_S) -> list[str]:
    """Trim BROAD ``data_mat/*.mat`` trials into CSV files (Beyond the thesis; how ``data/D_broad_imu`` was made).

    Parameters
    ----------
    mat_dir : path-like
        Folder with the BROAD ``.mat`` files (repository ``dlaidig/broad``, folder ``data_mat``).
    out_dir : path-like
        Dataset folder to write (CSV per trial; ``metadata.json`` is written by the caller).
    trials : dict, optional
        ``{trial id: window start (s)}``; default :data:`BROAD_TRIALS`.
    duration_s : float, optional
        Window length (s), > 0.

    Returns
    -------
    list of str
        Names of the files written.
    """
    trials = BROAD_TRIALS if trials is None else trials
    dur = positive("duration_s", duration_s)
    names = []
    for trial, start in trials.items():
        path = Path(mat_dir) / f"{trial}.mat"
        if not path.exists():
            raise ValueError(f"{path}: BROAD trial file missing")
        d = sio.loadmat(path, squeeze_me=True)
        fs = float(d["sampling_rate"])
        k0, n = int(round(start * fs)), int(round(dur * fs))
        sl = slice(k0, k0 + n)
        if k0 + n > len(d["imu_gyr"]):
            raise ValueError(f"{path}: window {start} s + {dur} s exceeds the trial")
        t = (k0 + np.arange(n)) / fs
        cols = dict(zip(BROAD_COLUMNS, [t, *d["imu_gyr"][sl].T, *d["imu_acc"][sl].T, *d["opt_quat"][sl].T,
                                        d["movement"][sl].astype(float)]))
        check_log(t, np.column_stack(list(cols.values())[1:]), BROAD_COLUMNS[1:], name=str(path))
        write_csv(Path(out_dir) / f"{trial}.csv", cols, fmt=_BROAD_FMT)
        names.append(f"{trial}.csv")
    return names
