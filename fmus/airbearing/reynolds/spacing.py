"""Head-disk spacing h(x, y) from the design, the flying attitude, crown, camber and twist.

Per docs/interface.md, with the reference point at the trailing-edge centre (L, W/2):

    h(x, y) = h_ref + pitch (L - x) + roll (y - W/2) + d(x, y) + c(x, y)

with d >= 0 the recess depth of the etch level at (x, y) and c the crown/camber/twist profile
(zero at the reference point; design.SliderDesign.profile). Pitch > 0 lifts the leading edge,
roll > 0 lifts the y = W side. The attitude part is linear in (h_ref, pitch, roll), so its
sensitivities are (1, L - x, y - W/2).
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np

from .design import SliderDesign


class SpacingError(ValueError):
    """The slider touches or penetrates the disk: the spacing is not positive somewhere."""


@dataclass(frozen=True)
class Attitude:
    """Flying attitude: spacing at the trailing-edge centre (m), pitch and roll (rad)."""

    flying_height: float
    pitch: float
    roll: float = 0.0

    def __post_init__(self):
        for name in ("flying_height", "pitch", "roll"):
            value = getattr(self, name)
            if isinstance(value, bool) or not (isinstance(value, numbers.Real) and math.isfinite(value)):
                raise SpacingError(f"attitude {name} = {value!r} must be a finite number (SI: m or rad)")
            object.__setattr__(self, name, float(value))

    def as_array(self) -> np.ndarray:
        return np.array([self.flying_height, self.pitch, self.roll])

    @classmethod
    def from_array(cls, a) -> "Attitude":
        return cls(float(a[0]), float(a[1]), float(a[2]))


class SurfaceSamples:
    """Spacing at fixed points of the slider: the design part is evaluated once, the attitude per call."""

    def __init__(self, design: SliderDesign, x: np.ndarray, y: np.ndarray, recess: np.ndarray | None = None):
        self.x = np.asarray(x, float)
        self.y = np.asarray(y, float)
        d = design.recess(self.x, self.y) if recess is None else recess
        self.static = d + design.profile(self.x, self.y)
        self.arm_pitch = design.length - self.x
        self.arm_roll = self.y - 0.5 * design.width

    def spacing(self, attitude: Attitude) -> np.ndarray:
        """h at the sample points (m): ((h_ref + pitch arm_pitch) + roll arm_roll) + static, accumulated in place
        (a quarter less time than the expression's temporaries at 32 000 samples, the same values)."""
        h = self.arm_pitch * attitude.pitch
        h += attitude.flying_height
        h += self.arm_roll * attitude.roll
        h += self.static
        return h

    def sensitivities(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """dh/d(h_ref, pitch, roll) at the sample points (1, m/rad, m/rad)."""
        return np.ones_like(self.x), self.arm_pitch, self.arm_roll


def corner_arms(design: SliderDesign) -> np.ndarray:
    """dh/d(h_ref, pitch, roll) at the slider's four corners, (4, 3): the spacing of the attitude's plane there is
    corner_arms(design) @ attitude.as_array(), and its minimum over the slider is at one of them."""
    return np.array([[1.0, design.length - x, y - 0.5 * design.width]
                     for x in (0.0, design.length) for y in (0.0, design.width)])


def spacing(design: SliderDesign, attitude: Attitude, x, y) -> np.ndarray:
    """h(x, y) (m) at points of the slider frame for the given attitude."""
    return SurfaceSamples(design, x, y).spacing(attitude)
