"""ctypes bindings of the native core (``shoulder_fmu/core/include/shoulder.h``): every C signature is
declared here once. Arrays cross the boundary as numpy buffers without copies."""

from __future__ import annotations

import ctypes
import importlib.util

import numpy as np

# The built core, located like a module of the package (find_spec only finds the file; it is not imported): inside
# the package in a wheel, in the build tree in the development install (make install: an editable install), where
# the lookup first rebuilds it if a C source changed.
_LIB_SPEC = importlib.util.find_spec("shoulder_fmu.libshoulder_core")
if _LIB_SPEC is None:
    raise ImportError(
        "the native core libshoulder_core.so was not built: install the package (`make install` in a checkout, "
        "or `pip install .`); a checkout that was not installed cannot be imported"
    )
lib = ctypes.CDLL(_LIB_SPEC.origin)

# Status codes (sm_status), same order as fmi2Status.
OK, WARNING, DISCARD, ERROR = 0, 1, 2, 3

SEQ_YXY, SEQ_321, SEQ_231 = 0, 1, 2

_p = ctypes.c_void_p
_dp = ctypes.POINTER(ctypes.c_double)
_ip = ctypes.POINTER(ctypes.c_int)


def _declare(name, restype, *argtypes):
    f = getattr(lib, name)
    f.restype = restype
    f.argtypes = list(argtypes)
    return f


def _text(function: str):
    """A core function of an index returning a string, as one returning str (or None)."""
    f = _declare(function, ctypes.c_char_p, ctypes.c_int)
    return lambda i: None if (value := f(i)) is None else value.decode()


def _names(function: str) -> tuple[str, ...]:
    """The names a core function gives for i = 0, 1, ... until it returns NULL."""
    f = _text(function)
    names = []
    while (n := f(len(names))) is not None:
        names.append(n)
    return tuple(names)


def _quantities() -> list[dict]:
    count = _declare("sm_quantity_count", ctypes.c_int)()
    factor = _declare("sm_quantity_factor", ctypes.c_double, ctypes.c_int)
    integer = _declare("sm_quantity_integer", ctypes.c_int, ctypes.c_int)
    text = {key: _text(f"sm_quantity_{key}") for key in ("name", "unit", "table_unit", "suffix")}
    return [
        dict(**{key: f(q) for key, f in text.items()}, factor=factor(q), integer=bool(integer(q))) for q in range(count)
    ]


#: Quantities (sm_quantity, SM_QUANTITY_TABLE) by index: name (ANGLE, FORCE, ...), SI unit, table unit (that of the
#: tables, the Python API and messages), column suffix and factor from SI to the table unit, and whether the values
#: are integers.
QUANTITIES = _quantities()
#: Quantity index by name (SM_QTY_FLAG is QUANTITY["FLAG"]).
QUANTITY = {row["name"]: q for q, row in enumerate(QUANTITIES)}
#: The quantities whose values are integers (flags, counts and codes).
INTEGER_QUANTITIES = tuple(q for q, row in enumerate(QUANTITIES) if row["integer"])
#: Column suffixes of the core's tables ('_deg', '_N', ...).
UNIT_SUFFIXES = tuple(sorted({row["suffix"] for row in QUANTITIES if row["suffix"]}))


def _options_table() -> list[dict]:
    count = _declare("sm_option_count", ctypes.c_int)()
    kind = _declare("sm_option_type", ctypes.c_int, ctypes.c_int)
    qty = _declare("sm_option_quantity", ctypes.c_int, ctypes.c_int)
    numbers = {key: _declare(f"sm_option_{key}", ctypes.c_double, ctypes.c_int) for key in ("default", "min", "max")}
    name, items, desc = _text("sm_option_name"), _text("sm_option_items"), _text("sm_option_description")
    return [
        dict(
            name=name(i),
            ctype=(ctypes.c_double, ctypes.c_int)[kind(i)],
            quantity=qty(i),
            items=tuple(items(i).split()) if items(i) else None,
            description=desc(i),
            **{key: f(i) for key, f in numbers.items()},
        )
        for i in range(count)
    ]


#: The model options (sm_options, SM_OPTION_TABLE) in their order: name, ctypes type, quantity, default, min and max
#: (SI), enumeration items (or None) and description. The FMU's parameters have the same names.
OPTIONS = _options_table()


class Options(ctypes.Structure):
    """sm_options (SI units), laid out from the core's option table."""

    _fields_ = [(row["name"], row["ctype"]) for row in OPTIONS]


#: The item names of the coded options, in the order of their codes: the sexes and the sides.
SEXES, SIDES = (next(row["items"] for row in OPTIONS if row["name"] == name) for name in ("sex", "side"))

assert ctypes.sizeof(Options) == _declare("sm_options_size", ctypes.c_size_t)(), "sm_options layout"


class Segment(ctypes.Structure):
    """sm_segment."""

    _fields_ = [
        ("length", ctypes.c_double),
        ("mass", ctypes.c_double),
        ("com", ctypes.c_double),
        ("inertia", ctypes.c_double * 3),
    ]


