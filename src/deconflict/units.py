"""Unit conversions between aviation units and SI, in one place.

Everything inside deconflict is SI (metres, seconds, metres per second); the
conversions below are used only at the edges (files, CLI, tables, plots).
"""

KT_TO_MPS = 1852.0 / 3600.0
"""One knot in metres per second."""
FT_TO_M = 0.3048
"""One foot in metres."""
NM_TO_M = 1852.0
"""One nautical mile in metres."""
EARTH_RADIUS_M = 6_371_000.0
"""Mean Earth radius [m] used by the local tangent-plane projection."""


def kt_to_mps(kt: float) -> float:
    """Knots to metres per second."""
    return kt * KT_TO_MPS


def mps_to_kt(mps: float) -> float:
    """Metres per second to knots."""
    return mps / KT_TO_MPS


def ft_to_m(ft: float) -> float:
    """Feet to metres."""
    return ft * FT_TO_M


def m_to_ft(m: float) -> float:
    """Metres to feet."""
    return m / FT_TO_M
