"""The two vector types of the control maths' signatures.

The hot paths work on three plain floats (small numpy arrays cost more than the maths
on them); the public functions accept either form.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["Vec3", "Vec3Like"]

Vec3 = tuple[float, float, float]
"""Three plain floats ``(x, y, z)``."""

Vec3Like = np.ndarray | Sequence[float]
"""A vector of shape (3,): a numpy array or three floats."""
