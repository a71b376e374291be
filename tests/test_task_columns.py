"""Task tables name every column exactly once: a misspelt or repeated column is an error naming it and the column
it probably means (a typo must not drop a load), unless extra columns are allowed on purpose; the measured girdle
columns are valid; angles that look like radians warn."""

import pathlib
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from support import make_task

import shoulder_fmu as sf
from shoulder_fmu.errors import InputWarning
from shoulder_fmu.formats import read_task_any
from shoulder_fmu.task import GIRDLE_COLUMNS, read_task, validate_task

CLI = [str(pathlib.Path(sys.executable).with_name("shoulder-fmu"))]


def run(*args):
    return subprocess.run(CLI + [str(a) for a in args], capture_output=True, text=True)


def loaded_task() -> pd.DataFrame:
    return make_task(
        3,
        dt=0.1,
        shoulder_plane_of_elevation_deg=30,
        shoulder_elevation_deg=[40, 50, 60],
        elbow_flexion_deg=45,
        hand_force_z_N=-40,
    )


@pytest.mark.parametrize(
    "typo, meant",
    [
        ("hand_force_Z_N", "hand_force_z_N"),  # the reported reproducers
        ("elbow_flexon_deg", "elbow_flexion_deg"),
        ("hand_force_z_lbf", "hand_force_z_N"),
        ("shoulder_elevation_rad", "shoulder_elevation_deg"),
        ("scapula_tilt", "scapula_tilt_deg"),
    ],
)
def test_a_misspelt_column_is_an_error_naming_it_and_the_column_meant(tmp_path, typo, meant):
    task = loaded_task()
    task = task.rename(columns={meant: typo}) if meant in task else task.assign(**{typo: 1.0})
    path = tmp_path / "task.csv"
    task.to_csv(path, index=False)
    out = run("analyze", path, "-o", tmp_path / "r.csv")
    assert out.returncode == 2
    (line,) = out.stderr.strip().splitlines()
    assert f"{path}, line 1, field {typo}: unknown column: did you mean {meant!r}?" in line
    assert "--ignore-extra-columns" in line
    assert not (tmp_path / "r.csv").exists()


def test_an_unrelated_column_lists_the_task_columns():
    with pytest.raises(
        sf.InputError, match=r"field operator: unknown column: expected one of time_s, trunk_flexion_deg, "
    ):
        validate_task(loaded_task().assign(operator=1.0))


def test_extra_columns_allowed_on_purpose_are_left_out_with_a_warning(tmp_path):
    path = tmp_path / "task.csv"
    loaded_task().assign(operator=7.0, hand_force_Z_N=-99.0).to_csv(path, index=False)
    out = run("analyze", path, "-o", tmp_path / "extra.csv", "--static", "--ignore-extra-columns")
    assert out.returncode == 0, out.stderr
    warning = f"shoulder-fmu: warning: {path}: column(s) operator, hand_force_Z_N are not task columns: left out"
    assert warning in out.stderr
    loaded_task().to_csv(tmp_path / "plain.csv", index=False)
    assert run("analyze", tmp_path / "plain.csv", "-o", tmp_path / "plain_r.csv", "--static").returncode == 0
    pd.testing.assert_frame_equal(pd.read_csv(tmp_path / "extra.csv"), pd.read_csv(tmp_path / "plain_r.csv"))


def test_a_column_given_twice_is_an_error_in_csv_parquet_and_data_frames(tmp_path):
    task = loaded_task()
    csv_text = task.to_csv(index=False).splitlines()
    header = csv_text[0] + ",hand_force_z_N"
    rows = [line + ",-10" for line in csv_text[1:]]
    (tmp_path / "twice.csv").write_text("# a comment line first\n" + "\n".join([header] + rows) + "\n")
    with pytest.raises(sf.InputError) as caught:
        read_task(tmp_path / "twice.csv")
    column = task.columns.get_loc("hand_force_z_N") + 1
    assert str(caught.value) == (
        f"{tmp_path / 'twice.csv'}, line 2, field hand_force_z_N: the column is given twice "
        f"(columns {column} and {len(task.columns) + 1}): expected each column once"
    )
    doubled = pd.concat([task, task[["hand_force_z_N"]]], axis=1)
    with pytest.raises(sf.InputError, match="field hand_force_z_N: the column is given twice"):
        validate_task(doubled)
    import pyarrow as pa
    import pyarrow.parquet as pq

    pq.write_table(
        pa.Table.from_arrays(
            [pa.array(doubled.iloc[:, k]) for k in range(doubled.shape[1])], names=list(doubled.columns)
        ),
        tmp_path / "twice.parquet",
    )
    with pytest.raises(sf.InputError, match="twice.parquet, field hand_force_z_N: the column is given twice"):
        read_task(tmp_path / "twice.parquet")


