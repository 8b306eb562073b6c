"""Tilt estimation on real recordings: three trials of the BROAD benchmark (Beyond the thesis).

The trimmed trials under ``data/D_broad_imu`` (written by ``flexlib/ingest/broad.py``, which no analysis
imports) are read and checked by :func:`broad_trials`; :func:`broad_tilt_study` scores (D.5), (D.6), its
three-axis form (with and without an acceleration-magnitude gate), the Kalman filter of
:mod:`flexlib.estimation.tilt` and the six-axis Madgwick and Mahony filters the IMU community uses
(:mod:`flexlib.estimation.attitude`, equal to the pinned ``ahrs`` to rounding) against the optical reference;
:func:`broad_parameter_choice` picks one parameter per filter across the trials (as the BROAD benchmark does) and
the per-trial best beside it; three figures show the result.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flexlib.checks import positive

from .attitude import madgwick_imu, mahony_imu, vertical_from_quaternion
from .tilt import (_series, _wrap, angle_between, check_log, complementary_alpha, complementary_filter, inclination,
                   kalman_tilt, tilt_complementary)

__all__ = ["BROAD_COLUMNS", "BROAD_TRIALS", "BROAD_WINDOW_S", "BroadTrial", "broad_trials", "reference_up",
           "kalman_noise_from_rest", "broad_tilt_study", "broad_planar_estimates", "plot_tilt_vs_tau",
           "plot_kalman_vs_complementary", "broad_parameter_choice", "plot_filter_comparison", "BROAD_TAUS",
           "MADGWICK_GAINS", "MAHONY_KP", "ACC_GATE", "acceleration_magnitude"]

BROAD_COLUMNS = ["time_s", "gyr_x_rad_s", "gyr_y_rad_s", "gyr_z_rad_s", "acc_x_m_s2", "acc_y_m_s2", "acc_z_m_s2",
                 "quat_w", "quat_x", "quat_y", "quat_z", "movement"]
#: Trials stored in ``data/D_broad_imu`` and the start (s, trial time) of each window: 10 s of rest before the
#: movement phase BROAD marks, then 30 s of motion; windows free of optical dropouts (NaN quaternions).
BROAD_TRIALS = {"02_undisturbed_slow_rotation_B": 30.1, "07_undisturbed_fast_rotation_B": 16.5,
                "16_undisturbed_fast_translation_B": 25.3}
BROAD_WINDOW_S = 40.0
#: parameter grids of :func:`broad_tilt_study`: tau of (D.6) (s), Madgwick's beta (rad/s), Mahony's k_P (1/s, k_I = 0)
BROAD_TAUS = (0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0)
MADGWICK_GAINS = (0.002, 0.005, 0.01, 0.02, 0.033, 0.05, 0.1, 0.2, 0.5)
MAHONY_KP = (0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0)
#: relative tolerance of the acceleration-magnitude gate: the accelerometer is used only within 1 +- ACC_GATE g
ACC_GATE = 0.05


@dataclass(frozen=True)
class BroadTrial:
    """One trimmed BROAD trial (Beyond the thesis: real IMU data with an optical reference).

    Parameters
    ----------
    trial : str
        BROAD trial id (e.g. ``"02_undisturbed_slow_rotation_B"``).
    t : numpy.ndarray, shape (K,)
        Time since the start of the original trial (s).
    gyr : numpy.ndarray, shape (K, 3)
        Gyroscope (rad/s), IMU frame.
    acc : numpy.ndarray, shape (K, 3)
        Accelerometer specific force (m/s^2), IMU frame.
    quat : numpy.ndarray, shape (K, 4)
        Optical reference orientation of the IMU w.r.t. ENU, unit quaternion (w, x, y, z).
    movement : numpy.ndarray of bool, shape (K,)
        BROAD's movement-phase mask (errors are evaluated where True).
    fs : float
        Sampling rate (Hz).
    """

    trial: str
    t: np.ndarray
    gyr: np.ndarray
    acc: np.ndarray
    quat: np.ndarray
    movement: np.ndarray
    fs: float

    @property
    def dt(self) -> float:
        """Sample period (s)."""
        return 1.0 / self.fs


def broad_trials(dataset="D_broad_imu") -> dict:
    """The trimmed BROAD trials of a dataset, checked by :func:`check_log` (Beyond the thesis).

    Parameters
    ----------
    dataset : str or flexlib.datasets.Dataset, optional
        Dataset name (loaded with ``fl.datasets.load``, checksums verified) or an open dataset.

    Returns
    -------
    dict of str to BroadTrial
        One entry per trial listed in the dataset's ``metadata.json`` (``trials``), in that order.
    """
    from flexlib.workbook import datasets

    ds = datasets.load(dataset) if isinstance(dataset, str) else dataset
    fs = float(ds.meta["sampling_rate_hz"])
    out = {}
    for trial in ds.meta["trials"]:
        name = f"{trial}.csv"
        cols = ds.csv(name, required=BROAD_COLUMNS)
        t, d = check_log(cols["time_s"], np.column_stack([cols[c] for c in BROAD_COLUMNS[1:]]), BROAD_COLUMNS[1:],
                         name=str(ds.path / name))
        if np.abs(np.diff(t) * fs - 1.0).max() > 1e-2:
            raise ValueError(f"{ds.path / name}: time stamps are not uniform at {fs} Hz")
        q = d[:, 6:10] / np.linalg.norm(d[:, 6:10], axis=1, keepdims=True)
        out[trial] = BroadTrial(trial, t, d[:, 0:3], d[:, 3:6], q, d[:, 10] > 0.5, fs)
    return out


def reference_up(quat) -> np.ndarray:
    """The vertical (ENU ``z``) in IMU coordinates from an orientation quaternion (Beyond the thesis).

    Parameters
    ----------
    quat : array_like, shape (K, 4)
        IMU-to-ENU unit quaternions (w, x, y, z), as BROAD's ``opt_quat``.

    Returns
    -------
    numpy.ndarray, shape (K, 3)
        Unit vector ``R^T e_z``: the direction an ideal accelerometer at rest points (the third row of ``R``).
    """
    w, x, y, z = _series("quat", quat, ndim=2).T
    return np.column_stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)])


def kalman_noise_from_rest(trial: "BroadTrial", *, rest_s: float = 8.0, bias_time_s: float = 100.0):
    """Kalman noise parameters of one trial from its own data, without the reference (Beyond the thesis).

    For an IMU without a data sheet at hand (BROAD's myon aktos-t): ``q_angle = sigma_w^2 T_s`` from the gyro-x
    scatter in the first ``rest_s`` seconds (the rest phase), ``q_bias = (|mean gyro x at rest|)^2 / T_B`` and
    ``r_angle`` = the scatter of the accelerometer inclination at rest plus the mean square of
    ``(|a| - g_rest) / g_rest`` over the whole trial, an angle proxy of the external acceleration computed from the
    accelerometer alone.

    Parameters
    ----------
    trial : BroadTrial
        The recording.
    rest_s : float, optional
        Length of the initial rest phase used (s), > 0.
    bias_time_s : float, optional
        ``T_B`` (s) of the bias random walk, > 0.

    Returns
    -------
    dict
        ``q_angle``, ``q_bias``, ``r_angle`` for :func:`kalman_tilt`.
    """
    n = int(positive("rest_s", rest_s) * trial.fs)
    if n < 10 or trial.movement[:n].any():
        raise ValueError(f"rest_s = {rest_s} s: the first {n} samples of {trial.trial} must be at rest")
    gx = trial.gyr[:n, 0]
    th = inclination(trial.acc[:n, 1], trial.acc[:n, 2])
    g_rest = np.linalg.norm(trial.acc[:n], axis=1).mean()
    ext = (np.linalg.norm(trial.acc, axis=1) - g_rest) / g_rest
    return dict(q_angle=float(gx.var() * trial.dt),
                q_bias=float(max(abs(gx.mean()), 1e-6) ** 2 / positive("bias_time_s", bias_time_s)),
                r_angle=float(th.var() + np.mean(ext ** 2)))


def _stats(err_rad, mask):
    e = np.degrees(np.abs(err_rad[mask]))
    return dict(rms_deg=float(np.sqrt(np.mean(e ** 2))), p95_deg=float(np.percentile(e, 95)), max_deg=float(e.max()))


def acceleration_magnitude(trial: "BroadTrial", *, rest_s: float = 8.0) -> np.ndarray:
    """``|a| / g_rest`` of every sample, with ``g_rest`` the mean magnitude in the rest phase (Beyond the thesis).

    Parameters
    ----------
    trial : BroadTrial
        The recording.
    rest_s : float, optional
        Length of the initial rest phase (s), > 0.

    Returns
    -------
    numpy.ndarray, shape (K,)
        The accelerometer magnitude in units of the rest reading (1 at rest, several under shaking).
    """
    n = int(positive("rest_s", rest_s) * trial.fs)
    if n < 10 or trial.movement[:n].any():
        raise ValueError(f"rest_s = {rest_s} s: the first {n} samples of {trial.trial} must be at rest")
    return np.linalg.norm(trial.acc, axis=1) / np.linalg.norm(trial.acc[:n], axis=1).mean()


def broad_tilt_study(dataset="D_broad_imu", taus=BROAD_TAUS, *, gains=MADGWICK_GAINS, k_ps=MAHONY_KP,
                     gate=ACC_GATE):
    """Tilt-error statistics of (D.5), (D.6), the Kalman filter and the 6-axis filters on BROAD trials.

    Beyond the thesis. Two tilt definitions, both against the optical reference over BROAD's movement phase:

    * ``planar``: the inclination about the IMU x-axis, ``atan2(u_y, u_z)`` of the reference vertical ``u``
      (:func:`reference_up`), estimated exactly as Paper D does on the arm: (D.5) from ``(a_y, a_z)``, (D.6) and
      :func:`kalman_tilt` with the gyro x rate (noise from :func:`kalman_noise_from_rest`). Valid when the motion is
      a rotation about x; the column ``x_rotation_share`` (RMS of gyro x over RMS of |gyro|) says how planar a
      trial is.
    * ``full``: the angle between estimated and reference vertical (BROAD's inclination error, heading-free), from
      the normalised accelerometer alone, from :func:`tilt_complementary` for each tau without and with the
      acceleration-magnitude gate (``gate``, relative to the rest magnitude), its limit tau -> inf (the gyro
      alone, started from the first accelerometer sample), from :func:`madgwick_imu` for each
      gain and :func:`mahony_imu` for each k_P (k_I = 0), and from the planar Kalman angle ``theta`` taken as the
      vertical ``(0, sin theta, cos theta)`` (the x-axis assumed horizontal, as Paper D's planar arm has it).

    Parameters
    ----------
    dataset : str or flexlib.datasets.Dataset, optional
        The BROAD dataset (default ``"D_broad_imu"``).
    taus : sequence of float, optional
        Complementary-filter time constants (s), each >= 0.
    gains : sequence of float, optional
        Madgwick's beta (rad/s).
    k_ps : sequence of float, optional
        Mahony's proportional gains (1/s).
    gate : float, optional
        Relative tolerance of the magnitude gate (the accelerometer is used within ``1 +- gate`` of its rest
        magnitude).

    Returns
    -------
    pandas.DataFrame
        Columns ``trial, tilt, method, param, value, tau_s, rms_deg, p95_deg, max_deg, x_rotation_share``
        (``param`` the name of the filter's parameter, ``value`` its value, ``tau_s`` = ``value`` for the (D.6)
        forms and NaN otherwise); one row per trial, tilt definition, method and parameter value.
    """
    import pandas as pd

    taus = [float(t) for t in taus]
    for t in taus:
        complementary_alpha(t, 1.0)
    rows = []
    for trial, tr in broad_trials(dataset).items():
        m = tr.movement
        w = np.linalg.norm(tr.gyr[m], axis=1)
        share = float(np.sqrt(np.mean(tr.gyr[m, 0] ** 2) / np.mean(w ** 2)))
        up = reference_up(tr.quat)
        ref = inclination(up[:, 1], up[:, 2])
        th_a = inclination(tr.acc[:, 1], tr.acc[:, 2])
        g_rest = float(np.linalg.norm(tr.acc, axis=1)[:int(8.0 * tr.fs)].mean())

        def add(tilt, method, param, value, err):
            rows.append(dict(trial=trial, tilt=tilt, method=method, param=param, value=value,
                             tau_s=value if param == "tau_s" else np.nan, **_stats(err, m), x_rotation_share=share))

        add("planar", "D.5 accelerometer", "", np.nan, _wrap(th_a - ref))
        for tau in taus:
            add("planar", "D.6 complementary", "tau_s", tau,
                _wrap(complementary_filter(th_a, tr.gyr[:, 0], tr.dt, tau, wrap=True) - ref))
        th_k, _ = kalman_tilt(th_a, tr.gyr[:, 0], tr.dt, wrap=True, **kalman_noise_from_rest(tr))
        add("planar", "Kalman (angle + bias)", "", np.nan, _wrap(th_k - ref))
        add("full", "accelerometer", "", np.nan, angle_between(tr.acc, up))
        for tau in taus:
            add("full", "3-axis complementary", "tau_s", tau,
                angle_between(tilt_complementary(tr.acc, tr.gyr, tr.dt, tau), up))
            add("full", "3-axis complementary, |a| gate", "tau_s", tau,
                angle_between(tilt_complementary(tr.acc, tr.gyr, tr.dt, tau, gate=gate, g_ref=g_rest), up))
        add("full", "gyro only (3-axis, tau -> inf)", "", np.nan,
            angle_between(tilt_complementary(tr.acc, tr.gyr, tr.dt, np.inf), up))
        for b in gains:
            add("full", "Madgwick (6-axis)", "gain", float(b),
                angle_between(vertical_from_quaternion(madgwick_imu(tr.acc, tr.gyr, tr.dt, gain=b)), up))
        for k in k_ps:
            add("full", "Mahony (6-axis)", "k_P", float(k),
                angle_between(vertical_from_quaternion(mahony_imu(tr.acc, tr.gyr, tr.dt, k_p=k)), up))
        add("full", "Kalman (angle + bias), planar", "", np.nan,
            angle_between(np.column_stack([np.zeros_like(th_k), np.sin(th_k), np.cos(th_k)]), up))
    return pd.DataFrame(rows)


def broad_parameter_choice(df, tilt: str = "full"):
    """One parameter per filter across the trials (least mean RMS error, as the BROAD benchmark chooses) and the
    per-trial best beside it (Beyond the thesis).

    Parameters
    ----------
    df : pandas.DataFrame
        Output of :func:`broad_tilt_study`.
    tilt : {"full", "planar"}
        Which tilt definition.

    Returns
    -------
    pandas.DataFrame
        One row per method and trial: ``method, param, common_value`` (the across-trial choice; NaN for methods
        without a parameter), ``trial, rms_common_deg`` (the trial's RMS error with it), ``best_value,
        rms_best_deg`` (the trial's own best over the grid), ``best_at_grid_edge`` (True when the trial's best is
        the grid's smallest or largest value).
    """
    import pandas as pd

    out = []
    for method, g in df[df.tilt == tilt].groupby("method", sort=False):
        has = g.param.iloc[0] != ""
        if has:
            mean = g.groupby("value").rms_deg.mean()
            common = float(mean.idxmin())
            lo, hi = g.value.min(), g.value.max()
        for trial, gt in g.groupby("trial", sort=False):
            if has:
                best = gt.loc[gt.rms_deg.idxmin()]
                rc = float(gt[np.isclose(gt.value, common)].rms_deg.iloc[0])
                out.append(dict(method=method, param=gt.param.iloc[0], common_value=common, trial=trial,
                                rms_common_deg=rc, best_value=float(best.value), rms_best_deg=float(best.rms_deg),
                                best_at_grid_edge=bool(best.value in (lo, hi))))
            else:
                r = float(gt.rms_deg.iloc[0])
                out.append(dict(method=method, param="", common_value=np.nan, trial=trial, rms_common_deg=r,
                                best_value=np.nan, rms_best_deg=r, best_at_grid_edge=False))
    return pd.DataFrame(out)


def broad_planar_estimates(trial: "BroadTrial", tau: float) -> dict:
    """Planar inclination of one BROAD trial by (D.5), (D.6) and the Kalman filter, with the reference.

    Beyond the thesis (the estimators of Sec. D.3.3 on real data; noise of :func:`kalman_noise_from_rest`).

    Parameters
    ----------
    trial : BroadTrial
        The recording.
    tau : float
        Complementary-filter time constant (s), >= 0.

    Returns
    -------
    dict
        ``t`` (s), ``reference``, ``accelerometer``, ``complementary``, ``kalman`` (rad, in (-pi, pi]),
        ``bias`` (Kalman gyro-bias estimate, rad/s) and ``movement`` (bool mask).
    """
    up = reference_up(trial.quat)
    th_a = inclination(trial.acc[:, 1], trial.acc[:, 2])
    th_k, b = kalman_tilt(th_a, trial.gyr[:, 0], trial.dt, wrap=True, **kalman_noise_from_rest(trial))
    return dict(t=trial.t, reference=inclination(up[:, 1], up[:, 2]), accelerometer=th_a,
                complementary=complementary_filter(th_a, trial.gyr[:, 0], trial.dt, tau, wrap=True),
                kalman=th_k, bias=b, movement=trial.movement)


def plot_tilt_vs_tau(df):
    """Figure: RMS tilt error vs tau on each BROAD trial, planar (D.5/D.6/Kalman) and full tilt (Beyond the thesis).

    Parameters
    ----------
    df : pandas.DataFrame
        Output of :func:`broad_tilt_study`.

    Returns
    -------
    matplotlib.figure.Figure
        Two panels; lines are (D.6) / the 3-axis filter over tau, dashed the accelerometer alone, dotted Kalman.
    """
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    for ax, tilt, filt, acc_name in ((axes[0], "planar", "D.6 complementary", "D.5 accelerometer"),
                                     (axes[1], "full", "3-axis complementary", "accelerometer")):
        for j, (trial, g) in enumerate(df[df.tilt == tilt].groupby("trial", sort=False)):
            color = f"C{j}"
            f = g[g.method == filt].sort_values("tau_s")
            ax.plot(f.tau_s, f.rms_deg, "o-", color=color, label=trial.split("_", 1)[1].replace("_", " "))
            fg = g[g.method == filt + ", |a| gate"].sort_values("tau_s")
            if len(fg):
                ax.plot(fg.tau_s, fg.rms_deg, "x-.", color=color, lw=0.8)
            ax.axhline(g[g.method == acc_name].rms_deg.item(), color=color, ls="--", lw=1)
            k = g[g.method == "Kalman (angle + bias)"]
            if len(k):
                ax.axhline(k.rms_deg.item(), color=color, ls=":", lw=1.5)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("time constant tau (s)")
        ax.set_title(f"{tilt} tilt: {filt}" + (" (dotted: Kalman)" if tilt == "planar" else " (x: with |a| gate)"))
    axes[0].set_ylabel("RMS tilt error over the movement phase (deg)")
    axes[0].legend(title="BROAD trial (dashed: accelerometer only)", fontsize=8)
    return fig


def plot_kalman_vs_complementary(trial: "BroadTrial", tau: float):
    """Figure: planar inclination of one BROAD trial, (D.5), (D.6) and Kalman against the optical reference.

    Beyond the thesis.

    Parameters
    ----------
    trial : BroadTrial
        The recording.
    tau : float
        Complementary-filter time constant (s), >= 0.

    Returns
    -------
    matplotlib.figure.Figure
        Top: angles (deg); bottom: absolute errors (deg), log scale.
    """
    import matplotlib.pyplot as plt

    e = broad_planar_estimates(trial, tau)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    a1.plot(e["t"], np.degrees(e["reference"]), "k", lw=2, label="optical reference")
    for key, label, c in (("accelerometer", "D.5 accelerometer", "C7"),
                          ("complementary", f"D.6, tau = {tau:g} s", "C0"),
                          ("kalman", "Kalman (angle + bias)", "C3")):
        a1.plot(e["t"], np.degrees(e[key]), color=c, lw=1, label=label)
        a2.plot(e["t"], np.degrees(np.abs(_wrap(e[key] - e["reference"]))), color=c, lw=0.8, label=label)
    a1.set_ylabel("inclination about IMU x (deg)")
    a1.legend(fontsize=8, ncol=2)
    a1.set_title(f"BROAD {trial.trial}; Kalman gyro-bias estimate at the end {np.degrees(e['bias'][-1]):.2f} deg/s")
    a2.set_yscale("log")
    a2.set_ylim(1e-3, 200)
    a2.set_xlabel("trial time (s)")
    a2.set_ylabel("|error| (deg)")
    return fig


def plot_filter_comparison(choice):
    """Figure: full-tilt RMS error per BROAD trial and filter, one parameter across trials and per-trial best.

    Beyond the thesis.

    Parameters
    ----------
    choice : pandas.DataFrame
        Output of :func:`broad_parameter_choice` (``tilt="full"``).

    Returns
    -------
    matplotlib.figure.Figure
        Bars: the across-trial parameter; black ticks: each trial's own best over the grid.
    """
    import matplotlib.pyplot as plt

    methods = list(dict.fromkeys(choice.method))
    trials = list(dict.fromkeys(choice.trial))
    fig, ax = plt.subplots(figsize=(10, 4))
    width = 0.8 / len(methods)
    for j, method in enumerate(methods):
        g = choice[choice.method == method].set_index("trial").loc[trials]
        x = np.arange(len(trials)) + (j - (len(methods) - 1) / 2) * width
        lab = method + (f" ({g.param.iloc[0]} = {g.common_value.iloc[0]:g})" if g.param.iloc[0] else "")
        ax.bar(x, g.rms_common_deg, width, color=f"C{j}", label=lab)
        ax.plot(x, g.rms_best_deg, "k_", ms=12, mew=2)
    ax.set_xticks(np.arange(len(trials)), [t.split("_", 1)[1].replace("_", " ") for t in trials])
    ax.set_yscale("log")
    ax.set_ylabel("BROAD inclination error, RMS over the movement (deg)")
    ax.set_title("one parameter per filter across the trials (bars) and each trial's best (black)")
    ax.legend(fontsize=7, ncol=2)
    return fig
