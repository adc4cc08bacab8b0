"""Write the specimen meshes as gmsh ``.msh`` files (for gmsh's viewer, ParaView or another code).

    python3 meshes/write_msh.py --out results/meshes                  # every specimen, defaults
    python3 meshes/write_msh.py bias_specimen --set h_m=0.0064 --set quarter=true

The geometry and mesh of each specimen live in the package (``fabric_dolfinx.meshes``, one module
per specimen, with its parameters, their units and defaults in its docstring); this script only
runs a module's ``build`` in gmsh and saves the model, physical groups included.
"""
import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from fabric_dolfinx import compat, meshes  # noqa: E402


def _value(text):
    low = text.lower()
    if low in ("true", "false"):
        return low == "true"
    for conv in (int, float):
        try:
            return conv(text)
        except ValueError:
            pass
    return text


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("names", nargs="*", default=meshes.available(),
                   help=f"specimens (default all: {', '.join(meshes.available())})")
    p.add_argument("--out", type=Path, default=Path("results") / "meshes", help="output folder")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="a parameter of the specimen module (SI units), e.g. n=20")
    a = p.parse_args(argv)
    params = dict(kv.split("=", 1) for kv in a.set)
    params = {k: _value(v) for k, v in params.items()}
    import gmsh
    a.out.mkdir(parents=True, exist_ok=True)
    for name in a.names:
        mod = meshes.load_module(name)
        values = mod.validate(**params)          # a clear error before gmsh starts
        compat.gmsh_initialize()
        gmsh.option.setNumber("General.Terminal", 0)
        try:
            gmsh.model.add(name)
            info = mod.build(gmsh.model, **values)
            path = a.out / f"{name}.msh"
            gmsh.write(str(path))
        finally:
            gmsh.finalize()
        print(f"{path}: {info.get('num_cells', '?')} cells, parameters {values}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
