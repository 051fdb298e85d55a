"""The equivalent model (the paper's Eqs. 3–40): a scene's device coefficients, and the
stationary RMS responses and transfer functions of the non-dimensional SDOF-PID (or SDOF-TMD),
as ``pidlab model coefficients / rms / transfer``."""

from __future__ import annotations

from typing import Any, Dict, Optional

import numpy as np

from . import _pidlab

__all__ = ["coefficients", "rms", "transfer", "building", "opensees_script"]


def coefficients(
    scene, frequency_hz: float = 2.0, linearisation_overlap_m: Optional[float] = None
) -> Dict[str, Any]:
    """Inertance, rolling friction, Hertz contact, λ, c_d, k_d and the linear-particle
    impedance of ``scene``'s damper at ``frequency_hz``; Hertz linearised at
    ``linearisation_overlap_m`` (None: the static overlap of a particle on the floor)."""
    return _pidlab.model.coefficients(scene._s, frequency_hz, linearisation_overlap_m)


def rms(
    mu: float,
    xi1: float,
    xi2: float,
    delta1: float,
    delta2: float = 0.0,
    system: str = "pid",
    spectrum: str = "white-noise",
    ground_damping: float = 0.45,
    ground_frequency_ratio: float = 1.0,
    method: str = "lyapunov",
) -> Dict[str, float]:
    """σ_U, σ_Fd and γ_U, γ_Fd (Eqs. 36–40) for S0 = 1, ω = 1; ``system`` "pid" or "tmd",
    ``spectrum`` "white-noise" or "kanai-tajimi" (ξ_g, α_g = ω_g/ω)."""
    return _pidlab.model.rms(
        mu, xi1, xi2, delta1, delta2, system, spectrum, ground_damping,
        ground_frequency_ratio, method,
    )


def transfer(
    mu: float,
    xi1: float,
    xi2: float,
    delta1: float,
    delta2: float = 0.0,
    system: str = "pid",
    alpha_min: float = 0.1,
    alpha_max: float = 3.0,
    points: int = 31,
) -> Dict[str, np.ndarray]:
    """|H_U|·ω², |H_Fd| and the uncontrolled references over log-spaced α = ω0/ω."""
    return _pidlab.model.transfer(
        mu, xi1, xi2, delta1, delta2, system, alpha_min, alpha_max, points
    )


def building(
    masses_kg,
    stiffnesses_n_per_m,
    damping: Dict[str, Any],
    placements=None,
    s0: Optional[float] = None,
    spectrum: Optional[Dict[str, Any]] = None,
) -> Dict[str, Any]:
    """A linear shear building with PIDs on any storeys (docs/model.md §9).

    ``damping``: ``{"kind": "rayleigh", "modes": [1, 2], "ratios": [0.02, 0.02]}`` or
    ``{"kind": "modal", "ratios": [...]}`` (one per mode). ``placements``: dicts of ``storey``
    (1-based), ``count``, ``inertance_kg``, ``damping_n_s_per_m``, ``stiffness_n_per_m``,
    ``series_stiffness_n_per_m`` and optionally ``order`` (``"inerter-below"``, the default, or
    ``"inerter-above"``). Returns the bare building's ``periods_s``, the ``damped_modes`` with
    the PIDs, ``m``, ``c``, ``k`` (floors, then one internal node per placement) and, with
    ``s0`` (m²/s³), the stationary ``rms`` of every output under white noise; or with
    ``spectrum`` (``{"kind": "kanai-tajimi", "s0": ..., "ground_frequency_rad_per_s": ...,
    "ground_damping": ...}``) under that."""
    return _pidlab.model.building(
        list(masses_kg), list(stiffnesses_n_per_m), damping, placements, s0, spectrum
    )


def opensees_script(masses_kg, stiffnesses_n_per_m, damping: Dict[str, Any], placements=None) -> str:
    """The building of :func:`building` with its PIDs as an OpenSeesPy script (Rayleigh
    damping only): ``python model.py matrices OUT.json`` writes M, C, K and the undamped
    frequencies OpenSees assembles; ``python model.py history RECORD.json N OUT.json`` runs the
    record (``{"dt_s", "values_m_per_s2"}``) by Newmark at dt_s/N."""
    return _pidlab.model.opensees_script(
        list(masses_kg), list(stiffnesses_n_per_m), damping, placements
    )
