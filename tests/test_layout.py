"""The folders are layers and imports point one way: numerics <- theory <- run (+ io) <- sweep,
studies <- cli.  Read from the source (every import, also those inside functions)."""

import ast
import pathlib

import fvk

ROOT = pathlib.Path(fvk.__file__).parent
#: what each layer may import from fvk (besides itself and the top-level fvk package)
ALLOWED = {
    "numerics": set(),
    "theory": {"numerics"},
    "io": set(),
    "run": {"numerics", "theory", "io"},
    "sweep": {"numerics", "theory", "io", "run"},
    "studies": {"numerics", "theory", "io", "run", "sweep"},
    "cli": {"numerics", "theory", "io", "run", "sweep", "studies"},
}


def _layer(path: pathlib.Path) -> str:
    rel = path.relative_to(ROOT)
    return rel.parts[0].removesuffix(".py") if len(rel.parts) > 1 or rel.stem != "__init__" else ""


def _fvk_imports(path):
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0 and node.module.startswith("fvk."):
            yield node.module.split(".")[1], node.lineno
        elif isinstance(node, ast.ImportFrom) and node.level > 0:
            yield "relative", node.lineno
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("fvk."):
                    yield a.name.split(".")[1], node.lineno


def test_imports_point_one_way():
    bad = []
    for path in sorted(ROOT.rglob("*.py")):
        layer = _layer(path)
        if not layer or path.name == "__main__.py":     # entry points (python -m ...) sit on top of everything
            continue
        assert layer in ALLOWED, f"{path}: a folder that is not a declared layer"
        for target, line in _fvk_imports(path):
            if target != layer and target not in ALLOWED[layer]:
                bad.append(f"{path.relative_to(ROOT)}:{line} ({layer}) imports fvk.{target}")
    assert not bad, "\n".join(bad)


def test_negative_control_would_be_caught(tmp_path):
    """The check sees an import from inside a function (the kind a shortcut would add)."""
    f = tmp_path / "x.py"
    f.write_text("def f():\n    from fvk.sweep.plots import save_figure\n")
    assert list(_fvk_imports(f)) == [("sweep", 2)]