sm_default_options = _declare("sm_default_options", None, ctypes.POINTER(Options))
sm_check_options = _declare("sm_check_options", ctypes.c_int, ctypes.POINTER(Options), ctypes.c_char_p, ctypes.c_size_t)
sm_model_create = _declare(
    "sm_model_create", ctypes.c_int, ctypes.POINTER(Options), ctypes.POINTER(_p), ctypes.c_char_p, ctypes.c_size_t
)
sm_model_free = _declare("sm_model_free", None, _p)
sm_model_segment = _declare("sm_model_segment", ctypes.POINTER(Segment), _p, ctypes.c_int)
sm_data_create = _declare("sm_data_create", ctypes.c_int, _p, ctypes.POINTER(_p))
sm_data_free = _declare("sm_data_free", None, _p)
sm_data_reset = _declare("sm_data_reset", None, _p)
sm_data_message = _declare("sm_data_message", ctypes.c_char_p, _p)
sm_step = _declare("sm_step", ctypes.c_int, _p, _p, _dp, _dp)
sm_run = _declare("sm_run", ctypes.c_int, _p, _p, ctypes.c_int, _dp, _dp, _ip)
sm_run_prepare = _declare("sm_run_prepare", ctypes.c_int, _p, _p, ctypes.c_int, _dp, _p)
sm_run_solve = _declare("sm_run_solve", ctypes.c_int, _p, _p, ctypes.c_int, _p, _dp, _ip)
#: Bytes per frame that sm_run_prepare hands to sm_run_solve.
PREPARED_SIZE = _declare("sm_prepared_size", ctypes.c_size_t)()
sm_frame_problem = _declare("sm_frame_problem", ctypes.c_int, _p, _p, _dp, ctypes.c_int, _dp, _dp, _dp, _dp, _dp)
sm_frame_solution = _declare(
    "sm_frame_solution", ctypes.c_int, _p, _p, _dp, ctypes.c_int, ctypes.c_int, ctypes.c_int, _dp
)
sm_angles_to_matrix = _declare("sm_angles_to_matrix", None, ctypes.c_int, _dp, _dp)
sm_matrix_to_angles = _declare("sm_matrix_to_angles", None, ctypes.c_int, _dp, _dp, _dp)
sm_version = _declare("sm_version", ctypes.c_char_p)
sm_run_geometry = _declare("sm_run_geometry", ctypes.c_int, _p, _p, ctypes.c_int, _dp, _dp, _ip, _p)
sm_muscle_body = _declare("sm_muscle_body", ctypes.c_int, _p, ctypes.c_int, ctypes.c_int)
sm_muscle_pcsa = _declare("sm_muscle_pcsa", ctypes.c_double, _p, ctypes.c_int)
sm_ligament_body = _declare("sm_ligament_body", ctypes.c_int, _p, ctypes.c_int, ctypes.c_int)


def _table(prefix: str, with_range: bool) -> list[dict]:
    count = _declare(f"sm_{prefix}_count", ctypes.c_int)()
    name, desc = _text(f"sm_{prefix}_name"), _text(f"sm_{prefix}_description")
    qty = _declare(f"sm_{prefix}_quantity", ctypes.c_int, ctypes.c_int)
    rows = []
    for i in range(count):
        quantity = QUANTITIES[qty(i)]
        row = {
            "name": name(i),
            "quantity": qty(i),
            "unit": quantity["unit"],
            "column": name(i) + quantity["suffix"],
            "factor": quantity["factor"],
            "description": desc(i),
        }
        if with_range:
            row["min"] = _declare("sm_input_min", ctypes.c_double, ctypes.c_int)(i)
            row["max"] = _declare("sm_input_max", ctypes.c_double, ctypes.c_int)(i)
        rows.append(row)
    return rows


#: Per-frame inputs and outputs of the core, in their native order (SM_INPUT_TABLE, SM_OUTPUT_TABLE).
INPUTS = _table("input", True)
OUTPUTS = _table("output", False)
NIN = len(INPUTS)
NQ = next(i for i, r in enumerate(INPUTS) if r["name"] == "hand_force_x")
NINPUT_DOUBLES = _declare("sm_input_doubles", ctypes.c_int)()
#: sm_input after q, the hand load, dq/dt and d2q/dt2: the measured girdle angles, their two derivatives and the
#: flag that they replace the rhythm (columns GIRDLE_INPUT ... GIRDLE_INPUT + 3 NGIRDLE, then GIRDLE_MEASURED)
GIRDLE_INPUT = NIN + 2 * NQ
NOUT = len(OUTPUTS)
OUTPUT_INDEX = {row["name"]: i for i, row in enumerate(OUTPUTS)}
#: Size of the load-sharing problem: unknowns (SM_NX) and equalities (SM_NEQ).
NX = _declare("sm_problem_unknowns", ctypes.c_int)()
#: The result column that reports each unknown, in the unknowns' order (muscles, ligaments, SC, AC, GH contact xyz,
#: scapulothoracic, stability coefficients, SC axial moment; sm_problem_unknown_output).
UNKNOWN_COLUMNS = tuple(
    OUTPUTS[_declare("sm_problem_unknown_output", ctypes.c_int, ctypes.c_int)(i)]["column"] for i in range(NX)
)
NEQ = _declare("sm_problem_equations", ctypes.c_int)()
#: Lippitt & Matsen (1993) dislocation ratios of the 8 glenoid directions (0 superior, 45 deg steps to anterior).
DISLOCATION_RATIOS = tuple(_declare("sm_dislocation_ratio", ctypes.c_double, ctypes.c_int)(i) for i in range(8))


