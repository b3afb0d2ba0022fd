"""The folders are layers and imports point one way: numerics <- theory <- run (+ io, estimators) <- sweep,
studies <- paper <- investigations <- cli (nothing but the command line imports an investigation).  Read from the source (every import, also those inside functions)."""

import ast
import pathlib

import fvk

ROOT = pathlib.Path(fvk.__file__).parent
#: what each layer may import from fvk (besides itself and the top-level fvk package)
ALLOWED = {
    "numerics": set(),
    "theory": {"numerics"},
    "io": set(),
    "estimators": {"numerics", "io"},
    "run": {"numerics", "theory", "io", "estimators"},
    "sweep": {"numerics", "theory", "io", "estimators", "run"},
    "studies": {"numerics", "theory", "io", "estimators", "run", "sweep"},
    "paper": {"numerics", "theory", "io", "estimators", "run", "sweep", "studies"},
    "investigations": {"numerics", "theory", "io", "estimators", "run", "sweep", "studies", "paper"},
    "cli": {"numerics", "theory", "io", "estimators", "run", "sweep", "studies", "paper", "investigations"},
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


def test_a_new_run_variable_is_one_registry_entry(tmp_path, monkeypatch):
    """Adding an estimator field is one entry of fvk.estimators.RUN_VARIABLES: a dummy entry, written by run_dataset
    from the run's pieces, reaches the run file (shell and per mode), the slim file (kept per mode) and the
    merged file (g, seed, n, t) with no other change; without the entry it reaches none of them."""
    import numpy as np

    from fvk import RunConfig, estimators, io
    from fvk.numerics.lattice import Lattice
    from fvk.estimators import slim_run
    from fvk.sweep.merge import merge_runs

    lat = Lattice(3)
    t = np.linspace(0, 0.1, 5)
    rng = np.random.default_rng(0)
    comp = lambda *lead: rng.random(lead + lat.shape) + 0.5          # noqa: E731
    paths = {}
    base = estimators.RUN_VARIABLES
    for with_entry in (True, False):
        reg = base + ((estimators.RunVariable("S_dummy", "a test field"),) if with_entry else ())
        monkeypatch.setattr(estimators, "RUN_VARIABLES", reg)
        for seed in (0, 1):
            cfg = RunConfig(K=3, g=0.1, dt=1e-3, t_total=0.2, t_burn=0.05, realisations=1, seed=seed)
            extra = {v.name: comp(len(t)) if v.lags else comp() for v in estimators.RUN_VARIABLES}
            extra["S_dummy"] = comp(len(t))
            extra["shadow_rate"] = comp()
            ds, enc = estimators.run_dataset(lat, t, comp(len(t)), np.full(len(t), 10), cfg,
                                     {"steps": 200, "wall_time_s": 1.0, "ranks": 1}, extra)
            p = tmp_path / f"{with_entry}_s{seed}.nc"
            io.write_dataset(ds, str(p), enc)
            slim, senc = slim_run(ds)
            assert ("S_dummy_mode" in slim) == with_entry
            paths.setdefault(with_entry, []).append(str(p))
        merged, _ = merge_runs(paths[with_entry])
        assert ("S_dummy" in merged) == with_entry
        if with_entry:
            assert merged["S_dummy"].dims == ("g", "seed", "n", "t")
            with io.open_input(paths[True][0], "RUN.nc", "run") as run0:
                assert np.array_equal(merged["S_dummy"].sel(g=0.1, seed=0).values, run0["S_dummy"].values)
