"""Geography and air data at the BlueSky boundary: local metres <-> lat/lon, TAS -> CAS.

BlueSky speaks latitude/longitude and calibrated airspeed; the simulator speaks a local
east/north frame in metres and true airspeed. The frame is the network's own
(:func:`deconflict.airspace.network.project_latlon`, equirectangular around
``Network.origin_latlon``), so a position converted to lat/lon and back lands where it
started to float precision. A network given in x/y metres has no geographic place: the
caller must give one (``--origin LAT,LON``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from deconflict.airspace.network import Network, project_latlon
from deconflict.errors import InputError
from deconflict.units import EARTH_RADIUS_M

ISA_P0_PA = 101_325.0
"""Sea-level pressure of the International Standard Atmosphere [Pa]."""
ISA_RHO0_KGM3 = 1.225
"""Sea-level density [kg/m³]."""
ISA_T0_K = 288.15
"""Sea-level temperature [K]."""
ISA_LAPSE_KPM = -0.0065
"""Temperature lapse rate of the troposphere [K/m]."""
GAS_CONSTANT = 287.05287
"""Specific gas constant of air [J/(kg K)]."""
GRAVITY_MPS2 = 9.80665
"""Standard gravity [m/s²]."""
GAMMA = 1.4
"""Ratio of specific heats of air."""


@dataclass(frozen=True)
class GeoFrame:
    """The local frame's geographic origin; converts positions both ways."""

    lat0: float
    """Latitude of the frame's origin [deg]."""
    lon0: float
    """Longitude of the frame's origin [deg]."""

    def to_latlon(self, xy_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(lat, lon) [deg] of positions ``xy_m`` (..., 2) [m] (inverse of :meth:`to_xy`)."""
        xy = np.asarray(xy_m, dtype=float)
        k = math.pi / 180.0
        lat = self.lat0 + xy[..., 1] / EARTH_RADIUS_M / k
        lon = self.lon0 + xy[..., 0] / (EARTH_RADIUS_M * math.cos(self.lat0 * k)) / k
        return lat, lon

    def to_xy(self, lat: np.ndarray, lon: np.ndarray) -> np.ndarray:
        """Positions (..., 2) [m] of (lat, lon) [deg], in the network's frame."""
        return project_latlon(np.asarray(lat), np.asarray(lon), self.lat0, self.lon0)


def parse_origin(text: str | None) -> tuple[float, float] | None:
    """``"LAT,LON"`` [deg] as a pair (None stays None); bad text is an :class:`InputError`."""
    if text is None:
        return None
    parts = text.replace(" ", "").split(",")
    try:
        lat, lon = (float(p) for p in parts)
    except ValueError:
        raise InputError(
            f"--origin '{text}': give the frame origin as LAT,LON in degrees, e.g. 30.0,-90.0"
        ) from None
    if not (-90.0 < lat < 90.0 and -180.0 <= lon <= 180.0):
        raise InputError(f"--origin '{text}': latitude must lie in (-90, 90), longitude in ±180")
    return lat, lon


def geo_frame(network: Network, origin: tuple[float, float] | None = None) -> GeoFrame:
    """The frame of ``network`` on the globe.

    A network read from lat/lon carries its origin; ``origin`` must then be absent or equal
    to it (another origin would move the network). A network in x/y metres needs ``origin``.

    Raises:
        InputError: naming ``--origin`` when the network has no geographic reference.
    """
    own = network.origin_latlon
    if own is None:
        if origin is None:
            raise InputError(
                f"network '{network.name}' is given in local x/y metres and BlueSky needs "
                "lat/lon: give it a geographic reference with --origin LAT,LON (the "
                "latitude and longitude of the point x = 0, y = 0)"
            )
        return GeoFrame(*origin)
    if origin is not None and not np.allclose(origin, own, atol=1e-9):
        raise InputError(
            f"--origin {origin[0]:g},{origin[1]:g}: network '{network.name}' is given in "
            f"lat/lon with its own origin {own[0]:g},{own[1]:g}; leave --origin out"
        )
    return GeoFrame(*own)


def isa(altitude_m: float) -> tuple[float, float]:
    """(pressure [Pa], density [kg/m³]) of the ISA troposphere at ``altitude_m`` (< 11 km)."""
    t = ISA_T0_K + ISA_LAPSE_KPM * altitude_m
    p = ISA_P0_PA * (t / ISA_T0_K) ** (-GRAVITY_MPS2 / (ISA_LAPSE_KPM * GAS_CONSTANT))
    return p, p / (GAS_CONSTANT * t)


def tas_to_cas_mps(tas_mps: np.ndarray | float, altitude_m: float) -> np.ndarray:
    """Calibrated airspeed [m/s] of true airspeed ``tas_mps`` at ``altitude_m`` (ISA, no wind).

    BlueSky's CRE and SPD take CAS; our speeds are true airspeeds. At 400 ft the two differ
    by 0.6 %, which would show as a 0.6 % arrival-time difference if passed on as is.
    """
    p, rho = isa(altitude_m)
    tas = np.asarray(tas_mps, dtype=float)
    e = (GAMMA - 1.0) / GAMMA
    qc = p * ((1.0 + e / 2.0 * rho / p * tas**2) ** (1.0 / e) - 1.0)
    return np.sqrt(2.0 / e * ISA_P0_PA / ISA_RHO0_KGM3 * ((qc / ISA_P0_PA + 1.0) ** e - 1.0))
