"""A task table is validated once on its way down (report -> picture -> geometry -> analysis): the first layer marks
it a ValidatedTask and the layers below take it as it is. A raw table given to any of them directly is still
checked, and a bad one gets the error naming the row and the field."""

import numpy as np
import pandas as pd
import pytest
from support import make_task

import shoulder_fmu as sf
from shoulder_fmu import analysis, geometry, render, report
from shoulder_fmu import task as task_module
from shoulder_fmu.errors import InputError
from shoulder_fmu.task import ValidatedTask, checked_task

SUBJECT = sf.Subject.percentile("50M")
SMALL = (320, 240)


def reach() -> pd.DataFrame:
    return make_task(
        4,
        dt=0.2,
        shoulder_elevation_deg=[20.0, 45.0, 70.0, 60.0],
        shoulder_plane_of_elevation_deg=60.0,
        elbow_flexion_deg=40.0,
        hand_force_z_N=-30.0,
    )


def bad_reach() -> pd.DataFrame:
    bad = reach()
    bad["elbow_flexion_deg"] = ["40", "40", "forty", "40"]
    return bad


BAD = r"row 2, field elbow_flexion_deg: 'forty' is not a finite number"
RESULT = sf.analyze(reach(), SUBJECT)

ENTRY_POINTS = {
    "analyze": lambda task: sf.analyze(task, SUBJECT, source="lift"),
    "analysis.prepare_task": lambda task: analysis.prepare_task(task, None, source="lift"),
    "geometry.compute": lambda task: geometry.compute(task, SUBJECT, source="lift"),
    "geometry.compute, some frames": lambda task: geometry.compute(task, SUBJECT, source="lift", frames=[1]),
    "render.frame_states": lambda task: render.frame_states(task, SUBJECT, source="lift"),
    "report.TaskTable.of_table": lambda task: report.TaskTable.of_table(task, "lift"),
}


@pytest.mark.parametrize("entry", ENTRY_POINTS)
def test_a_raw_bad_table_given_to_any_entry_point_gets_the_clear_error(entry):
    with pytest.raises(InputError, match=BAD):
        ENTRY_POINTS[entry](bad_reach())


def test_a_raw_bad_table_given_to_the_report_gets_the_clear_error_and_no_file(tmp_path):
    with pytest.raises(InputError, match=rf"^task {BAD}$"):
        report.build_report(bad_reach(), RESULT, SUBJECT, sf.Options(), tmp_path / "job.pdf", picture_size=SMALL)
    assert list(tmp_path.iterdir()) == []


@pytest.fixture
def validations(monkeypatch):
    """The number of times a task table is validated (``task.validate_task`` calls)."""
    calls = []
    real = task_module.validate_task

    def counted(*args, **kwargs):
        calls.append(args[0])
        return real(*args, **kwargs)

    monkeypatch.setattr(task_module, "validate_task", counted)
    return calls


def test_a_report_validates_its_task_once(tmp_path, validations):
    report.build_report(reach(), RESULT, SUBJECT, sf.Options(), tmp_path / "job.pdf", picture_size=SMALL)
    assert len(validations) == 1  # not again for the picture, its geometry and its native inputs
    assert (tmp_path / "job.pdf").stat().st_size > 10_000


def test_a_validated_task_is_taken_as_it_is_and_gives_the_same_numbers(validations):
    raw = reach()
    validated = checked_task(raw, "lift")
    assert isinstance(validated, ValidatedTask) and len(validations) == 1
    assert checked_task(validated) is validated and len(validations) == 1
    from_raw = geometry.compute(raw, SUBJECT).frames
    assert len(validations) == 2  # a raw table is checked every time
    from_validated = geometry.compute(validated, SUBJECT).frames
    assert len(validations) == 2
    np.testing.assert_array_equal(from_validated["muscle_length"], from_raw["muscle_length"])
    pd.testing.assert_frame_equal(sf.analyze(validated, SUBJECT), RESULT)
    assert len(validations) == 2


def test_a_table_derived_from_a_validated_task_is_checked_again(validations):
    validated = checked_task(reach())
    derived = validated.assign(elbow_flexion_deg=["40", "40", "forty", "40"])
    assert type(derived) is pd.DataFrame and type(validated.iloc[:2]) is pd.DataFrame
    with pytest.raises(InputError, match=BAD):
        geometry.compute(derived, SUBJECT, source="lift")
