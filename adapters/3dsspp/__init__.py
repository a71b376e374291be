"""3DSSPP batch and export files (SPEC 6.1-6.2); the package ``shoulder_fmu.adapters.threedsspp``.

>>> from shoulder_fmu.adapters.threedsspp import read_batch, write_batch, read_export
"""

from .batch import read_batch, write_batch
from .export import read_export
from .segments import posture_from_segment_angles, segment_angles, segment_vector

__all__ = [
    "read_batch",
    "write_batch",
    "read_export",
    "posture_from_segment_angles",
    "segment_angles",
    "segment_vector",
]
