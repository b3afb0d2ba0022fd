"""The workflow's config schema is generated from the declarations (fvk.sweep.schema), not written twice."""

import os

import pytest
import yaml

from fvk import ConfigError, RunConfig
from fvk.run.configfile import read_yaml
from fvk.sweep import schema

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
COMMITTED = os.path.join(REPO, "workflow", "schemas", "config.schema.yaml")


def test_committed_schema_is_the_generated_one():
    """Regenerate with `python -m fvk.sweep.schema > workflow/schemas/config.schema.yaml`."""
    with open(COMMITTED) as fh:
        assert fh.read() == schema.render(), "workflow/schemas/config.schema.yaml is stale: regenerate it"


def test_every_run_option_and_sweep_key_is_in_the_schema():
    """Each RunConfig field (but g, seed, given per job) carries its declared type, choices and help; a
    sweep key is declared once in SWEEP_KEYS; the defaults config validates."""
    import jsonschema

    with open(COMMITTED) as fh:
        sch = yaml.safe_load(fh)
    props = sch["properties"]
    for name, f in RunConfig.declared().items():
        if name in ("g", "seed"):
            continue
        assert props[name] == RunConfig.json_schema(name), name
        assert props[name]["description"] == f.metadata["help"]
    for name in schema.SWEEP_KEYS:
        assert name in props
    for cfg in ("config.yaml", "paper.yaml", "paper_long.yaml", "tiny.yaml"):
        with open(os.path.join(REPO, "config", cfg)) as fh:
            jsonschema.validate(yaml.safe_load(fh), sch)


def _repeated_defaults(text):
    """The RunConfig fields a YAML config sets to their declared default, and the keys set without a comment."""
    cfg = yaml.safe_load(text)
    declared = RunConfig.declared()
    same = [k for k, v in cfg.items() if k in declared and k not in ("g", "seed") and v == declared[k].default]
    bare = [line.split(":")[0] for line in text.splitlines()
            if line and not line.startswith((" ", "#")) and ":" in line and "#" not in line]
    return same, bare


def test_default_config_sets_only_what_differs():
    """config/config.yaml holds only what the default sweep sets differently from RunConfig's defaults, each
    key with a comment saying why; the check itself flags a repeated default and a key without a comment."""
    with open(os.path.join(REPO, "config", "config.yaml")) as fh:
        same, bare = _repeated_defaults(fh.read())
    assert same == [] and bare == [], (same, bare)
    assert _repeated_defaults("K: 6   # why\ndt: 1.0e-3\n") == (["K"], ["dt"])


def test_a_sweep_files_runs_take_every_option_it_sets():
    """RunConfig.of_sweep (the workflow's jobs, the benchmarks' --config): every declared option a sweep file sets,
    the sweep's own keys (g list, seeds, results) left out, a run's options in place of the file's, and bad values
    refused as from_options refuses them."""
    p = read_yaml(os.path.join(REPO, "config", "paper.yaml"))
    run = RunConfig.of_sweep(p, g=0.1, t_burn=0.0)
    keys = RunConfig.sweep_keys(p)
    assert {"max_lag", "cutoff", "sample_every", "observables", "precision", "t_total"} <= set(keys)
    assert not {"g", "seed", "seeds", "results", "init_scale_by_g"} & set(keys)
    for k in keys:
        want = 0.0 if k == "t_burn" else p[k]
        assert getattr(run, k) == pytest.approx(want) if isinstance(want, float) else getattr(run, k) == want, k
    assert run.g == 0.1 and run.max_lag == p["max_lag"] and RunConfig().max_lag is None    # not the default T/10
    with pytest.raises(ConfigError, match="--dt"):
        RunConfig.of_sweep({**p, "dt": -1.0}, g=0.1)


BIG = 2 ** 53 + 1                                  # the first integer a float cannot hold


def test_integer_strings_are_read_exactly_above_2_53(tmp_path):
    """Seeds given as strings (Snakemake's --config, a quoted YAML value, fvk simulate --config) stay exact: through
    float, 2**53 + 1 would become 2**53 and run another seed than asked."""
    from fvk.run.config import integer_string
    from fvk.run.configfile import load_yaml_options, numeric_strings

    sch = read_yaml(COMMITTED, "schema")
    assert numeric_strings({"seeds": [str(BIG), "4"], "dt": "5e-4"}, sch) == {"seeds": [BIG, 4], "dt": 5e-4}
    assert numeric_strings({"seeds": str(BIG)}, sch)["seeds"] == BIG
    f = tmp_path / "run.yaml"
    f.write_text(f'K: 4\ng: 0.1\ndt: 1.0e-3\nt_total: 1\nt_burn: 0.1\nseed: "{BIG}"\n')
    assert RunConfig.from_options(load_yaml_options(str(f))).seed == BIG
    assert integer_string("1e3") == 1000 and integer_string("3.0") == 3
    assert integer_string("3.5") is None and integer_string("abc") is None and integer_string("inf") is None


def test_the_catalog_test_config_is_the_tiny_sweep():
    """.test/config/config.yaml (the Snakemake catalog's test setup) is config/tiny.yaml but for where results go;
    config/README.md is what the declarations render."""
    def read(*p):
        with open(os.path.join(REPO, *p)) as fh:
            return yaml.safe_load(fh)

    test, tiny = read(".test", "config", "config.yaml"), read("config", "tiny.yaml")
    assert test.pop("results") == "results" and tiny.pop("results") == "results/tiny"
    assert test == tiny
    with open(os.path.join(REPO, "config", "README.md")) as fh:
        assert fh.read() == schema.render_readme(os.path.join(REPO, "config")), \
            "config/README.md is stale: python -m fvk.sweep.schema --readme > config/README.md"
