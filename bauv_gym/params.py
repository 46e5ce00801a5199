"""Thesis parameters as frozen dataclasses (SI units; source on every field).

Nominal values are what the thesis prints and what controllers design from.
The "true" plant of an episode is a copy with randomised fin coefficients
(:func:`FinCoefficients.scaled`); nothing here is mutated.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

NUM_HARMONICS = 4  # M, thesis sec. 2.2 ("For our control design we have used M=4")
NUM_FOURIER = 2 * NUM_HARMONICS + 1  # length of phi, eq. 2.6


@dataclass(frozen=True)
class Environment:
    """Water and forward speed."""

    rho: float = 1000.0  # kg/m^3, water density (sec. 2.1; value not printed, fresh water)
    g: float = 9.81  # m/s^2
    forward_speed: float = 0.8  # m/s, U, sec. 4.6 / 5.3 / App. I


@dataclass(frozen=True)
class DiveHull:
    """Dive-plane hull, App. I.1 / sec. 4.6 (from the thesis's ref. [6]).

    The thesis prints the eight primed coefficients with duplicated names
    (z'_q twice, z'_w twice, M'_q twice); read in order they are
    Z'_qdot, Z'_wdot, Z'_q, Z'_w, M'_qdot, M'_wdot, M'_q, M'_w (docs/model.md).
    """

    length: float = 1.282  # m, l, App. I.1
    mass: float = 4.1548  # kg, m, App. I.1
    inertia_y: float = 0.5732  # kg m^2, I_y, App. I.1
    x_g: float = 0.0  # m, x_G, App. I.1
    z_g: float = 0.578802e-8  # m, z_G, App. I.1
    x_b: float = 0.0  # m, x_B = 0, sec. 2.1
    z_b: float = 0.0  # m, z_B = 0, sec. 2.1
    zp_qdot: float = -0.825e-5  # -, Z'_qdot, App. I.1 (1st entry)
    zp_wdot: float = -0.825e-5  # -, Z'_wdot, App. I.1 (2nd entry)
    zp_q: float = -0.238e-2  # -, Z'_q, App. I.1 (3rd entry)
    zp_w: float = -0.738e-2  # -, Z'_w, App. I.1 (4th entry)
    mp_qdot: float = -0.16e-3  # -, M'_qdot, App. I.1 (5th entry)
    mp_wdot: float = -0.825e-5  # -, M'_wdot, App. I.1 (6th entry)
    mp_q: float = -0.117e-2  # -, M'_q, App. I.1 (7th entry)
    mp_w: float = 0.314e-2  # -, M'_w, App. I.1 (8th entry)


@dataclass(frozen=True)
class YawHull:
    """Yaw-plane hull, App. I.2 / sec. 5.3 (already dimensional, SI)."""

    length: float = 1.391  # m, l, App. I.2
    mass: float = 18.826  # kg, m, App. I.2
    inertia_z: float = 1.77  # kg m^2, I_z, App. I.2
    x_g: float = -0.012  # m, X_G, App. I.2
    y_g: float = 0.0  # m, Y_G, App. I.2
    y_rdot: float = -0.3781  # kg m, Y_rdot, App. I.2
    y_vdot: float = -5.6198  # kg, Y_vdot, App. I.2
    y_r: float = 1.1694  # kg (times U r -> N), Y_r, App. I.2
    y_v: float = -12.0868  # kg/m (times U v -> N), Y_v, App. I.2
    n_rdot: float = -0.3781  # kg m^2, N_rdot, App. I.2
    n_vdot: float = -0.8967  # kg m, N_vdot, App. I.2
    n_r: float = -1.0186  # kg m, N_r, App. I.2
    n_v: float = -4.9587  # kg, N_v, App. I.2


@dataclass(frozen=True)
class FinCoefficients:
    """Fourier coefficient vectors of one fin, eq. 2.7 (N, N/rad, N m, N m/rad).

    Order of each vector: (c0, s1, c1, s2, c2, s3, c3, s4, c4), matching
    phi = [1, sin wt, cos wt, ..., sin 4wt, cos 4wt] of eq. 2.6.
    """

    f_a: tuple[float, ...]  # N, force at beta = 0
    f_b: tuple[float, ...]  # N/rad, d force / d beta
    m_a: tuple[float, ...]  # N m, moment at beta = 0
    m_b: tuple[float, ...]  # N m/rad, d moment / d beta

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            values = getattr(self, field.name)
            if len(values) != NUM_FOURIER:
                raise ValueError(
                    f"{field.name} has {len(values)} entries; expected {NUM_FOURIER} (M = {NUM_HARMONICS})"
                )

    def as_matrix(self) -> np.ndarray:
        """Columns (f_a, f_b, m_a, m_b), shape (9, 4)."""
        return np.column_stack([self.f_a, self.f_b, self.m_a, self.m_b]).astype(float)

    def scaled(self, scale: float | np.ndarray) -> "FinCoefficients":
        """Scalar: all four vectors times `scale` (thesis perturbation, e.g. 0.75).
        Array of shape (9, 4): each coefficient times its own factor."""
        factors = np.broadcast_to(np.asarray(scale, dtype=float), (NUM_FOURIER, 4))
        mat = self.as_matrix() * factors
        return FinCoefficients(*(tuple(float(v) for v in mat[:, j]) for j in range(4)))

    def with_ripple(self, ripple_scale: float) -> "FinCoefficients":
        """The harmonics n >= 1 of eq. 2.7 (the ripple about the period mean) times `ripple_scale`, the means a_0, b_0 kept.

        0 leaves the mean load a_0 + beta b_0 (a_0 = 0 in both printed sets: the bias part alone); 1 is the load as printed.
        """
        factors = np.ones((NUM_FOURIER, 4))
        factors[1:] = ripple_scale
        return self.scaled(factors)


# Sec. 3.3 (also printed in sec. 4.6 and 5.3): the yaw set, reused for the ch. 4 dive cases.
FINS_SEC_3_3 = FinCoefficients(
    f_a=(0, -40.0893, -43.6632, -0.3885, 0.6215, 6.2154, -10.1777, -0.1554, 0.6992),
    f_b=(68.9975, 0.4451, -16.4704, 64.1009, -19.5864, -0.8903, -2.2257, 2.2257, 4.8966),
    m_a=(0, 0.6037, 0.4895, 0, -0.0054, 0, -0.0925, 0, -0.0054),
    m_b=(-0.4986, -0.3739, -0.0935, -0.2493, 0.1246, 0.0312, -0.0312, 0.0935, 0),
)

# Sec. 6.4: the dive set of chapter 6.
FINS_SEC_6_4 = FinCoefficients(
    f_a=(0, -6.8175, -8.2597, -0.1748, 0.1311, -0.3496, -4.0643, 0, 0),
    f_b=(74.3671, -11.0173, -26.0410, -38.5607, -21.0331, -3.2551, 2.2535, 5.5087, 2.2535),
    m_a=(0, 0.0803, 0.1193, 0.0023, 0, 0, -0.0138, 0.0023, 0),
    m_b=(-0.6178, -0.3681, 0.2235, -0.1840, -0.0263, -0.0526, -0.0131, 0.0131, 0.0263),
)

FIN_SETS: dict[str, FinCoefficients] = {"sec3.3": FINS_SEC_3_3, "sec6.4": FINS_SEC_6_4}

# Fin moment arm d_cg per chapter (m): ch. 3 and 5: sec. 3.3; ch. 4: sec. 4.6; ch. 6: sec. 6.4
# (sec. 6.4 prints 0.03 m once and then "chosen to be 0.02 m"; we use 0.02, docs/model.md).
D_CG_BY_CHAPTER = {3: 0.02, 4: 0.15, 5: 0.02, 6: 0.02}


@dataclass(frozen=True)
class _FinDriven:
    """What both plants share: the fin set, the fin frequency, the fluid; a copy with other fins."""

    fins: FinCoefficients = FINS_SEC_3_3
    fin_frequency: float = 8.0  # Hz, f, sec. 3.3 and 4.6
    env: Environment = Environment()

    @property
    def fin_omega(self) -> float:
        """rad/s, w_f = 2 pi f."""
        return 2.0 * np.pi * self.fin_frequency

    def with_fins(self, fins: FinCoefficients):
        return dataclasses.replace(self, fins=fins)


@dataclass(frozen=True)
class DivePlant(_FinDriven):
    """Everything the dive-plane model needs."""

    hull: DiveHull = DiveHull()
    d_cg: float = D_CG_BY_CHAPTER[4]  # m, fin moment arm, sec. 4.6


@dataclass(frozen=True)
class YawPlant(_FinDriven):
    """Everything the yaw-plane model needs."""

    hull: YawHull = YawHull()
    d_cg: float = D_CG_BY_CHAPTER[3]  # m, fin moment arm, sec. 3.3


class DiveCoefficients(NamedTuple):
    """Dimensional coefficients of eq. 2.3, flat floats (usable by numba)."""

    mass: float
    inertia_y: float
    x_g: float
    z_g: float
    x_gb_weight: float  # (x_G - x_B) W, N m
    z_gb_weight: float  # (z_G - z_B) W, N m
    z_qdot: float  # 0.5 rho l^4 Z'_qdot
    z_wdot: float  # 0.5 rho l^3 Z'_wdot
    z_q: float  # 0.5 rho l^3 Z'_q
    z_w: float  # 0.5 rho l^2 Z'_w
    m_qdot: float  # 0.5 rho l^5 M'_qdot
    m_wdot: float  # 0.5 rho l^4 M'_wdot
    m_q: float  # 0.5 rho l^4 M'_q
    m_w: float  # 0.5 rho l^3 M'_w
    speed: float  # U
    d_cg: float
    # inverse of the 2x2 mass matrix of the (w, q) rows
    inv11: float
    inv12: float
    inv21: float
    inv22: float


class YawCoefficients(NamedTuple):
    """Coefficients of eq. 2.9 (already dimensional), flat floats."""

    mass: float
    x_g: float
    y_g: float
    y_r: float
    y_v: float
    n_r: float
    n_v: float
    speed: float
    d_cg: float
    inv11: float
    inv12: float
    inv21: float
    inv22: float


def _inverse2(a11: float, a12: float, a21: float, a22: float) -> tuple[float, float, float, float]:
    det = a11 * a22 - a12 * a21
    return a22 / det, -a12 / det, -a21 / det, a11 / det


def dive_coefficients(plant: DivePlant) -> DiveCoefficients:
    """Eq. 2.3: the 0.5 rho l^k factors, exactly as the thesis writes them."""
    h, rho = plant.hull, plant.env.rho
    half = 0.5 * rho
    length = h.length
    weight = h.mass * plant.env.g  # neutrally buoyant: W = B
    z_qdot = half * length**4 * h.zp_qdot
    z_wdot = half * length**3 * h.zp_wdot
    m_qdot = half * length**5 * h.mp_qdot
    m_wdot = half * length**4 * h.mp_wdot
    # Mass matrix of the (w_dot, q_dot) terms, sec. 2.1 linearisation.
    inv = _inverse2(h.mass - z_wdot, -h.mass * h.x_g - z_qdot, -h.mass * h.x_g - m_wdot, h.inertia_y - m_qdot)
    return DiveCoefficients(
        mass=h.mass,
        inertia_y=h.inertia_y,
        x_g=h.x_g,
        z_g=h.z_g,
        x_gb_weight=(h.x_g - h.x_b) * weight,
        z_gb_weight=(h.z_g - h.z_b) * weight,
        z_qdot=z_qdot,
        z_wdot=z_wdot,
        z_q=half * length**3 * h.zp_q,
        z_w=half * length**2 * h.zp_w,
        m_qdot=m_qdot,
        m_wdot=m_wdot,
        m_q=half * length**4 * h.mp_q,
        m_w=half * length**3 * h.mp_w,
        **_speed_arm_and_inverse(plant, inv),
    )


def _speed_arm_and_inverse(plant: DivePlant | YawPlant, inv: tuple[float, float, float, float]) -> dict[str, float]:
    """The coefficient fields both planes have: forward speed U, fin arm d_cg, the 2x2 mass-matrix inverse."""
    return {"speed": plant.env.forward_speed, "d_cg": plant.d_cg, "inv11": inv[0], "inv12": inv[1], "inv21": inv[2], "inv22": inv[3]}


def yaw_coefficients(plant: YawPlant) -> YawCoefficients:
    """Eq. 2.9 coefficients and the inverse of its mass matrix (sec. 2.3)."""
    h = plant.hull
    inv = _inverse2(h.mass - h.y_vdot, h.mass * h.x_g - h.y_rdot, h.mass * h.x_g - h.n_vdot, h.inertia_z - h.n_rdot)
    return YawCoefficients(
        mass=h.mass,
        x_g=h.x_g,
        y_g=h.y_g,
        y_r=h.y_r,
        y_v=h.y_v,
        n_r=h.n_r,
        n_v=h.n_v,
        **_speed_arm_and_inverse(plant, inv),
    )
