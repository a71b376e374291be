"""shoulder-fmu: the Dickerson, Chaffin & Hughes (2007) musculoskeletal shoulder model.

The per-frame model is the native C99 core; this package holds the Python API over it (plain arrays and
DataFrames with units in the column names), task I/O, the CLI, authoring, reports and the FMU build.

    >>> import shoulder_fmu as sf
    >>> result = sf.analyze(task_dataframe, sf.Subject.percentile("50M"))
"""

from shoulder_fmu.analysis import analyze
from shoulder_fmu.errors import InputError
from shoulder_fmu.model import Options, ShoulderModel
from shoulder_fmu.subject import Subject

__version__ = "0.1.0"
__all__ = ["InputError", "Subject", "Options", "ShoulderModel", "analyze", "__version__"]
