"""The physical set-ups of the thesis as data — the single source of truth for every parameter.

Each set-up is built by a function returning frozen dataclasses in SI units, with the thesis table or equation
each number comes from. Sections, one per paper: Paper B (the 2.32 m cantilever test beam), Paper C (the
three-link lab arm, Tables 4.1-4.3, C.1, C.2), Paper F (camera and LiDAR).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field  # noqa: F401  (used by the sections below)

import numpy as np

GRAVITY = 9.81  # m/s^2, the value the thesis's simulations use

# ---------------------------------------------------------------------------------------------------------------
# Sections are added below, one per paper.


# ---------------------------------------------------------------------------------------------------------------
# Paper B — the 2.32 m hollow aluminium cantilever (Section B.3)
# ---------------------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class PaperBTest:
    """Loads, masses and identified values of the Paper B experiments (Sections B.3-B.4), SI units.

    ``camera_kg`` is not given in the thesis: 0.3 kg is our assumption (a Basler ace housing is about 0.08 kg;
    lens and mount add the rest). Notebooks prefer the value in the dataset's ``metadata.json``.

    Parameters
    ----------
    drop_load_kg : float
        m_l, the dropped / static end load (Sec. B.3, Table B.1), kg.
    body_kg : float
        m_d, body at the tip for Figs. B.4, B.6, B.7 (without the camera), kg.
    validation_body_kg : float
        m_d of Figs. B.9, B.10 including the camera, kg.
    static_check_kg : float
        Load of the static check of Sec. B.4, kg.
    camera_kg : float
        Camera mass at the tip, kg (assumption, see above).
    beta_analytic : float
        c = beta k of Fig. B.4, s.
    beta_experimental : float
        Tuning factor of Eq. (B.23) as printed.
    predrop_beta_factor : float
        Damping raised by this factor before a drop (Secs. B.3.1, B.3.3).
    n_segments : int
        n_s of Figs. B.4, B.7, B.10.
    delta_vE_thesis_m : float
        Identified static deflection (Sec. B.3.2), m: an expected value.
    k_tE_thesis : float
        Identified total stiffness (Sec. B.3.2), N m/rad: an expected value.
    f_E_thesis_hz : float
        Identified frequency (Sec. B.3.2), Hz: an expected value.
    c_tE_thesis : float
        Identified damping coefficient as printed (Eq. (B.22)): an expected value.
    """

    drop_load_kg: float = 4.5          # m_l, dropped / static end load (Sec. B.3, Table B.1)
    body_kg: float = 2.5               # m_d, body mounted at the tip for Figs B.4, B.6, B.7 (excl. camera)
    validation_body_kg: float = 4.5    # m_d of Figs B.9, B.10, *including* the camera
    static_check_kg: float = 6.5       # the 6.5 kg static check of Sec. B.4
    camera_kg: float = 0.3             # assumption, see docstring
    beta_analytic: float = 2.2e-4      # c = beta k, Fig. B.4 (s)
    beta_experimental: float = 12.0    # c_E = beta n_s c_tE, Eq. (B.23)
    predrop_beta_factor: float = 5.0   # beta raised 5x before the drop (Secs B.3.1, B.3.3)
    n_segments: int = 10               # n_s of Figs B.4, B.7, B.10
    # identified in the thesis (Sec. B.3.2) -- expected values, never inputs to our identification
    delta_vE_thesis_m: float = 0.0403
    k_tE_thesis: float = 3.8991e3      # N m/rad
    f_E_thesis_hz: float = 3.24
    c_tE_thesis: float = 0.08          # as printed, "N m s/rad" (see the Eq. (B.22) erratum)


def paper_b_beam():
    """The Paper B test beam (Sec. B.3): L = 2.32 m, 40 x 40 x 2 mm aluminium tube, rho = 2700, E = 69 GPa.

    Returns a :class:`flexlib.beam.Beam`; its section's second moment follows Eq. (B.19).

    Examples
    --------
    >>> b = paper_b_beam()
    >>> round(b.section.second_moment, 12), round(b.EI, 1), round(b.mass, 3)
    (7.3365e-08, 5062.2, 1.904)
    """
    from flexlib.models.beam import Beam, HollowRect

    return Beam(length=2.32, section=HollowRect(width=0.04, height=0.04, wall=0.002), density=2700.0,
                youngs_modulus=69e9)


def paper_b_test() -> PaperBTest:
    """Loads, tip bodies, tuning factors and thesis-identified values of the Paper B experiments."""
    return PaperBTest()


# ---------------------------------------------------------------------------------------------------------------
# Paper C: the three-link lab arm (Tables 4.1-4.3, C.1, C.2)
# ---------------------------------------------------------------------------------------------------------------
ALUMINIUM_E = 69e9          # Pa; reproduces (EI)_i of Table C.2 from the sections of Table C.1 to 4-5 digits
ALUMINIUM_DENSITY = 2700.0  # kg/m^3; reproduces rho_i of Table C.2 exactly

#: Hub masses (m_h1, m_h2, m_h3) in kg. Table C.2 does not list them; m_h2 and m_h3 are inferred from the
#: eigenfrequencies of Table C.3 through the boundary masses (C.69)-(C.71) by
#: ``flexlib.modes.fit_hub_masses`` (tests/test_lab_arm.py checks that they reproduce Table C.3). All 8
#: hub-dependent printed frequencies round correctly for m_h2 in about [12.469, 12.477] kg and m_h3 in about
#: [4.277, 4.282] kg (Paper C notebook, "Hub masses consistent with Table C.3").
#: m_h1 sits on the fixed base and enters neither the tip loads nor the dynamics; it is set to 0.
ARM_HUB_MASSES_KG = (0.0, 12.473, 4.278)
#: Payload inertia about its centre of mass for the nominal 2 kg payload (Table C.2); scaled with the mass.
ARM_NOMINAL_PAYLOAD = (2.0, 3.2e-4)


@dataclass(frozen=True)
class ArmParams:
    """The planar three-link flexible lab arm (Tables 4.1-4.3, C.1, C.2), SI units.

    Per-link tuples have one entry per link. ``rho_A`` is the mass per unit length rho_i (kg/m), ``EI`` the
    flexural rigidity (N m^2), ``J_link`` the link inertia about its centre of mass (kg m^2, m l^2/12 as in
    Table C.2), ``hub_inertias`` J_hi about joint i (Table C.2), ``hub_masses_kg`` m_hi (inferred, see
    ``ARM_HUB_MASSES_KG``), ``payload_kg``/``payload_inertia`` m_p, J_p. ``damping_ratio`` zeta_uv per link
    and mode (C.68; 0.005 in Section C.4.3), ``joint_friction`` b_i (N m s/rad; 0 in the thesis),
    ``gravity`` g_v (m/s^2), ``gear_ratio`` (Table 4.3), motor data (Table 4.2).

    Parameters
    ----------
    length, width, height, wall : tuple of float
        Link length, outer section width/height and wall thickness per link, m (Tables 4.1, C.1).
    rho_A : tuple of float
        Mass per unit length rho_i, kg/m (Table C.2).
    EI : tuple of float
        Flexural rigidity, N m² (Table C.2).
    link_mass : tuple of float
        m_li = rho_i l_i, kg.
    J_link : tuple of float
        Link inertia about its centre of mass, kg m².
    hub_masses_kg : tuple of float
        m_hi, kg (inferred, see ``ARM_HUB_MASSES_KG``).
    hub_inertias : tuple of float
        J_hi about joint i, kg m² (Table C.2).
    payload_kg, payload_inertia : float
        m_p (kg) and J_p (kg m²).
    gravity : tuple of 2 float
        g_v, m/s².
    damping_ratio : tuple
        zeta per link and mode (C.68).
    joint_friction : tuple of float
        b_i, N m s/rad.
    gear_ratio : tuple of int
        Gear ratios N_i (Table 4.3).
    motor_rated_torque, motor_peak_torque : tuple of float
        Motor rated and peak torque, N m (Table 4.2).
    motor_torque_constant : tuple of float
        k_t, N m/A (Table 4.2).
    motor_rated_speed_rpm : tuple of float
        Rated motor speed, rpm (Table 4.2).
    gearbox_nominal_torque, gearbox_max_torque : tuple of float
        Gearbox nominal and maximum output torque, N m (Table 4.3).
    youngs_modulus, density : float
        E (Pa) and density (kg/m³) of the aluminium (assumed, reproduce Table C.2).
    """

    length: tuple
    width: tuple
    height: tuple
    wall: tuple
    rho_A: tuple
    EI: tuple
    link_mass: tuple
    J_link: tuple
    hub_masses_kg: tuple
    hub_inertias: tuple
    payload_kg: float
    payload_inertia: float
    gravity: tuple = (0.0, -GRAVITY)
    damping_ratio: tuple = ((0.005, 0.005), (0.005, 0.005), (0.005, 0.005))
    joint_friction: tuple = (0.0, 0.0, 0.0)
    gear_ratio: tuple = (61, 50, 35)
    motor_rated_torque: tuple = (16.1, 7.50, 1.34)
    motor_peak_torque: tuple = (37.1, 35.0, 6.10)
    motor_torque_constant: tuple = (3.30, 2.48, 1.37)
    motor_rated_speed_rpm: tuple = (1400, 2000, 3000)
    gearbox_nominal_torque: tuple = (1100, 304, 40)
    gearbox_max_torque: tuple = (1400, 380, 55)
    youngs_modulus: float = ALUMINIUM_E
    density: float = ALUMINIUM_DENSITY

    @property
    def n_links(self) -> int:
        """Number of links n."""
        return len(self.length)

    def with_payload(self, payload_kg: float) -> "ArmParams":
        """The same arm with another payload mass; J_p scales with the mass (same geometry). Table C.3 varies m_p.

        Parameters
        ----------
        payload_kg : float
            Payload mass m_p, kg (>= 0).
        """
        from dataclasses import replace
        m = _arm_payload(payload_kg)
        return replace(self, payload_kg=m, payload_inertia=ARM_NOMINAL_PAYLOAD[1] * m / ARM_NOMINAL_PAYLOAD[0])


def _arm_payload(payload_kg) -> float:
    from .checks import nonnegative

    return nonnegative("payload_kg", payload_kg)


def three_link_arm(payload_kg: float = 2.0, hub_masses_kg=None) -> ArmParams:
    """The three-link lab arm of Paper C with a payload of ``payload_kg`` at the end-effector.

    Link sections are hollow square aluminium tubes (Tables 4.1, C.1); rho_i = density * area and
    (EI)_i = E * I_i reproduce Table C.2. Hub inertias and the nominal payload inertia are Table C.2's.

    Parameters
    ----------
    payload_kg : float
        Payload mass m_p (kg), >= 0 (nominal 2 kg). Its inertia is J_p = 3.2e-4 kg m^2 * m_p / 2 kg
        (Table C.3 at m_p = 0 is reproduced only with J_p = 0: keeping J_p would give f32 = 88.30, not 88.82 Hz).
    hub_masses_kg : tuple of 3 floats, optional
        Override the inferred hub masses (m_h1, m_h2, m_h3), each >= 0.

    Returns
    -------
    ArmParams

    Examples
    --------
    >>> arm = three_link_arm(2.0)
    >>> [round(r, 4) for r in arm.rho_A]
    [1.9872, 1.1988, 0.7425]
    """
    m_p = _arm_payload(payload_kg)
    if hub_masses_kg is None:
        hub_masses_kg = ARM_HUB_MASSES_KG
    hub = tuple(float(h) for h in hub_masses_kg)
    if len(hub) != 3 or not all(np.isfinite(h) and h >= 0 for h in hub):
        raise ValueError(f"hub_masses_kg must be 3 finite values >= 0, got {hub_masses_kg!r}")
    length = (1.5, 1.5, 1.5)
    width = (50e-3, 40e-3, 30e-3)
    height = (50e-3, 40e-3, 30e-3)
    wall = (4e-3, 3e-3, 2.5e-3)
    area = [w * h - (w - 2 * t) * (h - 2 * t) for w, h, t in zip(width, height, wall)]
    inertia = [(w * h**3 - (w - 2 * t) * (h - 2 * t) ** 3) / 12 for w, h, t in zip(width, height, wall)]
    rho_A = tuple(ALUMINIUM_DENSITY * a for a in area)
    EI = tuple(ALUMINIUM_E * i for i in inertia)
    link_mass = tuple(r * l for r, l in zip(rho_A, length))
    J_link = tuple(m * l**2 / 12 for m, l in zip(link_mass, length))
    return ArmParams(length=length, width=width, height=height, wall=wall, rho_A=rho_A, EI=EI,
                     link_mass=link_mass, J_link=J_link, hub_masses_kg=hub,
                     hub_inertias=(0.0022, 6.631e-4, 7.0100e-5), payload_kg=m_p,
                     payload_inertia=ARM_NOMINAL_PAYLOAD[1] * m_p / ARM_NOMINAL_PAYLOAD[0])


# ---------------------------------------------------------------------------------------------------------------
# Paper F — camera and LiDAR of the mooring perception rig (Sec. F.4)
# ---------------------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class CameraSpec:
    """A machine-vision camera with a fixed lens (Sec. F.4: Lucid Triton TRI050S-C, 5 MP colour).

    Sensor: Sony IMX264, 2448 x 2048 px of 3.45 um. The thesis does not state the lens; we assume a 6 mm C-mount
    lens (HFOV about 70 deg, so the 1.4 m target at 1.4 m fills a good part of the image) with a mild barrel
    distortion typical of such lenses (OpenCV k1, k2, p1, p2, k3 below; our assumption).

    Parameters
    ----------
    name : str
        Camera and lens.
    width_px, height_px : int
        Image size, px.
    pixel_pitch_m : float
        Pixel size, m.
    focal_length_m : float
        Lens focal length, m (assumed).
    dist : tuple of 5 float
        OpenCV distortion (k1, k2, p1, p2, k3), assumed.
    """

    name: str = "Lucid Triton TRI050S-C (6 mm lens assumed)"
    width_px: int = 2448
    height_px: int = 2048
    pixel_pitch_m: float = 3.45e-6
    focal_length_m: float = 6.0e-3
    dist: tuple = (-0.11, 0.045, 0.0004, -0.0003, 0.0)

    def intrinsics(self):
        """:class:`flexlib.fusion.CameraIntrinsics` (K of Eq. F.3, principal point at the image centre)."""
        from .fusion.camera import CameraIntrinsics

        f_px = self.focal_length_m / self.pixel_pitch_m
        return CameraIntrinsics(self.width_px, self.height_px, f_px, f_px, (self.width_px - 1) / 2,
                                (self.height_px - 1) / 2, tuple(self.dist))


def triton_tri050s(focal_length_mm: float = 6.0) -> CameraSpec:
    """The Paper F camera, Lucid Triton TRI050S-C (Sec. F.4), with a lens of ``focal_length_mm`` (assumed).

    Parameters
    ----------
    focal_length_mm : float
        Lens focal length, mm, in [1, 100] (assumed 6 mm; the thesis does not state it).

    Examples
    --------
    >>> round(triton_tri050s().intrinsics().fx, 1)
    1739.1
    """
    if not (1.0 <= focal_length_mm <= 100.0):
        raise ValueError(f"focal_length_mm must be in [1, 100] mm, got {focal_length_mm}")
    return CameraSpec(focal_length_m=focal_length_mm * 1e-3)


def ouster_os1_64(n_columns: int = 2048, n_beams: int = 64, range_noise_m: float = 0.01):
    """The Paper F LiDAR, Ouster OS1-64 (Sec. F.4): 64 beams uniformly over +-16.6 deg, 1024/2048 columns.

    ``range_noise_m`` (1 sigma) is our assumption within the datasheet's 1-5 cm precision band; ``n_beams``
    16 or 32 give the sparser OS1 variants with the same field of view (used in the accuracy study).
    Returns a :class:`flexlib.fusion.LidarSpec`.

    Parameters
    ----------
    n_columns : int
        Azimuth steps per revolution: 512, 1024 or 2048 (Ouster modes).
    n_beams : int
        Number of beams (64; 16 or 32 for the sparser variants).
    range_noise_m : float
        Range noise, 1 sigma, m (assumed 1 cm).
    """
    from .fusion.lidar import LidarSpec

    if n_columns not in (512, 1024, 2048):
        raise ValueError(f"n_columns must be 512, 1024 or 2048 (Ouster modes), got {n_columns}")
    return LidarSpec(n_beams=n_beams, n_columns=n_columns, range_noise_m=range_noise_m)


# ---------------------------------------------------------------------------------------------------------------
# Paper D — sensors on the lab arm (Sec. D.4, chapter 4)
# ---------------------------------------------------------------------------------------------------------------
#: IMU offsets r_{i,ia} = O_ia - O_i in link frame i (DH frame at the tip of link i), m, Sec. D.4.
IMU_OFFSETS_M = ((-0.185, 0.035, 0.0198), (-0.160, 0.030, 0.0198), (-0.063, 0.025, 0.0198))
#: Reflector offset r_{3,3L} in link frame 3, m, Sec. D.4.
REFLECTOR_OFFSET_M = (-0.175, 0.0430, 0.0)


@dataclass(frozen=True)
class ImuNoise:
    """Noise figures of an IMU from its data sheet (Beyond the thesis: the thesis names the STIM300, Sec. D.4).

    In the data sheet's units; the properties give them in SI.

    Parameters
    ----------
    gyro_arw_deg_sqrt_h : float
        Gyro angular random walk (deg/sqrt(h)).
    gyro_bias_instability_deg_h : float
        Gyro bias instability (Allan-deviation floor, deg/h).
    accel_vrw_m_s_sqrt_h : float
        Accelerometer velocity random walk (m/s/sqrt(h)).
    accel_bias_instability_mg : float
        Accelerometer bias instability (mg).
    source : str
        Where the figures come from.
    """

    gyro_arw_deg_sqrt_h: float
    gyro_bias_instability_deg_h: float
    accel_vrw_m_s_sqrt_h: float
    accel_bias_instability_mg: float
    source: str = ""

    @property
    def gyro_white_rad_sqrt_s(self) -> float:
        """Gyro white-noise density (rad/s/sqrt(Hz) = rad/sqrt(s)) from the angular random walk."""
        return math.radians(self.gyro_arw_deg_sqrt_h) / 60.0

    @property
    def gyro_bias_rad_s(self) -> float:
        """Gyro bias instability in rad/s."""
        return math.radians(self.gyro_bias_instability_deg_h) / 3600.0

    @property
    def accel_white_m_s2_sqrt_hz(self) -> float:
        """Accelerometer white-noise density (m/s^2/sqrt(Hz)) from the velocity random walk."""
        return self.accel_vrw_m_s_sqrt_h / 60.0

    @property
    def accel_bias_m_s2(self) -> float:
        """Accelerometer bias instability in m/s^2 (1 mg = 9.80665e-3 m/s^2, standard gravity)."""
        return self.accel_bias_instability_mg * 1e-3 * 9.80665


#: Published STIM300 noise figures, the one place they are written (Safran/Sensonor data sheet TS1524 as quoted by
#: NavToolkit's ``stim300_model`` and by the STIM300 column of the sensor table in Gao et al., NAVIGATION (ION);
#: accelerometer of the 10 g range). The data sheet itself is not part of the thesis (Chapter 4 only names the
#: sensor). :class:`ImuSpec` converts them to SI for the virtual lab; ``flexlib.imu.STIM300`` is this object.
STIM300_NOISE = ImuNoise(0.15, 0.5, 0.06, 0.05,
                         source="STIM300 data sheet TS1524 figures as quoted by NavToolkit stim300_model (r9 data "
                                "sheet): ARW 0.15 deg/sqrt(h), gyro bias instability 0.5 deg/h, VRW 0.06 m/s/sqrt(h), "
                                "accelerometer bias instability 0.05 mg (10 g)")


@dataclass(frozen=True)
class ImuSpec:
    """A STIM300-class IMU (chapter 4; Sensonor/Safran STIM300 datasheet, 10 g accelerometer version), SI units.

    Noise figures are the datasheet's of :data:`STIM300_NOISE` (as quoted by the NavToolkit ``stim300_model``,
    IS4S, citing the STIM300 datasheet), converted to SI with ``g = GRAVITY`` for the mg figure (the conversion
    of :attr:`ImuNoise.accel_bias_m_s2` uses standard gravity). The accelerometer bias repeatability (0.75 mg,
    on/off) is modelled as a constant per-run bias. The sample rate (2000 Hz max) is the datasheet's; the PLC
    reads the IMU at its own period (assumption: every PLC cycle, 1 kHz). The internal low-pass (262 Hz -3 dB,
    datasheet default) is recorded here but not modelled by the virtual lab (it is far above the 0.1 Hz
    low-pass of Sec. D.4 and the arm's first modes).

    Attributes
    ----------
    gyro_arw_rad_sqrt_s, gyro_bias_instability_rad_s : float
        Angular random walk (rad/sqrt(s)) and bias instability (rad/s).
    accel_vrw_m_s_sqrt_s, accel_bias_instability_m_s2 : float
        Velocity random walk (m/s/sqrt(s)) and bias instability (m/s^2).
    accel_bias_repeatability_m_s2 : float
        Turn-on bias (1 sigma) of the accelerometers, m/s^2.
    sample_rate_hz, bandwidth_hz : float
        Datasheet maximum sample rate and the internal low-pass -3 dB frequency.
    bias_correlation_s : float
        Correlation time of the first-order Gauss-Markov process modelling bias instability (assumption, 100 s).
    """

    gyro_arw_rad_sqrt_s: float = float(np.deg2rad(STIM300_NOISE.gyro_arw_deg_sqrt_h)) / 60.0
    gyro_bias_instability_rad_s: float = float(np.deg2rad(STIM300_NOISE.gyro_bias_instability_deg_h)) / 3600.0
    accel_vrw_m_s_sqrt_s: float = STIM300_NOISE.accel_vrw_m_s_sqrt_h / 60.0
    accel_bias_instability_m_s2: float = STIM300_NOISE.accel_bias_instability_mg * 1e-3 * GRAVITY
    accel_bias_repeatability_m_s2: float = 0.75e-3 * GRAVITY
    sample_rate_hz: float = 2000.0
    bandwidth_hz: float = 262.0
    bias_correlation_s: float = 100.0


def stim300() -> ImuSpec:
    """The STIM300 IMU of chapter 4 / Sec. D.4 with the datasheet noise figures (see :class:`ImuSpec`).

    Returns
    -------
    ImuSpec

    Examples
    --------
    >>> round(stim300().gyro_arw_rad_sqrt_s, 8)
    4.363e-05
    """
    return ImuSpec()


@dataclass(frozen=True)
class TrackerSpec:
    """A Leica AT960-class laser tracker (chapter 4: 1 kHz over EtherCAT), SI units.

    ``mpe_const_m`` + ``mpe_per_m`` x distance is Leica's maximum permissible error U_xyz = +-(15 um + 6 um/m)
    (AT960 product brochure); we take it as a 2-sigma figure, so the 1-sigma noise per axis is half of it
    (assumption). ``position_m`` places the tracker in the base frame (assumption: 3 m in front, 0 m height).

    Attributes
    ----------
    rate_hz : float
        Measurement rate, Hz (chapter 4: 1 kHz).
    mpe_const_m, mpe_per_m : float
        Constant (m) and distance-proportional (m/m) parts of the maximum permissible error.
    position_m : tuple of 2 float
        Tracker position in the base frame, m (assumption).
    """

    rate_hz: float = 1000.0
    mpe_const_m: float = 15e-6
    mpe_per_m: float = 6e-6
    position_m: tuple = (3.0, -1.0)


def at960() -> TrackerSpec:
    """The Leica AT960 laser tracker of chapter 4 (1 kHz), see :class:`TrackerSpec`.

    Returns
    -------
    TrackerSpec
    """
    return TrackerSpec()


@dataclass(frozen=True)
class DriveSpec:
    """Motor-side data of the joint drives that the thesis does not print (assumptions, stated).

    Tables 4.2/4.3 give torque constants, gear ratios and torque limits (in :class:`ArmParams`). Not given:
    rotor inertia, winding resistance and inductance, encoder resolution, PLC period. Assumed values are typical
    of synchronous servomotors of the same rated torque (Beckhoff AM8000-class one-cable motors):

    Attributes
    ----------
    rotor_inertia : tuple of 3 float
        J_m, kg m^2 (motor side).
    resistance_ohm, inductance_h : tuple of 3 float
        Phase winding R (Ohm) and L (H); electrical time constant L/R of 5-9 ms.
    encoder_bits : int
        Single-turn resolution of the motor encoder (counts per motor revolution = 2**bits), assumption 20 bit.
    plc_period_s : float
        TwinCAT PLC task period (assumption: the TwinCAT typical 1 ms; the AT960 also streams at 1 kHz).
    current_loop_period_s : float
        Current-loop period in the servo drive (assumption: 125 us, i.e. 8 kHz).
    gearbox_efficiency : float
        Planetary gearbox efficiency (assumption 0.95), applied to the delivered torque.
    """

    rotor_inertia: tuple = (8.7e-4, 2.8e-4, 0.5e-4)
    resistance_ohm: tuple = (1.9, 2.5, 9.0)
    inductance_h: tuple = (14e-3, 17e-3, 45e-3)
    encoder_bits: int = 20
    plc_period_s: float = 1e-3
    current_loop_period_s: float = 125e-6
    gearbox_efficiency: float = 0.95


def lab_drives() -> DriveSpec:
    """Assumed motor-side data of the three joint drives (see :class:`DriveSpec`; Tables 4.2, 4.3 for the rest).

    Returns
    -------
    DriveSpec
    """
    return DriveSpec()


def joint_armature(arm, drives: DriveSpec | None = None):
    """Reflected rotor inertia ``J_m N²`` of each joint drive, kg m²: the armature on the joint coordinates.

    Rotor inertias ``J_m`` are assumed (:class:`DriveSpec`, the thesis prints none), gear ratios ``N`` are those of
    Table 4.3 (``arm.gear_ratio``). The one place it is computed; :class:`flexlib.models.amm.AssumedModesModel`
    takes it as ``armature=``.

    Parameters
    ----------
    arm : ArmParams
        The arm (its ``n_links`` and ``gear_ratio``).
    drives : DriveSpec, optional
        Motor-side data (default :func:`lab_drives`).

    Returns
    -------
    numpy.ndarray (n,)
        kg m².

    Examples
    --------
    >>> [round(float(j), 3) for j in joint_armature(three_link_arm())]
    [3.237, 0.7, 0.061]
    """
    d = lab_drives() if drives is None else drives
    n = int(arm.n_links)
    return np.asarray(d.rotor_inertia, float)[:n] * np.asarray(arm.gear_ratio, float)[:n] ** 2


def encoder_resolution(gear_ratio, bits: int | None = None) -> np.ndarray:
    """Link-side step of each joint encoder: one count of a ``2**bits``-count motor encoder through the gear, rad.

    ``2π / (N 2^bits)`` with the gear ratios ``N`` of Table 4.3 and the motor encoders' resolution of
    :func:`lab_drives` (an assumption: the thesis prints none). The one place the formula lives: the cascade's and
    the virtual lab's encoder models and the benchmark use it.

    Parameters
    ----------
    gear_ratio : sequence of float (n,)
        Gear ratios N_i (> 0).
    bits : int, optional
        Counts per motor revolution as a power of two, 1..32 (default: :func:`lab_drives`' ``encoder_bits``).

    Returns
    -------
    numpy.ndarray (n,)
        rad.

    Examples
    --------
    >>> float(encoder_resolution([100.0], bits=20)[0]) == 2 * math.pi / (100 * 2**20)
    True
    """
    from .checks import count

    b = lab_drives().encoder_bits if bits is None else count("bits", bits, minimum=1, maximum=32)
    N = np.asarray(gear_ratio, float)
    if not np.all(np.isfinite(N) & (N > 0)):
        raise ValueError(f"gear_ratio must hold finite ratios > 0, got {gear_ratio!r}")
    return 2 * np.pi / (N * 2.0**b)


def joint_torque_limits(arm, drives: DriveSpec | None = None, *, rating: str = "peak"):
    """Link-side torque limit of each joint drive, N m: the motor torque through the gearbox, capped by the gearbox.

    ``rating="peak"``: ``min(η N τ_peak, τ_gearbox,max)`` (motor peak torque of Table 4.2, gear ratio N and the
    gearbox maximum acceleration torque of Table 4.3), the short-time limit of a move and the current limit of the
    cascade (Fig. D.3). ``rating="continuous"``: ``min(η N τ_rated, τ_gearbox,nominal)``, what the joint delivers
    indefinitely. The gearbox efficiency η is assumed (:class:`DriveSpec`, 0.95). For the lab arm the gearbox
    limit binds at every joint in both ratings, so η does not change the numbers. The one place it is computed.

    Parameters
    ----------
    arm : ArmParams
        Gear ratios, motor rated/peak torques, gearbox nominal/maximum torques.
    drives : DriveSpec, optional
        Gearbox efficiency (default :func:`lab_drives`).
    rating : {"peak", "continuous"}
        Which motor and gearbox rating.

    Returns
    -------
    numpy.ndarray (n,)
        N m at the joint.

    Examples
    --------
    >>> joint_torque_limits(three_link_arm()).tolist()
    [1400.0, 380.0, 55.0]
    >>> joint_torque_limits(three_link_arm(), rating="continuous").round(1).tolist()
    [933.0, 304.0, 40.0]
    """
    d = lab_drives() if drives is None else drives
    n = int(arm.n_links)
    if rating == "peak":
        motor, gearbox = arm.motor_peak_torque, arm.gearbox_max_torque
    elif rating == "continuous":
        motor, gearbox = arm.motor_rated_torque, arm.gearbox_nominal_torque
    else:
        raise ValueError(f"rating must be 'peak' or 'continuous', got {rating!r}")
    N = np.asarray(arm.gear_ratio, float)[:n]
    return np.minimum(float(d.gearbox_efficiency) * N * np.asarray(motor, float)[:n], np.asarray(gearbox, float)[:n])


def joint_speed_limits(arm, drives: DriveSpec | None = None):
    """Link-side speed limit of each joint, rad/s: the motor's rated speed (Table 4.2) through the gear (Table 4.3).

    ``ω_max = 2π/60 · n_rated / N``. The one place it is computed.

    Parameters
    ----------
    arm : ArmParams
        Rated motor speeds (rpm) and gear ratios.
    drives : DriveSpec, optional
        Accepted for symmetry with :func:`joint_torque_limits`; the rated speeds are the arm's (Table 4.2), so
        the drive assumptions do not enter.

    Returns
    -------
    numpy.ndarray (n,)
        rad/s.

    Examples
    --------
    >>> joint_speed_limits(three_link_arm()).round(3).tolist()
    [2.403, 4.189, 8.976]
    """
    n = int(arm.n_links)
    return np.asarray(arm.motor_rated_speed_rpm, float)[:n] * 2 * np.pi / 60 / np.asarray(arm.gear_ratio, float)[:n]