def as_double_ptr(a: np.ndarray):
    """Pointer to a C-contiguous float64 array (no copy)."""
    assert a.dtype == np.float64 and a.flags.c_contiguous
    return a.ctypes.data_as(_dp)


def as_int_ptr(a: np.ndarray):
    assert a.dtype == np.intc and a.flags.c_contiguous
    return a.ctypes.data_as(_ip)


def _geometry_dtype() -> np.dtype:
    """The layout of sm_geometry, read from the core's field table: one field per geometry quantity."""
    count = _declare("sm_geometry_field_count", ctypes.c_int)()
    name = _declare("sm_geometry_field_name", ctypes.c_char_p, ctypes.c_int)
    offset = _declare("sm_geometry_field_offset", ctypes.c_size_t, ctypes.c_int)
    kind = _declare("sm_geometry_field_type", ctypes.c_int, ctypes.c_int)
    dim = _declare("sm_geometry_field_dim", ctypes.c_int, ctypes.c_int, ctypes.c_int)
    names, formats, offsets = [], [], []
    for i in range(count):
        shape = [dim(i, k) for k in range(3)]
        while len(shape) > 1 and shape[-1] == 1:
            shape.pop()
        names.append(name(i).decode())
        formats.append((np.float64 if kind(i) == 0 else np.intc, tuple(shape)))
        offsets.append(offset(i))
    size = _declare("sm_geometry_size", ctypes.c_size_t)()
    return np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": size})


#: One frame of geometry (sm_geometry): a structured dtype with the core's field names and shapes.
GEOMETRY_DTYPE = _geometry_dtype()
#: (field, description) of every geometry field, in order.
GEOMETRY_FIELDS = tuple(
    (name, _declare("sm_geometry_field_description", ctypes.c_char_p, ctypes.c_int)(i).decode())
    for i, name in enumerate(GEOMETRY_DTYPE.names)
)
#: Muscle elements (SPEC 4.2 order), ligaments and bodies (SM_BODY_* order) as the core names them.
MUSCLES = _names("sm_muscle_name")
NMUSCLE = len(MUSCLES)
LIGAMENTS = _names("sm_ligament_name")
BODIES = _names("sm_body_name")
#: Articulations of the moment arms (SM_ARTICULATION_*) and the girdle angles (SM_GIRDLE_*).
ARTICULATIONS = _names("sm_articulation_name")
GIRDLE_ANGLES = _names("sm_girdle_name")
NGIRDLE = len(GIRDLE_ANGLES)
GIRDLE_MEASURED = GIRDLE_INPUT + 3 * NGIRDLE


# ---- dense solver (shoulder.h "dense solver" block) -------------------------------------------------------
IPM_MAXN, IPM_MAXM = (_declare(f, ctypes.c_int)() for f in ("sm_ipm_max_unknowns", "sm_ipm_max_equations"))
IPM_STATUS_NAMES = dict(enumerate(_names("sm_ipm_status_name")))


class IpmSettings(ctypes.Structure):
    """sm_ipm_settings."""

    _fields_ = [
        ("max_iter", ctypes.c_int),
        ("tol_primal", ctypes.c_double),
        ("tol_dual", ctypes.c_double),
        ("tol_gap", ctypes.c_double),
        ("warm_start", ctypes.c_int),
    ]


class IpmInfo(ctypes.Structure):
    """sm_ipm_info."""

    _fields_ = [
        ("status", ctypes.c_int),
        ("iterations", ctypes.c_int),
        ("objective", ctypes.c_double),
        ("residual", ctypes.c_double),
        ("dual_residual", ctypes.c_double),
        ("gap", ctypes.c_double),
        ("message", ctypes.c_char * 160),
    ]


sm_ipm_default_settings = _declare("sm_ipm_default_settings", None, ctypes.POINTER(IpmSettings))
sm_ipm_work_size = _declare("sm_ipm_work_size", ctypes.c_size_t)
sm_ipm_solve = _declare(
    "sm_ipm_solve",
    ctypes.c_int,
    _p,
    ctypes.POINTER(IpmSettings),
    ctypes.c_int,
    ctypes.c_int,
    _dp,
    _dp,
    _dp,
    _dp,
    _dp,
    _dp,
    ctypes.POINTER(IpmInfo),
)
