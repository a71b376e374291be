"""Subjects: stature, mass and sex, directly or as a 3DSSPP percentile (SPEC 4.1)."""

from __future__ import annotations

import dataclasses
import math

from shoulder_fmu._native import SEXES
from shoulder_fmu.errors import InputError

#: NHANES values 3DSSPP used around 2005 (SPEC 4.1): code -> (sex, stature m, mass kg).
PERCENTILES = {
    "5M": ("male", 1.635, 59.7),
    "50M": ("male", 1.755, 80.0),
    "95M": ("male", 1.877, 110.8),
    "5F": ("female", 1.504, 47.9),
    "50F": ("female", 1.617, 65.6),
    "95F": ("female", 1.731, 102.5),
}


@dataclasses.dataclass(frozen=True)
class Subject:
    """A worker. ``stature_m`` in metres, ``mass_kg`` in kilograms, ``sex`` 'male' or 'female'.

    The native core checks the supported ranges when a model is made for the subject.
    """

    stature_m: float
    mass_kg: float
    sex: str = "male"
    name: str = ""

    def __post_init__(self):
        if self.sex not in SEXES:
            raise InputError(f"sex {self.sex!r}: expected 'male' or 'female'", field="sex")
        for field in ("stature_m", "mass_kg"):
            value = getattr(self, field)
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise InputError(f"{value!r} is not a finite number", field=field)

    @classmethod
    def percentile(cls, code: str) -> Subject:
        """A 3DSSPP population percentile: one of 5M, 50M, 95M, 5F, 50F, 95F."""
        key = code.strip().upper()
        if key not in PERCENTILES:
            raise InputError(f"unknown percentile {code!r}: expected one of {', '.join(PERCENTILES)}", field="subject")
        sex, stature, mass = PERCENTILES[key]
        return cls(stature, mass, sex, name=key)

    @property
    def label(self) -> str:
        base = f"{self.sex}, {self.stature_m:.3f} m, {self.mass_kg:.1f} kg"
        return f"{self.name} ({base})" if self.name else base
