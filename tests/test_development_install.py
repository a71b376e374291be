"""The tests run against the development install (make install, an editable install of this checkout): the
package, the adapters, the FMU build and the bone meshes are this checkout's files, and the native core is built
in its build tree, so an edit is tested by the next pytest without reinstalling."""

import pathlib

from support import REPO

import shoulder_fmu
from shoulder_fmu import _native, fmu
from shoulder_fmu.adapters import jack, threedsspp
from shoulder_fmu.render import bones


def test_the_package_is_this_checkout():
    assert pathlib.Path(shoulder_fmu.__file__).resolve() == REPO / "shoulder_fmu" / "__init__.py"


def test_the_adapters_are_the_repository_folders():
    assert pathlib.Path(threedsspp.__file__).resolve() == REPO / "adapters" / "3dsspp" / "__init__.py"
    assert pathlib.Path(jack.__file__).resolve() == REPO / "adapters" / "jack" / "__init__.py"


def test_the_fmu_build_and_the_bones_are_the_repository_folders():
    assert fmu.FMU_BUILD_DIR.resolve() == REPO / "fmu_build"
    assert bones.default_bones_dir().resolve() == REPO / "data" / "bones"


def test_the_native_core_is_built_in_this_checkout():
    assert pathlib.Path(_native._LIB_SPEC.origin).resolve().is_relative_to(REPO / "build")
