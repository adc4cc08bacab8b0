"""fabric_dolfinx — the non-orthogonal woven-fabric law of Yu et al. (2002) for dolfinx.

Modules: params (validated data, presets), law (pure UFL), quadrature (quadrature state),
material (FabricMaterial, OrthotropicMaterial), material_point (single-point driver),
solvers (SNES load stepping), meshing (gmsh specimens), post (output), scenes (CLI scenes).
"""
import os

# Repeatable parallel runs: dolfinx partitions meshes with PT-Scotch (Debian's builds), which
# with several threads returns a different partition from run to run (measured: 625/625 or
# 628/622 cells on 2 ranks for one mesh), and a different partition changes the round-off of
# every parallel sum. One Scotch thread makes the partition, and so every parallel run,
# repeatable. It is read when a mesh is partitioned; set SCOTCH_PTHREAD_NUMBER to override.
os.environ.setdefault("SCOTCH_PTHREAD_NUMBER", "1")

from .params import (FabricParams, JammingLaw, UserShearYarn, OrthotropicParams,  # noqa: F401
                     table1_shear, table1_bias, table2_drape)

__version__ = "0.1.0"


def __getattr__(name):
    # Heavy dolfinx-dependent modules load on first use.
    if name in ("FabricMaterial", "OrthotropicMaterial"):
        from . import material
        return getattr(material, name)
    raise AttributeError(name)
