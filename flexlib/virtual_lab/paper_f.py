"""Virtual lab of Paper F: ray-cast calibration, mooring and accuracy-study scenes (synthetic recordings).

``generate(data_root, seed)`` writes

* ``F_calibration`` -- the four-hole target about 1.4 m in front of the camera-LiDAR rig, a wall behind it
  (Sec. F.4, Figs. F.6-F.8): one 2448 x 2048 image (JPEG, see below) and one OS1-64 2048-column scan (PCD).
* ``F_mooring`` -- the same rig on a ship, tilted down towards a quay with two tee-head bollards and some
  clutter (Figs. F.9-F.11): one image and one scan.
* ``F_study`` -- LiDAR scans of the target at 1-6 m with 16/32/64 beams, over range noise and random target
  poses, for the accuracy study the thesis argues for but does not run (NPZ of pass-through-filtered scans).

Images are JPEG at quality 95: with the simulated sensor noise (2 DN) a lossless PNG of a 5 MP colour image
is about 12 MB and would break the dataset budget; JPEG q95 errors are below that noise.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from flexlib.workbook.datasets import write_json
from ..fusion.geometry import invert_transform
from ..fusion.lidar import write_scan
from ..fusion.target import CircleTarget
from ..lab import ouster_os1_64, triton_tri050s
from ._raycast_f import (Material, R_FLU_CAM, Scene, T_from, board_with_holes, box, cylinder, render_camera,
                         rot_xyz_deg, scan_lidar)

__all__ = ["generate", "calibration_case", "joint_study_cases", "joint_study_scene"]

JPEG_QUALITY = 95
EXTRINSIC_DISTANCES = (1.0, 2.0, 3.0, 4.0, 5.0, 6.0)

# rig: camera mounted on the LiDAR (camera pose in the LiDAR frame), with a small mounting misalignment
T_LIDAR_CAM = T_from(rot_xyz_deg(0.7, -1.2, 1.5) @ R_FLU_CAM, (0.03, -0.015, 0.11))

M_BOARD = Material((0.80, 0.80, 0.78), texture=0.04, texture_scale=0.3, reflectivity=0.8)
M_WALL = Material((0.20, 0.22, 0.25), texture=0.15, texture_scale=0.4, reflectivity=0.5)
M_FLOOR = Material((0.35, 0.30, 0.25), texture=0.2, texture_scale=0.5, reflectivity=0.4)
M_STAND = Material((0.1, 0.1, 0.1), texture=0.0, reflectivity=0.3)
M_CONCRETE = Material((0.45, 0.45, 0.43), texture=0.25, texture_scale=0.35, reflectivity=0.45)
M_WATER = Material((0.05, 0.12, 0.18), texture=0.3, texture_scale=1.0, reflectivity=0.0, lidar_return=False)
M_BOLLARD = Material((0.85, 0.62, 0.02), texture=0.06, texture_scale=0.2, reflectivity=0.6)   # mooring yellow
M_FENDER = Material((0.06, 0.06, 0.06), texture=0.1, reflectivity=0.1)
M_CONTAINER = Material((0.10, 0.25, 0.55), texture=0.1, texture_scale=0.3, reflectivity=0.5)
M_CRATE = Material((0.40, 0.25, 0.12), texture=0.2, texture_scale=0.1, reflectivity=0.4)
M_BUCKET = Material((0.70, 0.08, 0.06), texture=0.05, reflectivity=0.5)
M_BUILDING = Material((0.55, 0.52, 0.50), texture=0.1, texture_scale=1.5, reflectivity=0.5)


def _target_pose(distance, lateral=0.0, height=0.0, yaw=0.0, pitch=0.0, roll=0.0, T_wl=None):
    """Target frame {B} in the world: ``distance`` ahead of the LiDAR, facing it, then rotated (deg)."""
    # {B}: x right, y up, z towards the sensor; facing the rig along -x_W
    R_face = np.array([[0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    R = rot_xyz_deg(0.0, pitch, yaw) @ R_face @ rot_xyz_deg(0.0, 0.0, roll)
    p = np.asarray(T_wl[:3, 3]) + np.array([distance, lateral, height])
    return T_from(R, p)


def calibration_scene(T_wb, target: CircleTarget) -> Scene:
    s = Scene()
    s.add("target", board_with_holes(target, T_wb), M_BOARD)
    base = T_wb[:3, 3]
    bottom = base[2] - target.height / 2
    # an easel-like post 0.2 m behind the board (out of the board's plane, as a real stand would be)
    s.add("stand", box((0.05, 0.05, max(bottom + 0.2, 0.05)), (base[0] + 0.2, base[1], (bottom + 0.2) / 2)),
          M_STAND)
    s.add("stand_foot", box((0.5, 0.5, 0.03), (base[0] + 0.2, base[1], 0.015)), M_STAND)
    s.add("wall", box((0.2, 12.0, 4.0), (base[0] + 1.3, 0.0, 2.0)), M_WALL)
    s.add("floor", box((12.0, 12.0, 0.1), (base[0], 0.0, -0.05)), M_FLOOR)
    return s


def bollard_meshes(base_xy, scale=1.0):
    """A tee-head mooring bollard: base plate 0.6 x 0.6 x 0.04 m, barrel r 0.16 m, head r 0.24 m, top 0.62 m."""
    x, y = base_xy
    return [box((0.6 * scale, 0.6 * scale, 0.04), (x, y, 0.02)),
            cylinder(0.16 * scale, 0.50 * scale, (x, y, 0.04)),
            cylinder(0.24 * scale, 0.08 * scale, (x, y, 0.04 + 0.50 * scale))], 0.04 + 0.58 * scale


def mooring_scene(bollards):
    s = Scene()
    s.add("quay", box((40.0, 40.0, 2.0), (2.0 + 20.0, 0.0, -1.0)), M_CONCRETE)
    s.add("water", box((40.0, 60.0, 0.1), (2.0 - 20.0, 0.0, -1.6)), M_WATER)
    s.add("fender", box((0.25, 30.0, 0.2), (2.125, 0.0, 0.1)), M_FENDER)
    s.add("container", box((1.6, 4.0, 2.6), (11.0, 4.5, 1.3)), M_CONTAINER)
    s.add("crate", box((0.8, 0.8, 0.6), (4.2, -2.0, 0.3), rot_xyz_deg(0, 0, 20)), M_CRATE)
    s.add("bucket", cylinder(0.2, 0.4, (6.5, 1.9, 0.0)), M_BUCKET)
    s.add("building", box((1.0, 40.0, 8.0), (25.0, 0.0, 4.0)), M_BUILDING)
    for k, (xy, scale) in enumerate(bollards):
        meshes, _ = bollard_meshes(xy, scale)
        for j, m in enumerate(meshes):
            s.add(f"bollard{k}_{j}", m, M_BOLLARD)
    return s


def _save_image(path: Path, img) -> None:
    import cv2

    if not cv2.imwrite(str(path), img, [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY]):
        raise OSError(f"{path}: could not write the image")


def _common_meta(cam, spec, seed, extra):
    intr = cam.intrinsics()
    return {"generator": "flexlib.virtual_lab.paper_f", "seed": seed, "synthetic": True,
            "thesis": "Paper F (Subedi 2022), Sec. F.4",
            "camera": {"model": cam.name, "width_px": intr.width, "height_px": intr.height, "fx_px": intr.fx,
                       "fy_px": intr.fy, "cx_px": intr.cx, "cy_px": intr.cy, "dist_k1_k2_p1_p2_k3": list(intr.dist),
                       "pixel_pitch_m": cam.pixel_pitch_m, "focal_length_m": cam.focal_length_m,
                       "image_noise_dn": 2.0, "blur_px": 0.7, "image_format": f"JPEG q{JPEG_QUALITY}",
                       "image_format_reason": "with 2 DN sensor noise a lossless 5 MP PNG is about 12 MB; JPEG q95 "
                                              "stays below 1 MB and its errors are below the noise"},
            "lidar": {"model": f"Ouster OS1-{spec.n_beams}-like", "n_beams": spec.n_beams,
                      "n_columns": spec.n_columns, "fov_up_deg": spec.fov_up_deg, "fov_down_deg": spec.fov_down_deg,
                      "range_noise_m": spec.range_noise_m, "frame": "x forward, y left, z up",
                      "column_azimuth": "pi - 2 pi column / n_columns", "ring": "0 = highest beam"},
            "files": {"image.jpg": "BGR 8-bit, distorted (OpenCV model of 'camera')",
                      "cloud.pcd": "binary_compressed PCD: x y z (m, LiDAR frame), intensity, ring, column"},
            **extra}


def _pose_list(T):
    return np.asarray(T, float).round(9).tolist()


def calibration_case(rng, intr=None, spec=None, target: CircleTarget = CircleTarget(), *, distance=1.40,
                     lateral=0.05, height=0.02, yaw=6.0, pitch=2.0, roll=1.5):
    """Render one calibration shot: ``(image, scan, truth)`` with the target ``distance`` m ahead of the LiDAR.

    The calibration set-up of Sec. F.4 (target about 1.4 m away by default).

    Parameters
    ----------
    rng : numpy Generator
        Noise source.
    intr : CameraIntrinsics, optional
        Camera (default: the Triton of :func:`flexlib.lab.triton_tri050s`).
    spec : LidarSpec, optional
        LiDAR (default: OS1-64, 2048 columns).
    target : CircleTarget
        The board.
    distance, lateral, height : float
        Board position relative to the LiDAR, m.
    yaw, pitch, roll : float
        Board orientation offsets, deg.

    Returns
    -------
    (ndarray, LidarScan, dict)
    """
    intr = intr or triton_tri050s().intrinsics()
    spec = spec or ouster_os1_64(2048)
    T_wl = T_from(rot_xyz_deg(0.0, 0.0, 2.0), (0.0, 0.0, 1.0))
    T_wc = T_wl @ T_LIDAR_CAM
    T_wb = _target_pose(distance, lateral=lateral, height=height, yaw=yaw, pitch=pitch, roll=roll, T_wl=T_wl)
    scene = calibration_scene(T_wb, target)
    image = render_camera(scene, intr, T_wc, rng)
    scan = scan_lidar(scene, spec, T_wl, rng)
    T_cb = invert_transform(T_wc) @ T_wb
    truth = {
        "T_cam_lidar": _pose_list(invert_transform(T_LIDAR_CAM)), "T_world_lidar": _pose_list(T_wl),
        "T_world_cam": _pose_list(T_wc), "T_world_target": _pose_list(T_wb), "T_cam_target": _pose_list(T_cb),
        "T_lidar_target": _pose_list(invert_transform(T_wl) @ T_wb),
        "target": {"width_m": target.width, "height_m": target.height, "hole_radius_m": target.hole_radius,
                   "spacing_x_m": target.spacing_x, "spacing_y_m": target.spacing_y},
        "target_distance_from_camera_m": float(np.linalg.norm(T_cb[:3, 3]))}
    return image, scan, truth


def generate_calibration(root: Path, seed: int) -> str:
    rng = np.random.default_rng(seed)
    cam, spec = triton_tri050s(), ouster_os1_64(2048)
    # about 1.4 m in front of the camera, nearly parallel to it (Sec. F.2.1), centred on the LiDAR's height
    image, scan, truth = calibration_case(rng, cam.intrinsics(), spec)
    out = root / "F_calibration"
    out.mkdir(parents=True, exist_ok=True)
    _save_image(out / "image.jpg", image)
    write_scan(out / "cloud.pcd", scan)
    write_json(out / "truth.json", truth)
    write_json(out / "metadata.json", _common_meta(cam, spec, seed, {
        "description": "Camera image + OS1-64 scan of the four-hole calibration target at about 1.4 m "
                       "(Figs. F.7, F.8, reprojection error of Sec. F.4)",
        "scene": "calibration: four-hole target (1.4 x 1.0 m, 4 x d0.24 m on 0.5 x 0.4 m) on a stand, "
                 "wall 1.3 m behind it, floor",
        "tuned_to": "Sec. F.4: target about 1.4 m away; thesis reprojection error 1.87 px (not tuned)"}))
    return "F_calibration"


def generate_mooring(root: Path, seed: int) -> str:
    rng = np.random.default_rng(seed + 1)
    cam, spec = triton_tri050s(), ouster_os1_64(2048)
    # rig on the robot above the ship's deck, 2.2 m above the quay, pitched down 18 deg towards the quay
    T_wl = T_from(rot_xyz_deg(0.0, 18.0, -4.0), (0.0, 0.2, 2.2))
    T_wc = T_wl @ T_LIDAR_CAM
    bollards = [((5.0, 0.3), 1.0), ((8.5, -3.2), 0.9)]
    scene = mooring_scene(bollards)
    out = root / "F_mooring"
    out.mkdir(parents=True, exist_ok=True)
    _save_image(out / "image.jpg", render_camera(scene, cam.intrinsics(), T_wc, rng, light_dir=(-0.3, 0.4, 0.8)))
    write_scan(out / "cloud.pcd", scan_lidar(scene, spec, T_wl, rng))
    tops = []
    for xy, scale in bollards:
        _, ztop = bollard_meshes(xy, scale)
        tops.append([xy[0], xy[1], ztop])
    write_json(out / "truth.json", {
        "T_cam_lidar": _pose_list(invert_transform(T_LIDAR_CAM)), "T_world_lidar": _pose_list(T_wl),
        "T_world_cam": _pose_list(T_wc), "bollard_top_centres_world_m": tops,
        "bollard_head_radius_m": [0.24 * s for _, s in bollards],
        "bollard_base_half_size_m": [0.30 * s for _, s in bollards], "bollard_base_height_m": 0.04})
    write_json(out / "metadata.json", _common_meta(cam, spec, seed + 1, {
        "description": "Camera image + OS1-64 scan of a quay with two bollards from a rig on a ship "
                       "(Figs. F.9-F.11, bollard position of Sec. F.3.2)",
        "scene": "mooring: quay edge with fender, water (no LiDAR return), two yellow tee-head bollards, "
                 "container, crate, bucket, building; rig 2.2 m above the quay, pitched down 18 deg",
        "world_frame": "z up, quay surface z = 0, quay edge at x = 2 m",
        "T_world_cam_known": _pose_list(T_wc),
        "T_world_cam_known_note": "the camera pose in the robot/world frame, known to the robot (Sec. F.3.2 "
                                  "takes it from the camera's extrinsic calibration); equal to the truth here",
        "tuned_to": "Figs. F.9-F.11 (qualitative: a bollard a few metres away on a quay)"}))
    return "F_mooring"


def study_cases(rng):
    """Parameters of the accuracy-study scans: distance/beam sweep, noise sweep, Monte Carlo over poses."""
    cases = []
    for beams in (16, 32, 64):
        for d in np.arange(1.0, 6.01, 0.5):
            for rep in range(2):
                cases.append(dict(group="distance", beams=beams, distance=float(d), noise=0.01, rep=rep,
                                  lateral=rng.uniform(-0.1, 0.1), height=rng.uniform(-0.05, 0.05),
                                  yaw=rng.uniform(-5, 5), pitch=rng.uniform(-3, 3), roll=rng.uniform(-3, 3)))
    for noise in (0.0, 0.005, 0.01, 0.02, 0.03):
        for rep in range(2):
            cases.append(dict(group="noise", beams=64, distance=3.0, noise=noise, rep=rep,
                              lateral=rng.uniform(-0.1, 0.1), height=rng.uniform(-0.05, 0.05),
                              yaw=rng.uniform(-5, 5), pitch=rng.uniform(-3, 3), roll=rng.uniform(-3, 3)))
    for rep in range(24):
        cases.append(dict(group="montecarlo", beams=64, distance=float(rng.uniform(1.5, 4.0)), noise=0.01, rep=rep,
                          lateral=rng.uniform(-0.5, 0.5), height=rng.uniform(-0.15, 0.15),
                          yaw=rng.uniform(-30, 30), pitch=rng.uniform(-15, 15), roll=rng.uniform(-10, 10)))
    return cases


def generate_study(root: Path, seed: int) -> str:
    rng = np.random.default_rng(seed + 2)
    target = CircleTarget()
    T_wl = T_from(None, (0.0, 0.0, 1.0))
    arrays, truth_cases = {}, []
    for k, c in enumerate(study_cases(rng)):
        spec = ouster_os1_64(2048, n_beams=c["beams"], range_noise_m=c["noise"])
        T_wb = _target_pose(c["distance"], c["lateral"], c["height"], c["yaw"], c["pitch"], c["roll"], T_wl)
        scan = scan_lidar(calibration_scene(T_wb, target), spec, T_wl, rng)
        # pass-through filter as a user would apply: range below target distance + 0.8 m, front +-70 deg
        az = np.arctan2(scan.xyz[:, 1], scan.xyz[:, 0])
        keep = (np.linalg.norm(scan.xyz, axis=1) < c["distance"] + 0.8) & (np.abs(az) < np.radians(70))
        s = scan.subset(keep)
        arrays[f"case{k:03d}_xyz"] = s.xyz.astype(np.float32)
        arrays[f"case{k:03d}_ring"] = s.ring.astype(np.uint8)
        arrays[f"case{k:03d}_column"] = s.column.astype(np.uint16)
        truth_cases.append({**{key: (round(v, 6) if isinstance(v, float) else v) for key, v in c.items()},
                            "case": f"case{k:03d}", "n_points": int(keep.sum()),
                            "T_lidar_target": _pose_list(invert_transform(T_wl) @ T_wb)})
    out = root / "F_study"
    out.mkdir(parents=True, exist_ok=True)
    # full camera + LiDAR calibrations at 1-6 m (64 beams), for the extrinsic error against distance
    cam = triton_tri050s()
    extrinsic = []
    for k, d in enumerate(EXTRINSIC_DISTANCES):
        pose = dict(lateral=rng.uniform(-0.1, 0.1), height=rng.uniform(-0.05, 0.05), yaw=rng.uniform(-8, 8),
                    pitch=rng.uniform(-4, 4), roll=rng.uniform(-3, 3))
        image, scan, truth = calibration_case(rng, cam.intrinsics(), ouster_os1_64(2048), distance=d, **pose)
        az = np.arctan2(scan.xyz[:, 1], scan.xyz[:, 0])
        s = scan.subset((np.linalg.norm(scan.xyz, axis=1) < d + 0.8) & (np.abs(az) < np.radians(70)))
        name = f"ext{k:02d}"
        arrays[f"{name}_xyz"] = s.xyz.astype(np.float32)
        arrays[f"{name}_ring"] = s.ring.astype(np.uint8)
        arrays[f"{name}_column"] = s.column.astype(np.uint16)
        _save_image(out / f"{name}.jpg", image)
        extrinsic.append({"case": name, "distance": float(d), "image": f"{name}.jpg",
                          **{key: round(float(v), 6) for key, v in pose.items()},
                          **{key: truth[key] for key in ("T_cam_lidar", "T_cam_target", "T_lidar_target",
                                                         "target_distance_from_camera_m")}})
    np.savez_compressed(out / "scans.npz", **arrays)
    write_json(out / "truth.json", {"cases": truth_cases, "extrinsic": extrinsic})
    write_json(out / "metadata.json", {
        "generator": "flexlib.virtual_lab.paper_f", "seed": seed + 2, "synthetic": True,
        "thesis": "Paper F, Sec. F.5 claim: two beams per circle suffice (not tested in the thesis)",
        "description": "100 pass-through-filtered LiDAR scans of the target: 1-6 m x 16/32/64 beams, range "
                       "noise 0-3 cm, 24 random poses; plus 6 camera+LiDAR shots at 1-6 m (accuracy study "
                       "beyond the thesis)",
        "scene": "calibration target with stand, wall 1.3 m behind, floor; LiDAR 1 m above the floor",
        "lidar": {"model": "Ouster OS1-like, 16/32/64 beams over +-16.6 deg, 2048 columns",
                  "frame": "x forward, y left, z up", "column_azimuth": "pi - 2 pi column / n_columns"},
        "files": {"scans.npz": "per case caseNNN_xyz (float32 m), caseNNN_ring (uint8), caseNNN_column (uint16); "
                               "pass-through filtered: range < distance + 0.8 m, |azimuth| < 70 deg",
                  "extNN.jpg": "camera image of extrinsic case NN (as in F_calibration); its scan is extNN_* in "
                               "scans.npz",
                  "truth.json": "cases: group, beams, distance, noise, pose offsets (deg/m), T_lidar_target; "
                                "extrinsic: distance, pose offsets, T_cam_lidar, T_cam_target, T_lidar_target"},
        "camera": _common_meta(cam, ouster_os1_64(2048), seed, {})["camera"],
        "tuned_to": "nothing: a simulation study"})
    return "F_study"


def generate(data_root: Path, seed: int) -> list[str]:
    """Write the Paper F datasets under ``data_root``; returns their names (see module docstring; Sec. F.4).

    Parameters
    ----------
    data_root : Path
        The data folder.
    seed : int
        Base seed.

    Returns
    -------
    list of str
    """
    root = Path(data_root)
    return [generate_calibration(root, seed), generate_mooring(root, seed), generate_study(root, seed),
            generate_joint_study(root, seed)]


# ----------------------------------------------------------------------------------------------------------
# the study of the new estimator (issue 10): another target, yaw/tilt sweeps, noise, distortion, thickness,
# beam divergence, 16/32/64 beams -- beyond the thesis
STUDY_TARGET = dict(width=1.2, height=0.9, hole_radius=0.10,
                    hole_centres=((-0.3, -0.2), (0.3, -0.2), (0.3, 0.2), (-0.3, 0.2)))
STRONG_DIST = (-0.28, 0.11, 0.0008, -0.0006, -0.02)


def joint_study_cases() -> list[dict]:
    """Scene parameters of the joint-estimator study (all with the 1.2 x 0.9 m, r = 0.10 m target).

    Beyond the thesis (issue 10).

    Returns
    -------
    list of dict
    """
    base = dict(beams=64, noise=0.01, lens="default", thickness=0.0, divergence=0.0, lateral=0.0, height=0.0,
                roll=0.0)
    out = []
    for yaw in (-30, -20, -10, 0, 10, 20, 30):
        out.append({**base, "group": "yaw", "distance": 2.5, "yaw": float(yaw), "pitch": 0.0})
    for pitch in (-15, -7, 7, 15):
        out.append({**base, "group": "tilt", "distance": 2.0, "yaw": 15.0, "pitch": float(pitch)})
    for d, yaw, pitch in ((1.0, 8.0, -5.0), (1.5, -12.0, 6.0), (3.0, 20.0, -8.0), (3.5, -25.0, 10.0),
                          (4.0, 10.0, -10.0)):
        out.append({**base, "group": "distance", "distance": d, "yaw": yaw, "pitch": pitch})
    for d, yaw in ((2.0, 12.0), (3.0, -18.0)):
        out.append({**base, "group": "noise 3 cm", "distance": d, "yaw": yaw, "pitch": 5.0, "noise": 0.03})
    for d, yaw in ((1.8, -15.0), (3.0, 25.0)):
        out.append({**base, "group": "strong distortion", "distance": d, "yaw": yaw, "pitch": -6.0,
                    "lens": "strong"})
    for d, yaw in ((2.0, 20.0), (3.5, -28.0)):
        out.append({**base, "group": "15 mm board + divergence", "distance": d, "yaw": yaw, "pitch": 8.0,
                    "thickness": 0.015, "divergence": 0.003})
    for beams, d, yaw in ((16, 1.5, 10.0), (16, 3.0, -10.0), (32, 2.5, 20.0), (32, 4.0, -15.0)):
        out.append({**base, "group": f"{beams} beams", "distance": d, "yaw": yaw, "pitch": 4.0, "beams": beams})
    for k, c in enumerate(out):
        c["case"] = f"j{k:02d}"
    return out


def joint_study_scene(case: dict, seed: int):
    """Render one study scene; the camera ray-casts only a window around the board. Beyond the thesis.

    Parameters
    ----------
    case : dict
        One entry of :func:`joint_study_cases`.
    seed : int
        Noise seed.

    Returns
    -------
    tuple
        ``(image, scan, truth, intrinsics, lidar_spec, target)``.
    """
    from dataclasses import replace

    from ..fusion.camera import project_points
    from ..fusion.geometry import transform_points
    from ..fusion.target import CircleTarget as _CT
    from ._raycast_f import board_general

    rng = np.random.default_rng(seed)
    target = _CT(**{**STUDY_TARGET, "thickness": case["thickness"]})
    cam = triton_tri050s()
    intr = cam.intrinsics()
    if case["lens"] == "strong":
        intr = replace(intr, dist=STRONG_DIST)
    spec = replace(ouster_os1_64(2048, n_beams=case["beams"], range_noise_m=case["noise"]),
                   beam_divergence_rad=case["divergence"])
    T_wl = T_from(rot_xyz_deg(0.0, 0.0, 2.0), (0.0, 0.0, 1.0))
    T_wc = T_wl @ T_LIDAR_CAM
    T_wb = _target_pose(case["distance"], lateral=case["lateral"], height=case["height"], yaw=case["yaw"],
                        pitch=case["pitch"], roll=case["roll"], T_wl=T_wl)
    scene = calibration_scene(T_wb, target)
    scene.objects[0] = ("target", board_general(target, T_wb), M_BOARD)
    T_cb = invert_transform(T_wc) @ T_wb
    corners = transform_points(T_cb, target.outline())
    uv = project_points(corners, intr)
    pad = 0.15 * np.ptp(uv[:, 0])
    roi = (uv[:, 0].min() - pad, uv[:, 1].min() - pad, uv[:, 0].max() + pad, uv[:, 1].max() + pad)
    image = render_camera(scene, intr, T_wc, rng, roi=roi)
    scan = scan_lidar(scene, spec, T_wl, rng)
    az = np.arctan2(scan.xyz[:, 1], scan.xyz[:, 0])
    az_b = np.arctan2(T_wb[1, 3] - T_wl[1, 3], T_wb[0, 3] - T_wl[0, 3]) - np.radians(2.0)
    half = np.arctan2(0.75 * target.width, case["distance"]) + np.radians(5)
    scan = scan.subset((np.linalg.norm(scan.xyz, axis=1) < min(case["distance"] + 1.6, 6.5)) &
                       (np.abs(np.angle(np.exp(1j * (az - az_b)))) < half))
    truth = {"T_cam_lidar": _pose_list(invert_transform(T_LIDAR_CAM)), "T_cam_target": _pose_list(T_cb),
             "T_lidar_target": _pose_list(invert_transform(T_wl) @ T_wb), "dist": list(intr.dist)}
    return image, scan, truth, intr, spec, target


def generate_joint_study(root: Path, seed: int) -> str:
    """Write ``F_study_joint``: the study scenes of the joint estimator (JPEG images, scans in one NPZ)."""
    import cv2

    out = root / "F_study_joint"
    out.mkdir(parents=True, exist_ok=True)
    arrays, cases = {}, []
    for k, c in enumerate(joint_study_cases()):
        image, scan, truth, intr, spec, target = joint_study_scene(c, seed + 100 + k)
        name = c["case"]
        if not cv2.imwrite(str(out / f"{name}.jpg"), image, [cv2.IMWRITE_JPEG_QUALITY, 85]):
            raise OSError(f"{out / name}.jpg: could not write the image")
        # ranges in 0.1 mm steps (the points are their beams' directions times the range): a third of the bytes
        arrays[f"{name}_range"] = np.rint(np.linalg.norm(scan.xyz, axis=1) * 1e4).astype(np.uint16)
        arrays[f"{name}_ring"] = scan.ring.astype(np.uint8)
        arrays[f"{name}_column"] = scan.column.astype(np.uint16)
        cases.append({**c, **truth, "image": f"{name}.jpg", "n_points": len(scan)})
    np.savez_compressed(out / "scans.npz", **arrays)
    write_json(out / "truth.json", {"cases": cases, "target": STUDY_TARGET})
    write_json(out / "metadata.json", {
        "generator": "flexlib.virtual_lab.paper_f (generate_joint_study)", "seed": seed + 100, "synthetic": True,
        "thesis": "beyond the thesis: accuracy study of Paper F's calibration and of the joint estimator (issue 10)",
        "description": f"{len(cases)} camera + LiDAR shots of a 1.2 x 0.9 m board with four r = 0.10 m holes at "
                       "(+-0.3, +-0.2) m: yaw and tilt sweeps, 1-4 m, 3 cm range noise, strong lens distortion, "
                       "a 15 mm thick board with 3 mrad beam divergence, 16/32/64 beams",
        "scene": "as F_calibration; the camera ray-casts only a window around the board (the rest of each image "
                 "is flat grey 128, no noise) to keep generation fast; images JPEG q85",
        "lidar": {"model": "Ouster OS1-like, 16/32/64 beams over +-16.6 deg, 2048 columns",
                  "frame": "x forward, y left, z up", "column_azimuth": "pi - 2 pi column / n_columns",
                  "ring": "0 = highest beam",
                  "filter": "range < distance + 1.6 m (at most 6.5 m), azimuth within the board's extent + 5 deg"},
        "files": {"jNN.jpg": "camera image of case NN",
                  "scans.npz": "jNN_range (uint16, 0.1 mm), jNN_ring (uint8), jNN_column (uint16); point = range x "
                               "the beam direction of (ring, column) (LidarSpec.directions of the case's LiDAR)",
                  "truth.json": "cases: parameters, T_cam_lidar, T_cam_target, T_lidar_target, dist"},
        "camera": _common_meta(triton_tri050s(), ouster_os1_64(2048), seed, {})["camera"],
        "tuned_to": "nothing: a simulation study"})
    return "F_study_joint"
