"""ETA uncertainty: departure-time errors and along-track speed factors, to stress plans.

A plan is made on the nominal schedule (scheduled departures, cruise speeds). The flights then
fly with their actual departures and speeds:

- **departure error** e_f (s) added to the planned release: ``normal`` (mean μ, sd σ),
  ``uniform`` (the same mean and sd: width σ·√12) or ``lognormal`` (a positive delay with mean
  μ > 0 and sd σ); a flight never leaves before its scheduled departure, so an early error
  on a flight without ground delay is cut there (ground delay stays >= 0);
- **speed factor** (1 + g_f), g_f ~ N(0, σ_v), multiplying the flight's cruise speed (wind,
  performance), clipped to the aircraft's speed envelope.

Both are off by default (the paper's setting). Their draws use their own random stream per
run, child 1 of the run's seed, so switching them on changes nothing else about the run, and
the same seed gives the same errors on any batch size or number of workers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from deconflict.errors import InputError

if TYPE_CHECKING:
    import numpy as np

    from deconflict.airspace.network import AircraftPerformance
    from deconflict.demand.schedule import Schedule

DEPARTURE_ERRORS = ("none", "normal", "lognormal", "uniform")
"""Distributions of the departure error."""
MAX_DEPARTURE_SD_S = 3600.0
"""Largest departure-error spread accepted [s]."""
MAX_SPEED_FACTOR_SD = 0.5
"""Largest speed-factor spread accepted (a fraction of cruise speed)."""


@dataclass(frozen=True)
class Uncertainty:
    """How actual departures and speeds differ from the planned ones."""

    departure: str = "none"
    """Distribution of the departure error, one of :data:`DEPARTURE_ERRORS`."""
    departure_mean_s: float = 0.0
    """Mean departure error μ [s] (positive: late)."""
    departure_sd_s: float = 0.0
    """Standard deviation σ of the departure error [s]."""
    speed_factor_sd: float = 0.0
    """Standard deviation σ_v of the cruise-speed factor (0.03 = 3 %)."""

    def __post_init__(self) -> None:
        if self.departure not in DEPARTURE_ERRORS:
            raise InputError(
                f"unknown departure-error distribution '{self.departure}': use one of "
                f"{', '.join(DEPARTURE_ERRORS)}"
            )
        for name, value, top in (
            (
                "departure_mean_s (--departure-error MEAN)",
                self.departure_mean_s,
                MAX_DEPARTURE_SD_S,
            ),
            ("departure_sd_s (--departure-error SD)", self.departure_sd_s, MAX_DEPARTURE_SD_S),
        ):
            if not (math.isfinite(value) and abs(value) <= top):
                raise InputError(f"{name} must be finite and within ±{top:g} s (got {value})")
        if self.departure_sd_s < 0:
            raise InputError(
                f"departure_sd_s (--departure-error SD) must be >= 0 s (got {self.departure_sd_s})"
            )
        if self.departure == "lognormal" and not self.departure_mean_s > 0:
            raise InputError(
                "a lognormal departure error is a delay: its mean must be > 0 s "
                f"(got {self.departure_mean_s}); write lognormal:MEAN:SD"
            )
        if not (
            math.isfinite(self.speed_factor_sd) and 0 <= self.speed_factor_sd <= MAX_SPEED_FACTOR_SD
        ):
            raise InputError(
                f"speed_factor_sd (--speed-factor-sd) must be in [0, {MAX_SPEED_FACTOR_SD:g}] "
                f"(got {self.speed_factor_sd})"
            )

    @property
    def active(self) -> bool:
        """Whether anything differs from the plan."""
        departs = self.departure != "none" and (
            self.departure_sd_s > 0 or self.departure_mean_s != 0
        )
        return departs or self.speed_factor_sd > 0

    def departure_errors(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """n departure errors [s]."""
        import numpy as np

        mu, sd = self.departure_mean_s, self.departure_sd_s
        if self.departure == "none":
            return np.zeros(n)
        if self.departure == "normal":
            return rng.normal(mu, sd, size=n)
        if self.departure == "uniform":
            half = sd * math.sqrt(3.0)
            return rng.uniform(mu - half, mu + half, size=n)
        sigma2 = math.log1p((sd / mu) ** 2)  # lognormal with mean mu and sd sd
        return rng.lognormal(math.log(mu) - sigma2 / 2, math.sqrt(sigma2), size=n)

    def speed_factors(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """n cruise-speed factors (1 + g)."""
        import numpy as np

        if self.speed_factor_sd == 0:
            return np.ones(n)
        return 1.0 + rng.normal(0.0, self.speed_factor_sd, size=n)

    def apply(
        self,
        schedule: Schedule,
        release_s: np.ndarray,
        rng: np.random.Generator,
        aircraft: AircraftPerformance,
    ) -> tuple[Schedule, np.ndarray]:
        """The schedule and releases as flown: errors added, speeds scaled (in the envelope)."""
        import numpy as np

        from deconflict.demand.schedule import Schedule

        n = len(schedule)
        released = np.maximum(
            release_s + self.departure_errors(rng, n), schedule.scheduled_departure_s
        )
        speeds = schedule.cruise_speed_mps
        if speeds is not None and self.speed_factor_sd > 0:
            speeds = np.clip(
                speeds * self.speed_factors(rng, n), aircraft.min_speed_mps, aircraft.max_speed_mps
            )
        flown = Schedule(schedule.flight_id, schedule.route, schedule.scheduled_departure_s, speeds)
        return flown, released

    def label(self) -> str:
        """Short text, e.g. ``departures normal(0, 15 s), speed ±3 %``."""
        parts = []
        if self.departure != "none":
            parts.append(
                f"departures {self.departure}({self.departure_mean_s:g}, {self.departure_sd_s:g} s)"
            )
        if self.speed_factor_sd:
            parts.append(f"speed ±{self.speed_factor_sd:.0%}")
        return ", ".join(parts) or "none"


def parse_departure_error(text: str | None) -> tuple[str, float, float]:
    """``--departure-error`` text: ``DIST:SD`` or ``DIST:MEAN:SD`` → (distribution, mean, sd).

    Raises:
        InputError: not of that form, or not numbers.
    """
    if text is None or text == "none":
        return "none", 0.0, 0.0
    parts = text.split(":")
    if len(parts) not in (2, 3) or parts[0] not in DEPARTURE_ERRORS[1:]:
        raise InputError(
            f"--departure-error '{text}': write DIST:SD or DIST:MEAN:SD with DIST one of "
            f"{', '.join(DEPARTURE_ERRORS[1:])} (e.g. normal:15, lognormal:30:20)"
        )
    try:
        numbers = [float(p) for p in parts[1:]]
    except ValueError:
        raise InputError(f"--departure-error '{text}': MEAN and SD must be numbers") from None
    mean, sd = (0.0, numbers[0]) if len(numbers) == 1 else (numbers[0], numbers[1])
    if parts[0] == "lognormal" and len(numbers) == 1:
        mean = sd  # a delay of mean SD and sd SD, unless the mean is given
    return parts[0], mean, sd
