"""The package's layout: imports run one way (cli → study, calibration → cases → library pieces → law →
params → checks; compat at the bottom), solvers and tools know no fabric, and compat is the only
module that asks which dolfinx it runs on."""
import ast
from pathlib import Path

PKG = Path(__file__).resolve().parents[1] / "fabric_dolfinx"

#: each module's layer (a module may import its own layer or lower ones only; compat is below all)
LAYERS = {"checks": 0, "interrupts": 0, "params": 1, "run_folder": 2, "law": 2, "quadrature": 2, "energies": 2, "fishnet": 2, "surface_fishnet": 2, "trisurface": 2, "trisurface_kernel": 2, "contact_kernel": 2, "tool_files": 2,
          "tools": 2, "bcs": 2, "options": 2, "meshes": 2, "curves": 2, "material": 3, "solvers": 3,
          "post": 3, "formed_part": 3, "material_point": 4, "forming": 4, "cases": 5, "study": 6, "calibration": 6, "cli": 7,
          "__main__": 8,
          "__init__": 8, "compat": -1}
FABRIC = {"params", "law", "material", "energies", "material_point", "cases"}


def _imports(path: Path):
    """The package's top-level modules imported by ``path`` (relative or absolute imports)."""
    rel = path.relative_to(PKG).parts
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:                          # relative: resolve against the package
                base = list(rel[:-1])[:len(rel) - node.level]
                parts = base + (node.module.split(".") if node.module else [])
                if parts:
                    out.add(parts[0])
                else:
                    out.update(a.name for a in node.names)
            elif node.module and node.module.startswith("fabric_dolfinx"):
                mod = node.module.split(".")
                out.add(mod[1] if len(mod) > 1 else node.names[0].name)
    return out


def _layer(path: Path) -> str:
    top = path.relative_to(PKG).parts[0]
    return top[:-3] if top.endswith(".py") else top


def test_imports_run_one_way():
    bad = []
    for path in PKG.rglob("*.py"):
        me = _layer(path)
        for mod in _imports(path) - {me}:
            if mod in LAYERS and LAYERS[mod] > LAYERS[me]:
                bad.append(f"{path.relative_to(PKG)} imports {mod}")
    assert not bad, bad


def test_solvers_and_tools_know_no_fabric():
    for path in list((PKG / "solvers").rglob("*.py")) + [PKG / "tools.py"]:
        assert not _imports(path) & FABRIC, path


def test_a_case_imports_no_other_case():
    for case in (PKG / "cases").iterdir():
        if not case.is_dir() or case.name.startswith("_"):
            continue
        for path in case.rglob("*.py"):
            src = path.read_text()
            others = [c.name for c in (PKG / "cases").iterdir()
                      if c.is_dir() and c.name not in (case.name, "__pycache__")]
            assert not any(f"cases.{o}" in src or f"from ..{o}" in src for o in others), path


def test_only_compat_branches_on_the_dolfinx_version():
    for path in PKG.rglob("*.py"):
        if path.name == "compat.py":
            continue
        src = path.read_text()
        assert "dolfinx.__version__" not in src and "NEW_API" not in src, path
