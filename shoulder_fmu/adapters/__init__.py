"""Readers and writers that turn digital-human-modelling exports into task tables.

``shoulder_fmu.adapters.threedsspp`` is the repository folder ``adapters/3dsspp`` and ``shoulder_fmu.adapters.jack``
is ``adapters/jack``: the two subfolders here are symbolic links to them (a wheel holds copies).
"""
