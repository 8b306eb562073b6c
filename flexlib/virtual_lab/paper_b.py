"""Virtual lab for Paper B: FE truth beam + tip camera + laser tracker -> the four Paper-B datasets.

Truth model
-----------
A 40-element Hermite Euler–Bernoulli cantilever (:mod:`flexlib.fem`) with the nominal section of Sec. B.3
(Eq. (B.19): EI = 5062 N m^2, rho a = 0.8208 kg/m, L = 2.32 m), a compliant clamp (rotational root spring,
the one stiffness knob), tip bodies with mass and rotary inertia, and light stiffness-proportional
(Rayleigh) structural damping ``C = beta_R K``. The drop response is the exact modal solution of the linear
system (no time-stepping error), evaluated at the sensor sample times.

Tuning (what the truth is fitted to, and what it cannot meet)
--------------------------------------------------------------
* The root spring is tuned so that the *camera-measured* static deflection under 4.5 kg is 0.0403 m
  (delta_vE, Sec. B.3.2); the 6.5 kg check (0.0583 m, Sec. B.4) then follows from linearity.
* The structural damping is tuned to zeta_1 = 0.002 in the drop-test configuration: the value the thesis's
  c_tE = 0.08 implies through Eq. (B.22) as printed (zeta = c_tE / (2 omega_d)); with ~30 recorded cycles the
  amplitude falls by ~30 %, so a log-decrement identification (Eqs. (B.20), (B.21)) is well conditioned.
* The frequencies are *not* tuned: with the stiffness fixed by 0.0403 m and a tip body of at least
  2.5 kg + camera, f_E = 3.24 Hz is out of reach (see :func:`tension_report`); the truth gives what the
  physics gives and the datasets' metadata say so.

Sensors
-------
* Tip camera (Basler acA2040-180kc class, 12.5 mm lens) looking sideways at a 7x9 checkerboard on the wall,
  rendered grey-level frames (perspective, lens distortion, optics blur, motion blur over the exposure, shot
  and read noise, 8-bit quantisation, JPEG); frames are 4x4-binned and cropped to the board's region of
  interest to keep the recording compact. The OpenCV pipeline of :mod:`flexlib.vision` extracts the tracks.
* Laser tracker (Leica AT960 class): reflector position at 1 kHz with tracker-class noise.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from flexlib.models import fem
from ..lab import paper_b_beam, paper_b_test
from .paper_b_truth import TipBody, TruthB, default_truth, drop_response, tension_report, tune_truth

__all__ = [
    "TipBody",
    "TruthB",
    "default_truth",
    "tune_truth",
    "tension_report",
    "drop_response",
    "generate",
]

GENERATOR = "flexlib.virtual_lab.paper_b"


# ---------------------------------------------------------------------------------------------------------------
# sensors and recording
# ---------------------------------------------------------------------------------------------------------------
def _look_at(target: np.ndarray, up=(0.0, 1.0, 0.0)) -> np.ndarray:
    """Camera-to-world rotation of a camera at the origin looking at ``target`` (OpenCV axes: y down)."""
    z = np.asarray(target, float) / np.linalg.norm(target)
    x = np.cross(-np.asarray(up, float), z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


@dataclass(frozen=True)
class Rig:
    """Where things are: board on the wall, camera orientation on its tip mount (world frame, m)."""

    board_centre_w: tuple = (-0.45, 0.28, 0.70)   # wall 0.70 m beside the beam, board up and towards the root
    square_m: float = 0.06
    frame_jpeg_quality: int = 80
    frames_per_static_state: int = 12
    decimation: int = 5                # 180 fps camera, every 5th frame stored -> 36 fps
    record_s: float = 12.0
    drop_time_s: float = 1.5
    n_incomplete_frames: int = 3
    tracker_rate_hz: float = 1000.0
    tracker_noise_m: float = 10e-6     # 1 sigma per axis, AT960 class at ~3 m (MPE +-(15 um + 6 um/m))
    tracker_distance_m: float = 3.0

    def R_mount(self) -> np.ndarray:
        """Camera-to-world rotation at the unloaded rest state (camera aimed at the board centre)."""
        return _look_at(np.asarray(self.board_centre_w))

    def board(self):
        from ._render import BoardModel

        R_wb = np.diag([-1.0, -1.0, 1.0])  # board x along -x_w, y down (-y_w), z into the wall
        s = self.square_m
        t_wb = np.asarray(self.board_centre_w) - R_wb @ np.array([3.5 * s, 2.5 * s, 0.0])
        return BoardModel(square_m=s, R_wb=tuple(map(tuple, R_wb)), t_wb=tuple(float(v) for v in t_wb))


def _camera_roi(camera, board, R_mount, poses_extreme, pad_px: int = 14):
    """Region of interest (binned pixels) that holds the board (with margin) for every pose given."""
    import cv2

    s, (rows, cols), m = board.square_m, board.squares, board.margin_m
    outline = np.array([[x, y, 0.0] for x in np.linspace(-s - m, (cols - 1) * s + m, 9)
                        for y in np.linspace(-s - m, (rows - 1) * s + m, 9)])
    Xw = outline @ np.asarray(board.R_wb).T + np.asarray(board.t_wb)
    K = camera.with_roi((0, 0, 512, 512)).camera_matrix()
    pts = []
    for c_w, th in poses_extreme:
        from ._render import rot_z

        R_cw = (rot_z(th) @ R_mount).T
        rvec, _ = cv2.Rodrigues(R_cw)
        p, _ = cv2.projectPoints(Xw, rvec, -R_cw @ np.asarray(c_w), K, np.asarray(camera.dist_coeffs))
        pts.append(p.reshape(-1, 2))
    pts = np.vstack(pts)
    x0 = max(0, int(np.floor((pts[:, 0].min() - pad_px) / 8) * 8))
    y0 = max(0, int(np.floor((pts[:, 1].min() - pad_px) / 8) * 8))
    x1 = min(512, int(np.ceil((pts[:, 0].max() + pad_px) / 8) * 8))
    y1 = min(512, int(np.ceil((pts[:, 1].max() + pad_px) / 8) * 8))
    return (x0, y0, x1 - x0, y1 - y0)


class _Recorder:
    """Turns beam states into camera poses / reflector positions and frames into files."""

    def __init__(self, truth: TruthB, rig: Rig, rng: np.random.Generator):
        from ._render import CameraModel, Renderer

        self.truth, self.rig, self.rng = truth, rig, rng
        self.board = rig.board()
        self.R_mount = rig.R_mount()
        base_cam = CameraModel(decimation=rig.decimation)
        # extreme poses over all recordings: static 0..6.5 kg, drops +-4.5 kg about the body's rest
        ext = []
        m_l = truth.drop_load_kg
        for body, loads in ((truth.camera, (0.0, max(truth.static_loads_kg))), (truth.drop_body, (-m_l, 0.0, m_l)),
                            (truth.validation_body, (-m_l, 0.0, m_l))):
            q_ref = truth.static_state(body)
            for ld in loads:
                q = truth.static_state(body, abs(ld))
                d = truth.sensor_offset(q[:, None], q_ref, truth.camera_offset_m)[:, 0]
                b = truth.beam(body)
                th = q[b.tip_theta] - q_ref[b.tip_theta]
                if ld < 0:
                    d, th = -d, -th
                ext.append((d, th))
        self.camera = base_cam.with_roi(_camera_roi(base_cam, self.board, self.R_mount, ext))
        self.renderer = Renderer(self.camera, self.board, rng)

    def camera_pose(self, q: np.ndarray, q_ref: np.ndarray, body: TipBody):
        """(R_wc, c_w) arrays for states q (n_dof, k)."""
        from ._render import rot_z

        b = self.truth.beam(body)
        d = self.truth.sensor_offset(q, q_ref, self.truth.camera_offset_m)
        th = q[b.tip_theta] - q_ref[b.tip_theta]
        return [(rot_z(th[i]) @ self.R_mount, d[:, i]) for i in range(q.shape[1])]

    def write_frames(self, folder: Path, poses_per_frame, ext: str, incomplete: set) -> None:
        import cv2

        (folder / "frames").mkdir(parents=True, exist_ok=True)
        for k, poses in enumerate(poses_per_frame):
            cut = None
            if k in incomplete:
                cut = int(self.rng.integers(self.camera.image_size[1] // 5, self.camera.image_size[1] // 2))
            img = self.renderer.render(poses, incomplete_from_row=cut)
            path = folder / "frames" / f"frame_{k:05d}.{ext}"
            params = [cv2.IMWRITE_JPEG_QUALITY, self.rig.frame_jpeg_quality] if ext == "jpg" else \
                [cv2.IMWRITE_PNG_COMPRESSION, 9]
            if not cv2.imwrite(str(path), img, params):
                raise OSError(f"{path}: could not write frame")

    def camera_meta(self, ext: str) -> dict:
        cam = self.camera
        return {
            "model": cam.model,
            "lens": cam.lens,
            "image_size": list(cam.image_size),
            "fps": cam.fps,
            "pixel_size_m": cam.pixel_size_m * cam.binning,
            "camera_matrix": cam.camera_matrix().tolist(),
            "dist_coeffs": list(cam.dist_coeffs),
            "exposure_s": cam.exposure_s,
            "decimation": {
                "time": cam.decimation,
                "binning": cam.binning,
                "roi_in_binned_image_xywh": list(cam.roi),
                "notes": (f"The camera runs at {cam.fps_native:g} fps on its full {cam.native_size[0]}x"
                          f"{cam.native_size[1]} sensor ({cam.pixel_size_m * 1e6:g} um pixels); every "
                          f"{cam.decimation}th frame is stored, {cam.binning}x{cam.binning}-binned (area average) to "
                          f"{512}x{512} and cropped to the board's region of interest, 8-bit grey, {ext.upper()}. "
                          "camera_matrix/dist_coeffs/pixel_size_m apply to the stored frames."),
            },
            "native": {"image_size": list(cam.native_size), "fps": cam.fps_native,
                       "pixel_size_m": cam.pixel_size_m, "camera_matrix": cam.camera_matrix_native().tolist(),
                       "focal_length_m": cam.focal_length_m},
            "sensor_model": {"full_well_e": cam.full_well_e, "read_noise_e": cam.read_noise_e,
                             "psf_sigma_px": cam.psf_sigma_px, "vignetting": cam.vignetting,
                             "motion_blur_subsamples": self.renderer.n_sub, "render_supersample": self.renderer.ss},
        }

    def board_meta(self) -> dict:
        b = self.board
        return {"squares": list(b.squares), "pattern_size": list(b.pattern_size), "square_m": b.square_m,
                "margin_m": b.margin_m,
                "pose_in_world": {"R": [list(r) for r in b.R_wb], "t_m": list(b.t_wb),
                                  "convention": "X_w = R X_b + t; board origin at the first inner corner, "
                                                "x along rows of corners, y down the board, z into the wall"}}


def _truth_json(truth: TruthB, body: TipBody | None) -> dict:
    bodies = {"camera": truth.camera, "drop_body": truth.drop_body, "validation_body": truth.validation_body}
    out = {
        "model": "Hermite Euler-Bernoulli FE cantilever (flexlib.fem.Cantilever) with compliant clamp, tip body "
                 "(mass + rotary inertia), stiffness-proportional damping C = beta_R K; exact modal solution",
        "length_m": truth.length, "EI_effective_Nm2": truth.EI, "EI_nominal_Nm2": paper_b_beam().EI,
        "rho_A_kg_per_m": truth.rho_A, "n_elements": truth.n_elements,
        "root_spring_Nm_per_rad": truth.root_spring, "rayleigh_beta_s": truth.rayleigh_beta_s, "g_m_s2": truth.g,
        "camera_offset_from_tip_m": list(truth.camera_offset_m),
        "reflector_offset_from_tip_m": list(truth.reflector_offset_m),
        "tip_bodies": {k: {"name": v.name, "mass_kg": v.mass_kg, "inertia_about_tip_kgm2": v.inertia_kgm2,
                           "eigenfrequencies_hz": truth.frequencies_hz(v, 3).tolist(),
                           "damping_ratios": truth.damping_ratios(v, 3).tolist(),
                           "damped_f1_hz": truth.damped_frequency_hz(v)} for k, v in bodies.items()},
        "static_deflection_m": {
            f"{m:g}kg": {"camera": truth.camera_static_deflection(m), "tip": truth.tip_static_deflection(m)}
            for m in (truth.drop_load_kg, paper_b_test().static_check_kg)},
        "tension": tension_report(truth),
    }
    if body is not None:
        out["tip_body_in_this_recording"] = body.name
    return out


def _common_meta(rec: _Recorder, seed: int, ext: str) -> dict:
    t = rec.truth
    return {
        "generator": GENERATOR,
        "seed": seed,
        "synthetic": True,
        "camera": rec.camera_meta(ext),
        "board": rec.board_meta(),
        "camera_mount": {"optical_centre_offset_from_tip_m": list(t.camera_offset_m),
                         "R_world_camera_at_rest": rec.R_mount.tolist(),
                         "notes": "offset x along the beam, y up, z towards the board wall; the camera looks "
                                  "obliquely at the board (better-conditioned pose than a fronto-parallel view)"},
        "camera_kg": t.camera.mass_kg,
        "frame_format": ext,
        "compaction": ("Budget: all Paper-B data <= 20 MB. Full 2048x2048 frames at 180 fps would be ~4 MB each; "
                       "we keep every 5th frame (36 fps: >= 12 samples per cycle of the 2.4-2.9 Hz mode, enough for "
                       "frequency and log-decrement fits), average 4x4 pixels (software binning: corners still "
                       "located to ~0.04 px, camera centre to ~0.1 mm) and crop to the board's region of "
                       "interest. Drop sets are JPEG quality 80 (~16 kB/frame; JPEG shifts the camera-centre "
                       "estimate by < 0.05 mm), the static set lossless PNG."),
        "world_frame": "x along the beam (root to tip), y vertical up, z towards the board wall; origin at the "
                       "camera centre's rest position in this recording's unloaded state",
    }


def _tension_text(truth: TruthB) -> str:
    r = tension_report(truth)
    te = r["f_E_tension"]
    return (f"Cannot be met at once: with the stiffness fixed by delta_vE = 0.0403 m and the stated "
            f"{te['tip_mass_stated_kg']:.2f} kg at the tip (2.5 kg body + {truth.camera.mass_kg:g} kg camera) the "
            f"first frequency is {r['f_E_hz']['truth']:.3f} Hz, not 3.24 Hz; 3.24 Hz would need "
            f"{te['tip_mass_needed_for_3.24Hz_kg']:.2f} kg at the tip, and even a rigid clamp with the nominal "
            f"EI (delta_vE = {te['delta_vE_rigid_clamp_nominal_EI_m']:.4f} m) gives only "
            f"{te['f_E_rigid_clamp_nominal_EI_hz']:.3f} Hz. The thesis's pair 3.24 / 2.42 Hz has a ratio "
            f"{te['f_ratio_thesis']:.3f}; for point-like tip bodies on one linear beam the ratio is below "
            f"sqrt(m_v / m_d) = sqrt({truth.validation_body.mass_kg:g} / {te['tip_mass_stated_kg']:.1f}) = "
            f"{math.sqrt(truth.validation_body.mass_kg / te['tip_mass_stated_kg']):.3f} even if the beam were massless (1.342 only with a "
            f"massless camera as well); truth {te['f_ratio_truth']:.3f}. Validation body: "
            f"{r['f_Ev_hz']['truth']:.3f} Hz vs 2.42 Hz ({r['f_Ev_hz']['truth'] / 2.42 - 1:+.1%}).")


def _write_static(root: Path, rec: _Recorder, seed: int) -> str:
    from flexlib.workbook import datasets
    from flexlib.estimation import vision

    name = "B_static_load"
    folder = root / name
    truth, rig = rec.truth, rec.rig
    body = truth.camera
    q_ref = truth.static_state(body)
    loads, times, poses = [], [], []
    fps = rec.camera.fps
    for i, m in enumerate(truth.static_loads_kg):
        q = truth.static_state(body, m)
        pose = rec.camera_pose(q[:, None], q_ref, body)[0]
        for k in range(rig.frames_per_static_state):
            loads.append(m)
            times.append(20.0 * i + k / fps)
            poses.append([pose])
    ext = "png"
    rec.write_frames(folder, poses, ext, incomplete=set())
    times, loads = np.array(times), np.array(loads)
    datasets.write_csv(folder / "frames.csv", {"time_s": times, "load_kg": loads})
    truth_xyz = np.array([p[0][1] for p in poses])
    datasets.write_csv(folder / "truth_camera.csv", {"time_s": times, "x_m": truth_xyz[:, 0],
                                                     "y_m": truth_xyz[:, 1], "z_m": truth_xyz[:, 2]})
    meta = _common_meta(rec, seed, ext)
    trk = vision.track_frames(lambda k: _read_grey(folder / "frames" / f"frame_{k:05d}.{ext}"), times,
                              np.asarray(meta["camera"]["camera_matrix"]), meta["camera"]["dist_coeffs"],
                              vision.BoardSpec.from_metadata(meta["board"]), name=name)
    cols = trk.columns()
    cols["load_kg"] = loads[trk.frame_index]
    datasets.write_csv(folder / "camera_track.csv", cols)
    meta.update({
        "tension": _tension_text(truth),
        "description": "Static loading test: camera frames at rest unloaded (camera only at the tip), with 4.5 kg "
                       "and with 6.5 kg hung at the tip (Sec. B.3.2 delta_vE, Sec. B.4 6.5 kg check).",
        "tuned_to": ["delta_vE = 0.0403 m under 4.5 kg (Sec. B.3.2)", "0.0583 m under 6.5 kg by camera (Sec. B.4)"],
        "tip_body_kg": body.mass_kg, "dropped_kg": 0.0, "loads_kg": list(truth.static_loads_kg),
        "frames_per_state": rig.frames_per_static_state,
        "tracking": {"n_frames": trk.n_frames, "n_used": trk.n_used, "n_skipped": trk.n_skipped,
                     "rms_reprojection_px_median": float(np.median(trk.rms_px))},
        "schemas": {"frames.csv": ["time_s", "load_kg"], "camera_track.csv": ["time_s", "x_m", "y_m", "z_m", "load_kg"],
                    "truth_camera.csv": ["time_s", "x_m", "y_m", "z_m"]},
        "truth_note": "truth_camera.csv is the true camera-centre position (for checking the pipeline only)",
    })
    datasets.write_json(folder / "metadata.json", meta)
    datasets.write_json(folder / "truth.json", _truth_json(truth, body))
    return name


def _read_grey(path: Path) -> np.ndarray:
    import cv2

    img = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if img is None:
        raise OSError(f"{path}: could not read frame")
    return img


def _write_drop(root: Path, rec: _Recorder, seed: int, name: str, body: TipBody, figure: str,
                tracker: bool) -> list[str]:
    from flexlib.workbook import datasets
    from flexlib.estimation import vision

    folder = root / name
    truth, rig, cam = rec.truth, rec.rig, rec.camera
    rng = rec.rng
    q_ref = truth.static_state(body)
    t_drop = rig.drop_time_s + float(rng.uniform(0.0, 1.0 / cam.fps))   # the cut is not synchronised
    n = int(round(rig.record_s * cam.fps))
    t_frames = np.arange(n) / cam.fps
    n_sub = rec.renderer.n_sub
    offs = (np.arange(n_sub) + 0.5) / n_sub - 0.5
    t_sub = (t_frames[:, None] + cam.exposure_s * offs[None, :]).ravel()
    q = drop_response(truth, body, truth.drop_load_kg, t_sub, t_drop)
    poses = rec.camera_pose(q, q_ref, body)
    per_frame = [poses[i * n_sub:(i + 1) * n_sub] for i in range(n)]
    first_after = int(np.searchsorted(t_frames, t_drop + 0.3))
    incomplete = set(int(k) for k in rng.choice(np.arange(first_after, n), rig.n_incomplete_frames, replace=False))
    ext = "jpg"
    rec.write_frames(folder, per_frame, ext, incomplete)
    datasets.write_csv(folder / "frames.csv", {"time_s": t_frames})
    qc = drop_response(truth, body, truth.drop_load_kg, t_frames, t_drop)
    tc = truth.sensor_offset(qc, q_ref, truth.camera_offset_m)
    datasets.write_csv(folder / "truth_camera.csv", {"time_s": t_frames, "x_m": tc[0], "y_m": tc[1], "z_m": tc[2]})
    meta = _common_meta(rec, seed, ext)
    trk = vision.track_frames(lambda k: _read_grey(folder / "frames" / f"frame_{k:05d}.{ext}"), t_frames,
                              np.asarray(meta["camera"]["camera_matrix"]), meta["camera"]["dist_coeffs"],
                              vision.BoardSpec.from_metadata(meta["board"]), name=name)
    datasets.write_csv(folder / "camera_track.csv", trk.columns())
    meta.update({
        "description": f"Drop test ({figure}): {truth.drop_load_kg:g} kg hanging at the tip is released at "
                       f"drop_time_s with the {body.name} ({body.mass_kg:g} kg) mounted; camera frames.",
        "tuned_to": (["f_E = 3.24 Hz (Fig. B.6) -- NOT reachable, see tension",
                      "zeta_1 = 0.002 implied by c_tE = 0.08 N m s/rad through Eq. (B.22)",
                      "delta_vE = 0.0403 m (stiffness)"] if name == "B_drop_test" else
                     ["f_Ev = 2.42 Hz (Fig. B.9) -- see tension", "delta_vE = 0.0403 m (stiffness)"]),
        "tension": _tension_text(truth),
        "tip_body_kg": body.mass_kg, "dropped_kg": truth.drop_load_kg, "drop_time_s": t_drop,
        "incomplete_frames": sorted(incomplete),
        "tracking": {"n_frames": trk.n_frames, "n_used": trk.n_used, "n_skipped": trk.n_skipped,
                     "skipped": trk.skipped, "rms_reprojection_px_median": float(np.median(trk.rms_px))},
        "damping_reasoning": ("Truth damping C = beta_R K (structural, stiffness-proportional), beta_R tuned to "
                              "zeta_1 = 0.002 with the 2.5 kg body + camera: the value c_tE = 0.08 implies via "
                              "Eq. (B.22) as printed (zeta = c_tE/(2 omega_d)) and the same order as the thesis's "
                              "c = 2.2e-4 k (zeta = beta omega/2 ~ 0.002). Over the ~30 recorded cycles the "
                              "amplitude decays by ~30 %, so the log decrement (Eqs. (B.20), (B.21)) is well "
                              "resolved above the ~0.1 mm camera noise; higher modes are damped more "
                              "(zeta_2 ~ 0.02), as in real structures."),
        "schemas": {"frames.csv": ["time_s"], "camera_track.csv": ["time_s", "x_m", "y_m", "z_m"],
                    "truth_camera.csv": ["time_s", "x_m", "y_m", "z_m"]},
        "truth_note": "truth_camera.csv is the true camera-centre position at the frame times (pipeline check only)",
    })
    datasets.write_json(folder / "metadata.json", meta)
    datasets.write_json(folder / "truth.json", _truth_json(truth, body))
    written = [name]
    if tracker:
        written.append(_write_tracker(root, rec, seed, body, q_ref, t_drop))
    return written


def _write_tracker(root: Path, rec: _Recorder, seed: int, body: TipBody, q_ref: np.ndarray, t_drop: float) -> str:
    from flexlib.workbook import datasets

    name = "B_laser_tracker"
    folder = root / name
    folder.mkdir(parents=True, exist_ok=True)
    truth, rig = rec.truth, rec.rig
    t = np.arange(int(round(rig.record_s * rig.tracker_rate_hz))) / rig.tracker_rate_hz
    q = drop_response(truth, body, truth.drop_load_kg, t, t_drop)
    d = truth.sensor_offset(q, q_ref, truth.reflector_offset_m)
    rest = np.asarray(truth.reflector_offset_m) - np.asarray(truth.camera_offset_m)   # in the world frame
    xyz = rest[:, None] + d
    noisy = xyz + rec.rng.normal(0.0, rig.tracker_noise_m, xyz.shape)
    datasets.write_csv(folder / "tracker.csv", {"time_s": t, "x_m": noisy[0], "y_m": noisy[1], "z_m": noisy[2]},
                       fmt="%.7f")
    meta = {
        "generator": GENERATOR, "seed": seed, "synthetic": True,
        "description": "Laser-tracker recording of the reflector at the tip during the B_drop_test drop (Fig. B.8).",
        "tuned_to": ["Fig. B.8 (camera vs laser tracker)", "same truth as B_drop_test"],
        "tracker": {"model": "Leica AT960 class absolute laser tracker with 1.5-inch spherically mounted "
                             "retroreflector", "rate_hz": rig.tracker_rate_hz,
                    "noise_sigma_m_per_axis": rig.tracker_noise_m,
                    "spec": "MPE U_xyz = +-(15 um + 6 um/m), ~33 um at 3 m; white noise of 10 um per axis",
                    "distance_m": rig.tracker_distance_m},
        "reflector_offset_from_tip_m": list(truth.reflector_offset_m),
        "reflector_rest_position_m": rest.tolist(),
        "world_frame": "same as B_drop_test (origin at the camera centre's unloaded rest position, y up); the "
                       "tracker is calibrated to it. Same clock as B_drop_test.",
        "camera_kg": truth.camera.mass_kg, "tip_body_kg": body.mass_kg, "dropped_kg": truth.drop_load_kg,
        "drop_time_s": t_drop, "companion_dataset": "B_drop_test",
        "schemas": {"tracker.csv": ["time_s", "x_m", "y_m", "z_m"]},
    }
    datasets.write_json(folder / "metadata.json", meta)
    datasets.write_json(folder / "truth.json", _truth_json(truth, body))
    return name


def generate(data_root: Path, seed: int) -> list[str]:
    """Write the Paper-B datasets (B_static_load, B_drop_test, B_validation_drop, B_laser_tracker).

    Synthetic stand-ins for the measurements of Sec. B.3 and Sec. B.4 (Figs. B.6, B.8, B.9).

    Parameters
    ----------
    data_root : Path
        The ``data/`` folder.
    seed : int
        Base seed; every dataset's noise derives from it.

    Returns
    -------
    list of str
        Names of the datasets written.
    """
    import shutil

    data_root = Path(data_root)
    truth = tune_truth()
    rig = Rig()
    names = []
    for i, name in enumerate(("B_static_load", "B_drop_test", "B_validation_drop", "B_laser_tracker")):
        if (data_root / name).exists():
            shutil.rmtree(data_root / name)
    rec = _Recorder(truth, rig, np.random.default_rng([seed, 2]))
    names.append(_write_static(data_root, rec, seed))
    rec.rng = np.random.default_rng([seed, 3])
    rec.renderer.rng = rec.rng
    names += _write_drop(data_root, rec, seed, "B_drop_test", truth.drop_body, "Figs B.6, B.8", tracker=True)
    rec.rng = np.random.default_rng([seed, 4])
    rec.renderer.rng = rec.rng
    names += _write_drop(data_root, rec, seed, "B_validation_drop", truth.validation_body, "Fig. B.9",
                         tracker=False)
    return names