def test_the_measured_girdle_columns_are_valid_and_passed_through():
    girdle = dict(zip(GIRDLE_COLUMNS, (-20.0, 6.0, 35.0, 10.0, -8.0)))
    out = validate_task(loaded_task().assign(**girdle))
    assert list(out.columns[-5:]) == list(GIRDLE_COLUMNS)
    for column, value in girdle.items():
        np.testing.assert_array_equal(out[column], value)
    assert not set(GIRDLE_COLUMNS) & set(validate_task(loaded_task()).columns)  # none given: none added
    with pytest.raises(sf.InputError, match="all five or none: scapula_tilt_deg missing"):
        validate_task(loaded_task().assign(**dict(list(girdle.items())[:4])))
    with pytest.raises(sf.InputError, match="row 1, field scapula_tilt_deg: 'x' is not a finite number"):
        validate_task(loaded_task().assign(**girdle).assign(scapula_tilt_deg=["-8", "x", "-8"]))


def test_angles_that_look_like_radians_warn_and_degrees_do_not(tmp_path):
    radians = make_task(
        3, dt=0.1, shoulder_plane_of_elevation_deg=0.5, shoulder_elevation_deg=[0.7, 1.2, 1.57], elbow_flexion_deg=0.8
    )
    with pytest.warns(InputWarning, match=r"the largest 1.57 in shoulder_elevation_deg\): these look like radians"):
        validate_task(radians, source="rad.csv")
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error", InputWarning)
        validate_task(loaded_task())
        validate_task(make_task(1))  # all zeros: the arm hanging, nothing to tell
    path = tmp_path / "rad.csv"
    radians.to_csv(path, index=False)
    out = run("analyze", path, "-o", tmp_path / "r.csv", "--static")
    assert out.returncode == 0
    assert out.stderr.count("these look like radians") == 1, out.stderr  # once, though validated twice


def test_duplicate_columns_in_storage_and_process_simulate_tables(tmp_path):
    """Reproducers: pandas raised ValueError or silently kept the last of two equal columns."""
    mot = tmp_path / "twice.mot"
    mot.write_text(
        "twice\nnRows=1\nnColumns=3\ninDegrees=yes\nendheader\n"
        "time\tshoulder_elevation_deg\tshoulder_elevation_deg\n0\t10\t80\n"
    )
    with pytest.raises(
        sf.InputError, match="twice.mot, line 6, field shoulder_elevation_deg: the column is given twice"
    ):
        read_task_any(mot)
    ps = tmp_path / "twice_ps.csv"
    ps.write_text("time_s,right_elbow_rx_rad,right_elbow_rx_rad\n0,0.1,0.2\n")
    with pytest.raises(sf.InputError, match="line 1, field right_elbow_rx_rad: the column is given twice"):
        read_task_any(ps, format="process-simulate")


def test_a_misspelt_load_column_in_a_process_simulate_table(tmp_path):
    from shoulder_fmu.adapters.jack import load_mapping

    columns = sorted(load_mapping().sources("right"))
    path = tmp_path / "ps.csv"
    path.write_text(
        "time_s,"
        + ",".join(f"{c}_rad" for c in columns)
        + ",hand_force_Z_N\n"
        + "0,"
        + ",".join(["0.2"] * len(columns))
        + ",-40\n"
    )
    with pytest.raises(sf.InputError, match="field hand_force_Z_N: unknown column: did you mean 'hand_force_z_N'"):
        read_task_any(path)
    with pytest.warns(InputWarning, match="hand_force_Z_N are not joint-angle or task columns"):
        read = read_task_any(path, ignore_extra_columns=True)
    assert read.task.hand_force_z_N.eq(0).all()


def test_batch_refuses_extra_columns_unless_allowed(tmp_path):
    loaded_task().assign(operator=7.0).to_csv(tmp_path / "extra.csv", index=False)
    out = run("batch", tmp_path / "extra.csv", "-o", tmp_path / "out", "-j", "1", "--no-progress", "--static")
    assert out.returncode == 2 and "field operator: unknown column" in out.stderr
    out = run(
        "batch",
        tmp_path / "extra.csv",
        "-o",
        tmp_path / "out",
        "-j",
        "1",
        "--no-progress",
        "--static",
        "--ignore-extra-columns",
    )
    assert out.returncode == 0, out.stderr
    assert pd.read_csv(tmp_path / "out" / "index.csv").status.eq("ok").all()
