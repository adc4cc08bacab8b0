"""Specimen meshes from the gmsh definitions in the top-level ``meshes/`` folder.

Each ``meshes/<name>.py`` defines ``DEFAULTS``, ``TAGS`` (name -> integer physical tag),
``GDIM``, ``validate(**params)`` and ``build(model, **params) -> info``, and optionally
``GHOST_MODE`` ("shared_facet" when interior-facet integrals are used on the mesh). :func:`specimen_mesh`
validates the parameters on every rank, builds the gmsh model on rank 0 only and distributes it
with dolfinx (collective).
"""
from __future__ import annotations

import dataclasses
import importlib.util
from pathlib import Path

from mpi4py import MPI

from . import compat

MESHES_DIR = Path(__file__).resolve().parent.parent / "meshes"


@dataclasses.dataclass
class SpecimenMesh:
    """A distributed dolfinx mesh with its gmsh physical groups.

    mesh: dolfinx Mesh; cell_tags, facet_tags: MeshTags; tags: name -> integer physical tag;
    info: what the mesh module reports (parameters used, cell count, corners/box, ...).
    """
    mesh: object
    cell_tags: object
    facet_tags: object
    tags: dict
    info: dict


def available() -> list:
    """Names of the specimen modules in ``meshes/``."""
    return sorted(p.stem for p in MESHES_DIR.glob("*.py") if not p.stem.startswith("_"))


def load_module(name: str):
    """Import ``meshes/<name>.py`` by file path."""
    if name not in available():
        raise ValueError(f"specimen must be one of {available()}, got {name!r}")
    path = MESHES_DIR / f"{name}.py"
    spec = importlib.util.spec_from_file_location(f"fabric_dolfinx_meshes_{name}", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def specimen_mesh(name: str, comm=MPI.COMM_WORLD, rank: int = 0, gdim: int = None,
                  ghost_mode: str = None, **params) -> SpecimenMesh:
    """Build specimen ``name`` (a module of ``meshes/``) with ``params`` (SI); collective on ``comm``.

    gdim: geometric dimension of the mesh (default the module's ``GDIM``); 3 embeds a planar
    specimen in 3D as a surface mesh (z = 0), for the surface form of the law. ghost_mode:
    "none" or "shared_facet" (for interior-facet integrals such as yarn bending); default the
    module's ``GHOST_MODE`` or "none"."""
    mod = load_module(name)
    p = mod.validate(**params)              # every rank: bad input raises before gmsh starts
    gdim = mod.GDIM if gdim is None else gdim
    if gdim not in (mod.GDIM, 3):
        raise ValueError(f"gdim must be {mod.GDIM} or 3, got {gdim!r}")
    import gmsh
    info, error = None, None
    if comm.rank == rank:
        gmsh.initialize()
        gmsh.option.setNumber("General.Terminal", 0)
        try:
            gmsh.model.add(name)
            info = mod.build(gmsh.model, **p)
        except Exception as exc:            # report to all ranks instead of hanging them
            error = f"{type(exc).__name__}: {exc}"
    error = comm.bcast(error, root=rank)
    try:
        if error is not None:
            raise RuntimeError(f"gmsh build of {name!r} failed on rank {rank}: {error}")
        mesh, cell_tags, facet_tags = compat.model_to_mesh(gmsh.model, comm, rank, gdim=gdim,
                                                             ghost_mode=ghost_mode or getattr(mod, "GHOST_MODE", "none"))
    finally:
        if comm.rank == rank:
            gmsh.finalize()
    info = comm.bcast(info, root=rank)
    return SpecimenMesh(mesh, cell_tags, facet_tags, dict(mod.TAGS), info)


def square_sheet(comm=MPI.COMM_WORLD, **params) -> SpecimenMesh:
    """The shear-case square sheet (see ``meshes/square_sheet.py``)."""
    return specimen_mesh("square_sheet", comm, **params)


def bias_specimen(comm=MPI.COMM_WORLD, **params) -> SpecimenMesh:
    """The bias-extension specimen (see ``meshes/bias_specimen.py``)."""
    return specimen_mesh("bias_specimen", comm, **params)
