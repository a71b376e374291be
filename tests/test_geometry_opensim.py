"""Against OpenSim itself (optional: skipped unless the `opensim` package is installed): the authoring's own
kinematics of the source models. (The muscle paths are compared with OpenSim's in tests/test_paths.py, on the
reference OpenSim wrote, without needing OpenSim.)"""

import numpy as np
import pytest
from support import DATA

from shoulder_fmu.authoring import geometry as authoring
from shoulder_fmu.authoring.osim import Model
from shoulder_fmu.authoring.source_paths import quiet_opensim

pytest.importorskip("opensim")
osim = quiet_opensim()


def opensim_model(path):
    model = osim.Model(str(path))
    state = model.initSystem()
    return model, state


def rotation(t):
    return np.array([[t.R().get(i, j) for j in range(3)] for i in range(3)])


@pytest.mark.parametrize("source", [authoring.SETH, authoring.SUBJECT])
def test_authoring_kinematics_match_opensim(source):
    ours = Model(DATA / source)
    model, state = opensim_model(DATA / source)
    rng = np.random.default_rng(1)
    q = {}
    for c in model.getCoordinateSet():
        if c.getLocked(state):
            q[c.getName()] = c.getValue(state)
            continue
        value = c.getDefaultValue() + (rng.uniform(-0.5, 0.5) if c.getMotionType() == 1 else rng.uniform(-0.01, 0.01))
        c.setValue(state, value, False)
        q[c.getName()] = value
    model.realizePosition(state)
    poses = ours.body_poses(q)
    for body in model.getBodySet():
        t = body.getTransformInGround(state)
        assert np.allclose(poses[body.getName()].R, rotation(t), atol=1e-10), body.getName()
        assert np.allclose(poses[body.getName()].p, [t.p().get(i) for i in range(3)], atol=1e-10), body.getName()
