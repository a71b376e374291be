"""The muscle paths against their sources: on a grid of postures covering the working range, the source models'
own paths computed by OpenSim on the core's bones (tests/reference, written by
``python -m shoulder_fmu.authoring.source_paths``, which needs OpenSim; this test does not), against the core's
moment arms about the same axes: GH (elevation, plane, axial rotation), SC and AC (thorax axes), elbow."""

import pytest
from support import DATA, REPO

from shoulder_fmu.authoring import geometry as authoring
from shoulder_fmu.authoring import source_paths

REFERENCE = REPO / "tests" / "reference"


@pytest.fixture(scope="module")
def authored():
    return authoring.author(DATA)


@pytest.fixture(scope="module")
def comparison(authored):
    return source_paths.compare(REFERENCE, authored["elements"])


def test_geometry_tables_are_what_the_authoring_writes_from_the_data(authored):
    """geometry_tables.c is generated: it must be what the authoring produces from data/ now (an edited table or a
    changed authoring without regenerating fails here)."""
    written = (REPO / "shoulder_fmu/core/src/geometry_tables.c").read_text()
    assert authoring.emit_c(authored) == written, "regenerate: make geometry"


def test_every_element_with_a_source_is_compared(comparison, authored):
    with_source = {e.name for e in authored["elements"] if e.source != "estimate"}
    assert set(comparison.element) == with_source
    crossing_elbow = {"biceps_1", "biceps_2", "brachialis", "brachioradialis", "triceps_1", "triceps_2", "triceps_3"}
    assert set(comparison.element[comparison.axis == "elbow"]) == crossing_elbow
    crossing_gh = set(comparison.element[comparison.axis == "elevation"])
    assert crossing_gh == {
        "biceps_1",
        "biceps_2",
        "triceps_1",
        "teres_major",
        "subscapularis_1",
        "subscapularis_2",
        "subscapularis_3",
        "teres_minor",
        "infraspinatus_1",
        "infraspinatus_2",
        "supraspinatus",
        "middle_deltoid",
        "anterior_deltoid",
        "posterior_deltoid",
        "coracobrachialis",
        "upper_latissimus_dorsi",
        "lower_latissimus_dorsi",
        "pectoralis_major_1",
        "pectoralis_major_2",
    }
    # the girdle muscles about SC, those on the scapula also about AC
    for name in (
        "trapezius_1",
        "trapezius_3",
        "rhomboid_major",
        "levator_scapulae",
        "lower_serratus_anterior",
        "pectoralis_minor",
    ):
        axes = set(comparison.axis[comparison.element == name])
        assert {"sc_x", "sc_y", "sc_z"} <= axes, name
        assert name == "trapezius_1" or {"ac_x", "ac_y", "ac_z"} <= axes, name


def test_moment_arms_match_the_sources_over_the_working_range(comparison):
    """Per element and axis: RMS difference at most 5 mm, and the same sign on at least 95 % of the postures where
    the source's moment arm exceeds 1 cm. Postures where the source's own path is not a path (its length below the
    chord through its own points, jumping within the difference step, or its length derivative and the pull of its
    points disagreeing by more than 5 mm: OpenSim's wrapping over two obstacles on one segment) are left out and
    counted; no element is left out."""
    failing = comparison[~comparison.met]
    assert failing.empty, failing.to_string()
    # enough of the grid is compared for every element and axis
    assert (comparison.postures >= 0.5 * (comparison.postures + comparison.left_out)).all()
