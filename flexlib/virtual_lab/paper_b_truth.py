"""Paper B's truth beam for the virtual lab: a tensioned, root-sprung FE beam with a tip body (module docstring of
:mod:`flexlib.virtual_lab.paper_b` for the physics and the choices), its tuning and its drop response.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace

import numpy as np
import scipy.optimize

from flexlib.models import fem
from ..lab import GRAVITY, paper_b_beam, paper_b_test

__all__ = ["TipBody", "TruthB", "default_truth", "tune_truth", "tension_report", "drop_response"]


# ---------------------------------------------------------------------------------------------------------------
# truth model
# ---------------------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class TipBody:
    """A rigid body clamped at the beam tip: mass (kg) and rotary inertia about the tip node (kg m^2).

    The tip bodies of the Paper-B tests (Sec. B.3, Figs. B.6 and B.9).

    Parameters
    ----------
    name : str
        Label used in metadata and reports.
    mass_kg : float
        Mass [kg].
    inertia_kgm2 : float
        Rotary inertia about the tip node [kg m²].
    """

    name: str
    mass_kg: float
    inertia_kgm2: float


@dataclass(frozen=True)
class TruthB:
    """Parameters of the Paper-B truth beam (SI units). Built by :func:`tune_truth`.

    The synthetic "real" cantilever behind the Paper-B datasets (Sec. B.3-B.4): a finite-element beam with an
    elastic root and stiffness-proportional damping.

    Parameters
    ----------
    length : float
        Beam length [m] (Eq. (B.19)).
    EI : float
        Bending stiffness [N m²].
    rho_A : float
        Mass per length [kg/m].
    n_elements : int
        Number of Hermite beam elements.
    root_spring : float
        Rotational stiffness of the clamp [N m/rad] (tuned to the static deflections).
    rayleigh_beta_s : float
        Stiffness-proportional damping coefficient beta_R [s] (C = beta_R K).
    camera : TipBody
        The camera alone at the tip (static-load test).
    drop_body : TipBody
        2.5 kg body + camera (Figs. B.6, B.8).
    validation_body : TipBody
        4.5 kg body incl. camera (Fig. B.9).
    drop_load_kg : float
        Hanging load cut in the drop test [kg].
    static_loads_kg : tuple of float
        Loads of the static-load dataset [kg].
    camera_offset_m : tuple of float
        Optical centre relative to the tip node [m] (x along the beam, y up, z towards the board wall).
    reflector_offset_m : tuple of float
        Laser-tracker reflector centre relative to the tip node [m].
    g : float
        Gravitational acceleration [m/s²].
    """

    length: float
    EI: float
    rho_A: float
    n_elements: int
    root_spring: float
    rayleigh_beta_s: float
    camera: TipBody
    drop_body: TipBody         # 2.5 kg body + camera (Figs B.6, B.8)
    validation_body: TipBody   # 4.5 kg body incl. camera (Fig B.9)
    drop_load_kg: float
    static_loads_kg: tuple
    camera_offset_m: tuple
    reflector_offset_m: tuple
    g: float = GRAVITY

    def beam(self, body: TipBody | None, extra_kg: float = 0.0) -> fem.Cantilever:
        """FE cantilever carrying ``body`` (None: bare beam) plus a hanging point load ``extra_kg`` (Sec. B.3).

        A hanging load adds its mass at the tip node but no rotary inertia (it hangs on a rope).

        Parameters
        ----------
        body : TipBody or None
            Rigid body clamped at the tip; None for the bare beam.
        extra_kg : float
            Hanging point load at the tip [kg].

        Returns
        -------
        flexlib.fem.Cantilever
            The finite-element beam.
        """
        m = (body.mass_kg if body else 0.0) + extra_kg
        J = body.inertia_kgm2 if body else 0.0
        return fem.Cantilever(self.length, self.EI, self.rho_A, self.n_elements, tip_mass=m, tip_inertia=J,
                              root_spring=self.root_spring)

    def static_state(self, body: TipBody | None, extra_kg: float = 0.0) -> np.ndarray:
        """Static DOF vector under self-weight, the body's weight and a hanging load (Eq. (B.5) in FE form).

        Parameters
        ----------
        body : TipBody or None
            Rigid body clamped at the tip; None for the bare beam.
        extra_kg : float
            Hanging point load at the tip [kg].

        Returns
        -------
        numpy.ndarray, shape (n_dof,)
            Nodal displacements [m] and slopes [rad].
        """
        b = self.beam(body, extra_kg)
        f = b.load_vector(tip_force=-b.tip_mass * self.g, q=-self.rho_A * self.g)
        return b.static_displacement(f)

    def sensor_offset(self, q: np.ndarray, q_ref: np.ndarray, offset) -> np.ndarray:
        """Displacement (x, y, z) of a point rigidly attached to the tip (camera, Sec. B.3; reflector, Sec. B.4).

        Includes the rotation of the lever arm ``offset`` with the tip slope and the second-order axial
        foreshortening of the tip, ``u_x = -1/2 q^T G q``.

        Parameters
        ----------
        q : numpy.ndarray, shape (n_dof, k)
            Beam states (nodal displacements [m] and slopes [rad]).
        q_ref : numpy.ndarray, shape (n_dof,)
            Reference state the displacement is measured from.
        offset : sequence of 3 float
            Position of the point relative to the tip node [m].

        Returns
        -------
        numpy.ndarray, shape (3, k)
            Displacement [m] of the point (z is zero: the motion is planar).
        """
        b = self.beam(None)
        G = b.geometric_matrix()
        q = np.asarray(q, dtype=float)
        if q.ndim != 2:
            raise ValueError("q must have shape (n_dof, k)")
        qr = np.asarray(q_ref, dtype=float)
        th = q[b.tip_theta] - qr[b.tip_theta]
        w = q[b.tip_w] - qr[b.tip_w]
        ux = -0.5 * np.einsum("i...,ij,j...->...", q, G, q) + 0.5 * qr @ G @ qr
        ex, ey, ez = (float(v) for v in offset)
        c, s = np.cos(th), np.sin(th)
        dx = ux + (c - 1) * ex - s * ey
        dy = w + s * ex + (c - 1) * ey
        return np.stack([dx, dy, np.zeros_like(dx)])

    def camera_static_deflection(self, load_kg: float, body: TipBody | None = None) -> float:
        """Camera-measured vertical displacement (m, positive down) when ``load_kg`` is hung at the tip (Sec. B.3.2).

        Parameters
        ----------
        load_kg : float
            Hanging load [kg].
        body : TipBody or None
            Body at the tip; None means the camera alone.

        Returns
        -------
        float
            Downward displacement of the optical centre [m].
        """
        body = body or self.camera
        q0 = self.static_state(body)
        q1 = self.static_state(body, load_kg)
        return float(-self.sensor_offset(q1[:, None], q0, self.camera_offset_m)[1, 0])

    def tip_static_deflection(self, load_kg: float, body: TipBody | None = None) -> float:
        """Vertical tip-node displacement (m, positive down) caused by ``load_kg`` (Sec. B.3.2).

        Parameters
        ----------
        load_kg : float
            Hanging load [kg].
        body : TipBody or None
            Body at the tip; None means the camera alone.

        Returns
        -------
        float
            Downward displacement of the tip node [m].
        """
        body = body or self.camera
        b = self.beam(body)
        return float(self.static_state(body)[b.tip_w] - self.static_state(body, load_kg)[b.tip_w])

    def frequencies_hz(self, body: TipBody, n: int = 3) -> np.ndarray:
        """Undamped natural frequencies with ``body`` at the tip (cf. Figs. B.6 and B.9).

        Parameters
        ----------
        body : TipBody
            Body at the tip.
        n : int
            Number of frequencies (lowest first).

        Returns
        -------
        numpy.ndarray, shape (n,)
            Frequencies [Hz].
        """
        return self.beam(body).eigenfrequencies_hz(n)

    def damping_ratios(self, body: TipBody, n: int = 3) -> np.ndarray:
        """Modal damping ratios ``zeta_j = beta_R omega_j / 2`` of stiffness-proportional damping (cf. Eq. (B.22)).

        Parameters
        ----------
        body : TipBody
            Body at the tip.
        n : int
            Number of modes (lowest first).

        Returns
        -------
        numpy.ndarray, shape (n,)
            Damping ratios (dimensionless).
        """
        om, _ = self.beam(body).modes(n)
        return 0.5 * self.rayleigh_beta_s * om

    def damped_frequency_hz(self, body: TipBody) -> float:
        """First damped natural frequency ``f_d = f sqrt(1 - zeta^2)`` (the f_E of Fig. B.6).

        Parameters
        ----------
        body : TipBody
            Body at the tip.

        Returns
        -------
        float
            Damped frequency [Hz].
        """
        f = self.frequencies_hz(body, 1)[0]
        z = self.damping_ratios(body, 1)[0]
        return float(f * math.sqrt(1 - z * z))


def default_truth(root_spring: float = 6.0e4, rayleigh_beta_s: float = 2.2e-4, n_elements: int = 40) -> TruthB:
    """The truth before tuning: nominal section (Eq. (B.19)), assumed camera and tip-body inertias.

    Camera: Basler ace housing ~0.08 kg, 1-inch 12.5 mm lens ~0.15 kg, bracket and cable ~0.07 kg -> 0.3 kg
    (the value `flexlib.lab.PaperBTest.camera_kg` assumes). Tip bodies are compact steel blocks bolted under the
    tip; their inertia about the tip node is ``J_cm + m d^2`` with the centre of mass d below the neutral axis.

    Parameters
    ----------
    root_spring : float
        Rotational stiffness of the clamp [N m/rad].
    rayleigh_beta_s : float
        Stiffness-proportional damping coefficient beta_R [s].
    n_elements : int
        Number of beam elements.

    Returns
    -------
    TruthB
        The untuned truth.
    """
    beam = paper_b_beam()
    test = paper_b_test()
    m_c = test.camera_kg
    cam = TipBody("camera", m_c, m_c * (0.06**2 + 0.05**2) / 12 + m_c * 0.05**2)
    m_d = test.body_kg
    drop = TipBody("2.5 kg body + camera", m_d + cam.mass_kg,
                   m_d * (0.08**2 + 0.05**2) / 12 + m_d * 0.045**2 + cam.inertia_kgm2)
    m_v = test.validation_body_kg - cam.mass_kg
    val = TipBody("4.5 kg body incl. camera", test.validation_body_kg,
                  m_v * (0.10**2 + 0.07**2) / 12 + m_v * 0.055**2 + cam.inertia_kgm2)
    return TruthB(length=beam.length, EI=beam.EI, rho_A=beam.mass_per_length, n_elements=n_elements,
                  root_spring=root_spring, rayleigh_beta_s=rayleigh_beta_s, camera=cam, drop_body=drop,
                  validation_body=val, drop_load_kg=test.drop_load_kg,
                  static_loads_kg=(0.0, test.drop_load_kg, test.static_check_kg),
                  camera_offset_m=(0.02, -0.05, 0.06), reflector_offset_m=(-0.03, 0.039, 0.0))


TARGETS = {
    "delta_vE_m": 0.0403,      # Sec. B.3.2, camera, 4.5 kg
    "static_6.5kg_m": 0.0583,  # Sec. B.4, camera
    "f_E_hz": 3.24,            # Fig. B.6, 2.5 kg body + camera
    "f_Ev_hz": 2.42,           # Fig. B.9, 4.5 kg body incl. camera
    "zeta_1": 0.002,           # implied by c_tE = 0.08 through Eq. (B.22) as printed
}


@functools.lru_cache(maxsize=8)
def tune_truth(base: TruthB | None = None) -> TruthB:
    """Tune root spring and Rayleigh damping of the truth to the thesis's measured figures.

    * root spring: camera-measured static deflections 0.0403 m under 4.5 kg (delta_vE, Sec. B.3.2) and
      0.0583 m under 6.5 kg (Sec. B.4), least-squares compliance (both round to the printed values);
    * ``beta_R``: zeta_1 = 0.002 in the drop-test configuration (2.5 kg body + camera), the damping that
      c_tE = 0.08 N m s/rad implies through Eq. (B.22).
    """
    base = base or default_truth()
    # both camera-measured static figures at once, in the least-squares sense: a linear beam has one
    # compliance per kg, 0.0403/4.5 and 0.0583/6.5 differ by 0.16 %; c* = sum(m d)/sum(m^2) rounds to both.
    loads = np.array([base.drop_load_kg, paper_b_test().static_check_kg])
    meas = np.array([TARGETS["delta_vE_m"], TARGETS["static_6.5kg_m"]])
    target = float(loads @ meas / (loads @ loads)) * base.drop_load_kg

    def resid(log_kr):
        return replace(base, root_spring=10.0**log_kr).camera_static_deflection(base.drop_load_kg) - target

    if resid(7.0) > 0:
        raise ValueError("the nominal section alone deflects more than the target; a root spring cannot help")
    kr = 10.0 ** scipy.optimize.brentq(resid, 3.0, 7.0, xtol=1e-12)
    tuned = replace(base, root_spring=kr)
    om1 = tuned.beam(tuned.drop_body).modes(1)[0][0]
    return replace(tuned, rayleigh_beta_s=2 * TARGETS["zeta_1"] / om1)


def tension_report(truth: TruthB) -> dict:
    """What the truth meets and what it cannot meet at once, quantified (goes to metadata and the report).

    Compares the truth with the thesis figures of Sec. B.3.2, Sec. B.4, Fig. B.6 and Fig. B.9, and computes the
    tip mass / static deflection that would be needed to reach f_E = 3.24 Hz.

    Parameters
    ----------
    truth : TruthB
        The (tuned) truth.

    Returns
    -------
    dict
        Per target the thesis value and the truth's value, plus an ``f_E_tension`` entry.
    """
    fE = truth.damped_frequency_hz(truth.drop_body)
    fv = truth.damped_frequency_hz(truth.validation_body)
    out = {
        "delta_vE_m": {"thesis": TARGETS["delta_vE_m"], "truth": truth.camera_static_deflection(truth.drop_load_kg)},
        "static_6.5kg_m": {"thesis": TARGETS["static_6.5kg_m"],
                           "truth": truth.camera_static_deflection(paper_b_test().static_check_kg)},
        "f_E_hz": {"thesis": TARGETS["f_E_hz"], "truth": fE},
        "f_Ev_hz": {"thesis": TARGETS["f_Ev_hz"], "truth": fv},
        "zeta_1_drop": {"thesis_implied": TARGETS["zeta_1"],
                        "truth": float(truth.damping_ratios(truth.drop_body, 1)[0])},
        "zeta_1_validation": {"truth": float(truth.damping_ratios(truth.validation_body, 1)[0])},
    }

    # tip mass (same inertia) that would give f_E = 3.24 Hz with the tuned stiffness
    def f_of_mass(m):
        b = TipBody("x", m, truth.drop_body.inertia_kgm2)
        return truth.damped_frequency_hz(b) - TARGETS["f_E_hz"]

    m_needed = scipy.optimize.brentq(f_of_mass, 1e-3, 10.0)
    # root spring (and the static deflection it implies) that would give 3.24 Hz with 2.5 kg + camera
    def f_of_kr(log_kr):
        return replace(truth, root_spring=10**log_kr).damped_frequency_hz(truth.drop_body) - TARGETS["f_E_hz"]

    try:
        kr = 10 ** scipy.optimize.brentq(f_of_kr, 3.0, 9.0)
        delta_needed = replace(truth, root_spring=kr).camera_static_deflection(truth.drop_load_kg)
    except ValueError:  # not reachable even with a rigid clamp
        kr = float("inf")
        delta_needed = None
    rigid = replace(truth, root_spring=float("inf"))
    out["f_E_tension"] = {
        "tip_mass_needed_for_3.24Hz_kg": m_needed,
        "tip_mass_stated_kg": truth.drop_body.mass_kg,
        "f_E_rigid_clamp_nominal_EI_hz": rigid.damped_frequency_hz(truth.drop_body),
        "delta_vE_rigid_clamp_nominal_EI_m": rigid.camera_static_deflection(truth.drop_load_kg),
        "root_spring_needed_for_3.24Hz": kr,
        "delta_vE_implied_by_3.24Hz_m": delta_needed,
        "f_E_massless_camera_hz": truth.damped_frequency_hz(
            TipBody("2.5 kg body only", truth.drop_body.mass_kg - truth.camera.mass_kg,
                    truth.drop_body.inertia_kgm2 - truth.camera.inertia_kgm2)),
        "f_ratio_thesis": TARGETS["f_E_hz"] / TARGETS["f_Ev_hz"],
        "f_ratio_truth": fE / fv,
    }
    return out


# ---------------------------------------------------------------------------------------------------------------
# dynamics: exact modal solution of the drop
# ---------------------------------------------------------------------------------------------------------------
def drop_response(truth: TruthB, body: TipBody, load_kg: float, t: np.ndarray, t_drop: float,
                  n_modes: int = 12) -> np.ndarray:
    """DOF history ``q(t)`` of the tip-load drop of Figs. B.6 and B.9.

    Static with ``load_kg`` until ``t_drop``, then free damped vibration of the beam with ``body`` about its new
    equilibrium. Exact for the linear FE model with ``C = beta_R K``: each mode ``j`` obeys
    ``eta'' + 2 zeta_j omega_j eta' + omega_j^2 eta = 0`` with ``eta(0) = phi_j^T M (q0 - q_eq)``,
    ``eta'(0) = 0`` (the beam is at rest before the cut). Modes above ``n_modes`` are over-damped within
    about a millisecond; their (tiny) part of the initial offset is kept quasi-statically decaying with the slow
    over-damped root as well, so the solution is exact for every mode included.

    Parameters
    ----------
    truth : TruthB
        The truth beam.
    body : TipBody
        Body that stays at the tip.
    load_kg : float
        Hanging load that is cut at ``t_drop`` [kg].
    t : numpy.ndarray, shape (k,)
        Sample times [s].
    t_drop : float
        Time of the cut [s].
    n_modes : int
        Nominal number of modes (capped at the number of DOFs).

    Returns
    -------
    numpy.ndarray, shape (n_dof, k)
        Nodal displacements [m] and slopes [rad] at the times ``t``.
    """
    beam = truth.beam(body)
    q_eq = truth.static_state(body)
    q0 = truth.static_state(body, load_kg)
    n_modes = min(int(n_modes), beam.n_dof)
    om, phi = beam.modes(beam.n_dof)
    _, M = beam.matrices()
    eta0 = phi.T @ M @ (q0 - q_eq)
    t = np.asarray(t, dtype=float)
    tau = np.clip(t - t_drop, 0.0, None)
    zeta = 0.5 * truth.rayleigh_beta_s * om
    eta = np.empty((om.size, t.size))
    for j in range(om.size):
        z, w = zeta[j], om[j]
        if abs(z - 1.0) < 1e-9:
            eta[j] = eta0[j] * (1 + w * tau) * np.exp(-w * tau)
            continue
        r = np.sqrt(complex(z * z - 1.0))
        s1, s2 = w * (-z + r), w * (-z - r)
        e = (s2 * np.exp(s1 * tau) - s1 * np.exp(s2 * tau)) / (s2 - s1)
        eta[j] = eta0[j] * e.real
    return q_eq[:, None] + phi @ eta
