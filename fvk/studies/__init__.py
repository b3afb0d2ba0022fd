"""Studies of the numerics: error against run time, stability, estimators, the paper's budget.

common      coupled noise, per-shell observables with jackknife replicas, timing
ladder      coupled dt ladders: the work–precision study, the linear scene against exact OU
statistics  statistical error against simulated time; single against double precision
stability   the stability map
cv          the control variate's variance reduction; burn-in from flat and stationary starts
dtpair      the time-step bias of a sweep's rates from a coupled ladder at its dt (fvk fit --dt-bias)
startbias   the start's bias of a sweep's S(0) estimators, by coupled starts (the budget's burn-in)
budget      the paper's error budget and the cheapest configuration meeting it
report      figures and summary.md from the study files

Each study is a function ``study(spec, progress) -> xarray.Dataset`` of one section of the
studies config (schema: studies.schema.yaml beside this file); ``fvk study KIND`` runs one.
"""

from __future__ import annotations

import os

__all__ = ["STUDIES", "SCHEMA", "load_config", "validate", "study_function"]

#: kind -> (module, function, config section)
STUDIES = {
    "error": ("ladder", "error_study", "error"),
    "linear": ("ladder", "linear_check", "error"),
    "statistics": ("statistics", "stat_error_study", "error"),
    "precision": ("statistics", "precision_study", "error"),
    "stability": ("stability", "stability_dataset", "stability"),
    "cv": ("cv", "cv_study", "error"),
    "burnin": ("cv", "burnin_study", "error"),
    "dtpair": ("dtpair", "dt_pair_study", "dt_pair"),
    "startbias": ("startbias", "start_bias_study", "start_bias"),
}

#: the JSON schema of a studies config
SCHEMA = os.path.join(os.path.dirname(os.path.abspath(__file__)), "studies.schema.yaml")


def study_function(kind: str):
    import importlib

    module, name, section = STUDIES[kind]
    return getattr(importlib.import_module(f"fvk.studies.{module}"), name), section


def load_config(path: str) -> dict:
    """A studies config, checked against :data:`SCHEMA`; ValueError (one line) when it is not readable or
    does not conform."""
    from fvk.run.config import ConfigError

    from fvk.run.configfile import read_yaml

    try:
        spec = read_yaml(path, "--config")
    except ConfigError as e:
        raise ValueError(str(e)) from None
    return validate(spec, f"--config: {path}")


def validate(spec: dict, what: str) -> dict:
    """``spec`` checked against :data:`SCHEMA`; ValueError (one line, prefixed ``what``) when it does not conform."""
    import jsonschema
    import yaml

    with open(SCHEMA) as fh:
        schema = yaml.safe_load(fh)
    try:
        jsonschema.validate(spec, schema)
    except jsonschema.ValidationError as e:
        where = "/".join(str(p) for p in e.absolute_path) or "top level"
        raise ValueError(f"{what}: {where}: {e.message}") from None
    return spec
