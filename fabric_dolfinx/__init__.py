"""fabric_dolfinx — the non-orthogonal woven-fabric law of Yu et al. (2002) for dolfinx.

The library, bottom up (a module imports only those above it in this list, compat aside):
checks (input checks), params (validated parameter sets, the paper's presets), law (pure UFL),
quadrature (quadrature state), energies (facet energies: bending options), material
(FabricMaterial, OrthotropicMaterial), material_point (single-point driver), tools (rigid
tools, contact), fishnet (pin-jointed drape), solvers (SNES load stepping, explicit dynamics;
no fabric), bcs (boundary conditions), post (projections, gathering, output), meshes (gmsh
specimens), options (case configs that validate themselves and make the command line);
cases (one package per simulation), study (speed/accuracy sweeps), cli. compat holds every
dolfinx 0.5/0.9 difference.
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
