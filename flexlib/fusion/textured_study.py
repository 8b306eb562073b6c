"""The detectors on textured scenes (issue 20, beyond the thesis): run, classify refusals, summarise.

The F notebook's section 10b calls :func:`run_textured_study` on the held-out scenes of ``data/F_textured`` with
the renderer of the virtual lab passed in (analysis code does not import the virtual lab), then
:func:`summarise_textured`. Correct means every centre within ``tol_px`` of the projected true centre; a returned
set that is not correct is wrong; a :class:`FusionError` is a refusal, classified by :func:`refusal_reason`.
"""
from __future__ import annotations

import time

import numpy as np

from ._validate import FusionError

__all__ = ["refusal_reason", "textured_detectors", "run_textured_study", "summarise_textured"]

_OLD = (("too little contrast", "hole outline: too little contrast"),
        ("pnp residual after refinement", "PnP residual after refinement"),
        ("hole candidate(s) in the image, need", "fewer than 4 hole candidates"),
        ("of similar size", "no 4 candidates of similar size"),
        ("no four of them form", "no four circles in the target's pattern"),
        ("circle(s) in the image, need", "fewer than 4 circles"),
        ("outline lost in the second", "hole outline lost in the second pass"))
_NEW = (("checkerboard is printed", "checkerboard printed, square size not given"),
        ("pose fits its corners", "checkerboard pose does not fit its corners"),
        ("no pose facing", "checkerboard pose does not fit its corners"),
        ("lattice", "checkerboard lattice not fitted"), ("no checkerboard", "no checkerboard found"),
        ("rim edges on", "too few rays with a rim edge"), ("octants", "rim edges round too little of it"),
        ("not a circle", "rim not a circle"), ("scatter", "rim edges scatter"), ("radius", "rim radius off"),
        ("chi2", "PnP residual too large"), ("sides within", "board outline disagrees with the holes"),
        ("outline", "board outline missing"),
        ("but no 4", "no set in the target's pattern"), ("ambiguous", "ambiguous"),
        ("candidate", "too few circle candidates"))


def refusal_reason(msg: str) -> str:
    """A short class of a detector's ``FusionError`` message (of the board-first detector: its first reason).

    Beyond the thesis.

    Parameters
    ----------
    msg : str
        The message.

    Returns
    -------
    str

    Examples
    --------
    >>> refusal_reason("no set of the target's holes found: candidates: hole 2: rim edges on 20 of 120 rays")
    'too few rays with a rim edge'
    """
    m = str(msg).lower()
    for key, label in _OLD:
        if key in m:
            return label
    first = m.split("found: ", 1)[-1].split("; ")[0]
    for key, label in _NEW:
        if key in first:
            return label
    return "other: " + first[:60]


def textured_detectors(intr, target, old_range=(2.5, 5.0)) -> dict:
    """The four detectors of the study: ``{name: f(image, scene params)}``. Beyond the thesis.

    The board-first detector with the print's square size (``params["print"]["square_m"]``, None for a text
    print) and without it, both at their default distance range; :func:`detect_holes_image` and
    :func:`detect_circles_image` with ``distance_range=old_range`` (their circle Hough transform takes seconds per
    image over the default 0.7-7 m on these images; a narrower range only helps them).

    Parameters
    ----------
    intr : CameraIntrinsics
        The camera.
    target : CircleTarget
        The board.
    old_range : (float, float)
        Distance range of the old detectors, m.

    Returns
    -------
    dict
    """
    from .holes_board import detect_holes_board_first
    from .holes_image import detect_holes_image
    from .image_target import detect_circles_image

    return {
        "board first, print known": lambda img, p: detect_holes_board_first(
            img, intr, target, checker_square_m=p["print"].get("square_m")),
        "board first, print not given": lambda img, p: detect_holes_board_first(img, intr, target),
        "detect_holes_image (plain)": lambda img, p: detect_holes_image(img, intr, target, distance_range=old_range),
        "detect_circles_image (Sec. F.2.1)": lambda img, p: detect_circles_image(img, intr, target,
                                                                               distance_range=old_range),
    }


