"""fabric_dolfinx — the non-orthogonal woven-fabric law of Yu et al. (2002) for dolfinx.

Modules: params (validated data, presets), law (pure UFL), quadrature (quadrature state),
material (FabricMaterial, OrthotropicMaterial), material_point (single-point driver),
solvers (SNES load stepping), meshing (gmsh specimens), post (output), scenes (CLI scenes).
"""
from .params import (FabricParams, JammingLaw, UserShearYarn, OrthotropicParams,  # noqa: F401
                     table1_shear, table1_bias, table2_drape)

__version__ = "0.1.0"


def __getattr__(name):
    # Heavy dolfinx-dependent modules load on first use.
    if name in ("FabricMaterial", "OrthotropicMaterial"):
        from . import material
        return getattr(material, name)
    raise AttributeError(name)
