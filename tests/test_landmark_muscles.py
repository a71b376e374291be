"""The four muscles no source model has, placed from landmarks (docs/geometry.md): the sign of their moment arms
about the joints they cross, reasoned from their attachments and actions in anatomy texts:

- subclavius: first rib at its costal cartilage -> the subclavian groove under the middle third of the clavicle;
  it anchors and depresses the clavicle (Moore, Dalley & Agur 2014, Clinically Oriented Anatomy, 7th ed., upper
  limb; Standring 2016, Gray's Anatomy, 41st ed., pectoral girdle). About SC it lowers the lateral end.
- sternocleidomastoid: clavicular head from the superior surface of the medial third of the clavicle to the
  mastoid process; with the head fixed it raises the clavicle and sternum (accessory muscle of inspiration; Moore
  et al., neck). About SC it raises the lateral end.
- sternohyoid: posterior surface of the medial end of the clavicle (and manubrium) up to the body of the hyoid
  (Moore et al., neck; it depresses the hyoid): an upward pull just lateral of the SC joint raises the lateral
  end, with a short lever.
- omohyoid: inferior belly from the superior border of the scapula near the suprascapular notch up and medially to
  the hyoid (Moore et al., neck): it lifts the scapula, so about SC it raises the lateral end; about AC the pull
  acts on the superior border medial of the joint, in the sense of the levator scapulae, which rotates the
  glenoid downward (Moore et al., upper limb).

The axes are checked on source-model muscles whose actions the same texts give: the upper trapezius raises the
lateral clavicle, the pectoralis minor lowers it; the lower serratus anterior rotates the scapula upward, the
levator scapulae and the rhomboids downward.
"""

import numpy as np
import pytest
from support import make_task

import shoulder_fmu as sf
from shoulder_fmu import _native as nat
from shoulder_fmu.geometry import compute

SC, AC = nat.ARTICULATIONS.index("sc"), nat.ARTICULATIONS.index("ac")
THORAX, SCAPULA = nat.BODIES.index("thorax"), nat.BODIES.index("scapula")


@pytest.fixture(scope="module")
def geometry():
    """Arm hanging, abducted, forward flexed and overhead, axially rotated, for two subjects."""
    plane = [0, 0, 90, 30, 60, -30]
    elevation = [0, 90, 90, 150, 45, 30]
    axial = [0, 0, -30, 0, 40, -40]
    task = make_task(
        n=len(plane),
        dt=1.0,
        shoulder_plane_of_elevation_deg=plane,
        shoulder_elevation_deg=elevation,
        shoulder_axial_rotation_deg=axial,
    )
    return [
        compute(task, s, sf.Options(dynamics=False))
        for s in (sf.Subject.percentile("5F"), sf.Subject.percentile("95M"))
    ]


def _per_frame(g, muscle: str, articulation: int, axis) -> np.ndarray:
    """The length's decrease per radian of rotation about ``axis`` (per frame, global): (r x u) . axis, m."""
    return np.einsum("ij,ij->i", g["moment_arm"][:, nat.MUSCLES.index(muscle), articulation], axis)


def elevation_axis(g) -> np.ndarray:
    """The rotation about SC that raises the clavicle's lateral end: SC->AC crossed with the thorax's up axis."""
    axis = np.cross(g["ac"] - g["sc"], g["body_R"][:, THORAX, :, 1])
    return axis / np.linalg.norm(axis, axis=1, keepdims=True)


def upward_rotation_axis(g) -> np.ndarray:
    """The rotation of the scapula that turns the glenoid up: minus the scapula's ISB x (the lateral rotation of the
    rhythm, docs/geometry.md)."""
    return -g["body_R"][:, SCAPULA, :, 0]


def test_the_axes_are_anatomical_on_source_muscles(geometry):
    for g in geometry:
        up, rotate = elevation_axis(g), upward_rotation_axis(g)
        assert (_per_frame(g, "trapezius_1", SC, up) > 0.005).all()
        assert (_per_frame(g, "pectoralis_minor", SC, up) < -0.005).all()
        assert (_per_frame(g, "lower_serratus_anterior", AC, rotate) > 0.005).all()
        for downward in ("levator_scapulae", "rhomboid_major"):
            assert (_per_frame(g, downward, AC, rotate) < -0.005).all(), downward


def test_subclavius_depresses_the_clavicle(geometry):
    for g in geometry:
        assert (_per_frame(g, "subclavius", SC, elevation_axis(g)) < -0.003).all()


def test_sternocleidomastoid_raises_the_clavicle(geometry):
    for g in geometry:
        assert (_per_frame(g, "sternocleidomastoid", SC, elevation_axis(g)) > 0.005).all()


def test_sternohyoid_raises_the_clavicle_with_a_short_lever(geometry):
    for g in geometry:
        arm = _per_frame(g, "sternohyoid", SC, elevation_axis(g))
        assert (arm > 0).all()
        # its clavicular attachment is at 10 % of the clavicle: a lever shorter than that of the
        # sternocleidomastoid (at 20 %)
        assert (arm < _per_frame(g, "sternocleidomastoid", SC, elevation_axis(g))).all()


def test_omohyoid_lifts_the_girdle_and_rotates_the_glenoid_down(geometry):
    for g in geometry:
        assert (_per_frame(g, "omohyoid", SC, elevation_axis(g)) > 0.005).all()
        assert (_per_frame(g, "omohyoid", AC, upward_rotation_axis(g)) < 0).all()