def run_textured_study(scenes, render, detectors: dict, *, tol_px: float = 2.0, skip=None, keep=()):
    """Render every scene, run every detector on it (cv2 on one thread, for the timings), one row per pair.

    Beyond the thesis.

    Parameters
    ----------
    scenes : list of dict
        Scene parameters with their truth (``centres_px``), as in ``F_textured/scenes.json``.
    render : callable
        ``render(params) -> (image, truth)`` (the virtual lab's renderer).
    detectors : dict
        ``{name: f(image, params)}`` (:func:`textured_detectors`).
    tol_px : float
        A detection is correct when every centre is within this of the truth, px.
    skip : callable, optional
        ``skip(name, params) -> None | "skip" | "same"``: leave a detector out on a scene, or copy the previous
        detector's row (the very same call).
    keep : sequence of str
        Names of scenes whose images are returned.

    Returns
    -------
    (pandas.DataFrame, dict)
        The rows (scene, print, background, board_colour_bg, detector, outcome, max_err_px, median_err_px,
        reason, time_s) and ``{scene name: image}`` of ``keep``.
    """
    import cv2
    import pandas as pd

    rows, images = [], {}
    n_threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        for p in scenes:
            img, truth = render(p)
            if not np.allclose(truth["centres_px"], p["centres_px"], atol=1e-3):
                raise FusionError(f"scene {p['name']}: the re-rendered truth differs from the stored one")
            for name, det in detectors.items():
                what = skip(name, p) if skip else None
                if what == "skip":
                    continue
                if what == "same":
                    rows.append({**rows[-1], "detector": name})
                    continue
                t0 = time.perf_counter()
                try:
                    h = det(img, p)
                    dt = time.perf_counter() - t0
                    err = np.linalg.norm(np.asarray(h.centres) - truth["centres_px"], axis=1)
                    outcome, reason = ("correct" if err.max() < tol_px else "wrong"), ""
                except FusionError as exc:
                    dt, err, outcome = time.perf_counter() - t0, np.full(4, np.nan), "refused"
                    reason = refusal_reason(str(exc))
                rows.append(dict(scene=p["name"], print=p["print"]["kind"], background=p["background"],
                                 board_colour_bg=p["board_colour_bg"] or "no", detector=name, outcome=outcome,
                                 max_err_px=float(np.max(err)), median_err_px=float(np.median(err)), reason=reason,
                                 time_s=dt))
            if p["name"] in keep:
                images[p["name"]] = img
    finally:
        cv2.setNumThreads(n_threads)
    return pd.DataFrame(rows), images


def summarise_textured(df, order):
    """Per detector (all prints, then per print): counts, correct fraction, centre errors of the correct ones;
    refusals counted by reason; the wrong detections. Beyond the thesis.

    Parameters
    ----------
    df : pandas.DataFrame
        Rows of :func:`run_textured_study`.
    order : sequence of str
        Detector names in display order.

    Returns
    -------
    (pandas.DataFrame, pandas.DataFrame, pandas.DataFrame)
        Summary, reasons, wrong detections (deterministic content: no timings).
    """
    import pandas as pd

    def one(g):
        ok = g[g.outcome == "correct"]
        return pd.Series({"images": len(g), "correct": int((g.outcome == "correct").sum()),
                          "wrong": int((g.outcome == "wrong").sum()), "refused": int((g.outcome == "refused").sum()),
                          "correct_fraction": round(float((g.outcome == "correct").mean()), 3),
                          "median_centre_err_px": round(float(ok.median_err_px.median()), 3) if len(ok) else np.nan,
                          "max_centre_err_px": round(float(ok.max_err_px.max()), 3) if len(ok) else np.nan})

    summary = pd.concat([df.groupby("detector").apply(one, include_groups=False).assign(print="all"),
                         df.groupby(["detector", "print"]).apply(one, include_groups=False)
                           .reset_index(level="print")]).reset_index()
    summary["detector"] = pd.Categorical(summary.detector, list(order))
    summary = summary.sort_values(["detector", "print"]).reset_index(drop=True)
    reasons = (df[df.outcome == "refused"].groupby(["detector", "reason"]).size().rename("images").reset_index()
               .assign(detector=lambda d: pd.Categorical(d.detector, list(order)))
               .sort_values(["detector", "images", "reason"], ascending=[True, False, True]).reset_index(drop=True))
    wrong = df[df.outcome == "wrong"][["detector", "scene", "print", "background", "max_err_px"]].round(1)
    return summary, reasons, wrong.reset_index(drop=True)
