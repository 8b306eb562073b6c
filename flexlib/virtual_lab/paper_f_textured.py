"""Virtual lab of Paper F, textured scenes (issue 20, beyond the thesis): printed boards before street-like views.

``generate(data_root, seed)`` writes ``F_textured``: the parameters and the truth of two seeded sets of 1920 x 1200
scenes of a 1.2 x 1.2 m board with four r = 0.105 m holes at (+-0.3, +-0.3) m, 2.9-4.1 m from the camera, near
face-on (yaw +-15 deg, pitch +-10 deg, roll +-8 deg), printed up to the hole rims (a checkerboard of 0.10-0.20 m
squares, or text and logo blobs), with a procedural background seen through the holes, clutter circles, lighting
gradients, blur, sensor noise and JPEG compression (see :mod:`._textured_f`):

* ``study`` -- 60 scenes, backgrounds from the generators ``noise``, ``stripes``, ``buildings``, ``foliage``;
* ``heldout`` -- 66 scenes from another seed and the other generators ``bricks``, ``mosaic``, ``street``,
  ``graffiti``; the notebook reports on this one. It is drawn from seed offset 501. History: the first held-out
  set (offset 301) was looked at while the detector was developed; the second (offset 401) was run once with the
  previous design (frozen on ``scene("study", k)``, k = 0-299), 60/66 = 91 % correct, and retired; the current
  design was then frozen on development scenes only (``scene("study", k)`` for k = 0-599: the study set and
  further development scenes of the study generators) and offset 501 is the fresh set for it, run once.

An image takes about 0.2 s to render, so the images are not stored: ``scenes.json`` holds each scene's parameters
(seed, pose, print, background, light, noise, JPEG quality) with its truth (``T_cam_target`` and the projected
true hole centres), and :func:`render` makes the image again from them, bit for bit on the same OpenCV build.
Three held-out images are stored as JPEGs (``sample_*.jpg``) to show what the scenes look like and to check that a
re-render still matches (``tests/test_fusion_textured.py``).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from flexlib.workbook.datasets import write_json
from ..fusion.camera import project_points
from ._textured_f import BACKGROUNDS, board_pose, render_textured, textured_camera, textured_target

__all__ = ["generate", "scene", "scene_set", "render", "SETS"]

#: name -> (seed offset, number of scenes, background generators)
SETS = {"study": (300, 60, ("noise", "stripes", "buildings", "foliage")),
        "heldout": (501, 66, ("bricks", "mosaic", "street", "graffiti"))}
SQUARES_M = (0.10, 0.12, 0.15, 0.20)


def _pose(rng, intr, target, margin_px=20.0):
    """A board pose 2.9-4.1 m away, near face-on, with the whole board inside the image."""
    W2 = target.width / 2
    corners = np.array([[-W2, -W2, 0], [W2, -W2, 0], [W2, W2, 0], [-W2, W2, 0]])
    for _ in range(200):
        d = rng.uniform(2.9, 4.1)
        pose = dict(distance=d, yaw=rng.uniform(-15, 15), pitch=rng.uniform(-10, 10), roll=rng.uniform(-8, 8),
                    x=rng.uniform(-0.9, 0.9) * d / 3.5, y=rng.uniform(-0.4, 0.4) * d / 3.5)
        T = board_pose(pose)
        uv = project_points(corners @ T[:3, :3].T + T[:3, 3], intr)
        if (uv.min(axis=0) > margin_px).all() and (uv[:, 0].max() < intr.width - margin_px) and \
                (uv[:, 1].max() < intr.height - margin_px):
            return {k: round(float(v), 6) for k, v in pose.items()}
    raise RuntimeError("no board pose inside the image")


def scene(set_name: str, k: int, seed: int = 20220101) -> dict:
    """Parameters of scene ``k`` of a set (``"study"`` or ``"heldout"``), drawn from its seed. Beyond the thesis.

    Parameters
    ----------
    set_name : str
        ``"study"`` or ``"heldout"``.
    k : int
        Scene index.
    seed : int
        Base seed of ``make data``.

    Returns
    -------
    dict
        JSON-able parameters for :func:`render`.
    """
    off, _, gens = SETS[set_name]
    rng = np.random.default_rng([seed + off, k])
    intr, target = textured_camera(), textured_target()
    white = rng.uniform(0.72, 0.92)
    board_rgb = np.clip(white + rng.normal(0, 0.03, 3), 0, 1) if rng.random() < 0.8 else \
        rng.uniform([0.6, 0.55, 0.2], [0.95, 0.9, 0.7])
    dark = np.clip(rng.uniform(0.02, 0.12) + rng.normal(0, 0.02, 3), 0, 1) if rng.random() < 0.8 else \
        rng.uniform(0.0, 0.3, 3)
    if rng.random() < 0.65:
        pr = dict(kind="checker", square_m=float(rng.choice(SQUARES_M)), phase_m=0.0,
                  margin_m=float(0.05 if rng.random() < 0.3 else 0.0), dark_rgb=dark.round(4).tolist())
    else:
        pr = dict(kind="text", seed=int(rng.integers(0, 2 ** 31)), dark_rgb=dark.round(4).tolist())
    u = rng.random()
    return {
        "name": f"{set_name[0]}{k:03d}", "set": set_name, "seed": int(rng.integers(0, 2 ** 31)),
        "pose": _pose(rng, intr, target), "print": pr, "board_rgb": board_rgb.round(4).tolist(),
        "background": str(rng.choice(gens)),
        # a background of the board's own colour: a panel anywhere, or all of it behind a checkerboard print
        # (behind a text print the holes would then be invisible, not hard)
        "board_colour_bg": ("all" if pr["kind"] == "checker" else "panel") if u < 0.1 else ("panel" if u < 0.35 else ""),
        "clutter": int(rng.integers(3, 11)),
        "light": {key: round(float(v), 4) for key, v in dict(
            board_gain=rng.uniform(0.75, 1.1), board_gx=rng.uniform(-0.15, 0.15), board_gy=rng.uniform(-0.15, 0.15),
            img_gx=rng.uniform(-0.2, 0.2), img_gy=rng.uniform(-0.2, 0.2), vignette=rng.uniform(0, 0.3)).items()},
        "blur_px": round(float(rng.uniform(0.5, 1.1)), 3), "noise_dn": round(float(rng.uniform(1.0, 3.5)), 3),
        "jpeg_quality": int(rng.integers(70, 96)), "board": True, "occluder": None}


def scene_set(set_name: str, seed: int = 20220101, n: int | None = None) -> list[dict]:
    """The parameters of the first ``n`` scenes (all by default) of a set. Beyond the thesis.

    Parameters
    ----------
    set_name : str
        ``"study"`` or ``"heldout"``.
    seed : int
        Base seed.
    n : int, optional
        Number of scenes.

    Returns
    -------
    list of dict
    """
    n = SETS[set_name][1] if n is None else n
    return [scene(set_name, k, seed) for k in range(n)]


def render(params: dict):
    """Render a scene: ``(image BGR uint8, truth)``; truth holds ``T_cam_target`` and ``centres_px``. Beyond the thesis.

    Parameters
    ----------
    params : dict
        One scene's parameters (:func:`scene` or an entry of ``F_textured/scenes.json``).

    Returns
    -------
    (ndarray, dict)
    """
    return render_textured(params, textured_camera(), textured_target())


def generate(data_root: Path, seed: int) -> list[str]:
    """Write ``F_textured`` (scene parameters, truth, three sample images) under ``data_root``. Beyond the thesis.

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
    import cv2

    out = Path(data_root) / "F_textured"
    out.mkdir(parents=True, exist_ok=True)
    intr, target = textured_camera(), textured_target()
    sets = {}
    for name in SETS:
        rows = []
        for p in scene_set(name, seed):
            T = board_pose(p["pose"])
            uv = project_points(target.centres() @ T[:3, :3].T + T[:3, 3], intr)
            rows.append({**p, "T_cam_target": np.round(T, 9).tolist(), "centres_px": np.round(uv, 4).tolist()})
        sets[name] = rows
    samples = []
    for p in sets["heldout"][:3]:
        img, _ = render(p)
        fn = f"sample_{p['name']}.jpg"
        if not cv2.imwrite(str(out / fn), img, [cv2.IMWRITE_JPEG_QUALITY, 90]):
            raise OSError(f"{out / fn}: could not write the image")
        samples.append(fn)
    write_json(out / "scenes.json", {"sets": sets})
    cam = {k: getattr(intr, k) for k in ("width", "height", "fx", "fy", "cx", "cy")}
    write_json(out / "metadata.json", {
        "generator": "flexlib.virtual_lab.paper_f_textured", "seed": seed, "synthetic": True,
        "thesis": "beyond the thesis: Paper F's image side (Sec. F.2.1) on imagery unlike the workbook's own (issue 20)",
        "description": "parameters and truth of 60 study + 66 held-out 1920 x 1200 scenes of a 1.2 x 1.2 m board "
                       "with four r = 0.105 m holes at (+-0.3, +-0.3) m, printed up to the rims (checkerboard or "
                       "text/logos), procedural backgrounds through the holes, clutter circles, light gradients, "
                       "blur, noise, JPEG; images re-rendered from the parameters (flexlib.virtual_lab."
                       "paper_f_textured.render), three held-out samples stored",
        "sets": {k: {"seed_offset": v[0], "n": v[1], "backgrounds": list(v[2])} for k, v in SETS.items()},
        "camera": {**cam, "dist_k1_k2_p1_p2_k3": list(intr.dist),
                   "source": "K and distortion of the OpenCalib road camera (data/F_sensorscalib)"},
        "target": {"width_m": 1.2, "height_m": 1.2, "hole_radius_m": 0.105,
                   "hole_centres_m": [[-0.3, -0.3], [0.3, -0.3], [0.3, 0.3], [-0.3, 0.3]]},
        "files": {"scenes.json": "sets.{study,heldout}: per scene its render parameters, T_cam_target (4 x 4) and "
                                 "centres_px (4 x 2, the projected true hole centres, target order, distorted px)",
                  "sample_*.jpg": "three held-out scenes as rendered (re-saved at JPEG q90)"},
        "backgrounds_available": sorted(BACKGROUNDS),
        "tuned_to": "nothing: a robustness study of the image side"})
    return ["F_textured"]
