"""Jack / Process Simulate exports (SPEC 6.3); the package ``shoulder_fmu.adapters.jack``.

>>> from shoulder_fmu.adapters.jack import read_process_simulate, read_bvh_task, load_mapping
"""

from shoulder_fmu.formats.mapping import DEFAULT_MAPPING, load_mapping

from .bvh import bvh_to_task, read_bvh, read_bvh_task, write_bvh_task
from .process_simulate import read_joint_angle_table, read_process_simulate

__all__ = [
    "bvh_to_task",
    "read_bvh",
    "read_bvh_task",
    "write_bvh_task",
    "DEFAULT_MAPPING",
    "load_mapping",
    "read_joint_angle_table",
    "read_process_simulate",
]
