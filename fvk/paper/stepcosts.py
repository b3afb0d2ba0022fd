"""The step costs the budget prices runs with: timed interleaved in one process (fvk.studies.common.step_costs), or
read from a committed file of such timings, so that the budget's tables are the same on every machine and day.

The file (``results/studies/step_costs.json``) holds timing sessions; each session times, in one process and
interleaved, a configuration's step beside the paper's (so their ratio does not follow the machine's load) and, for
``--derive``, its plain step.  A step is named by what its cost depends on (:func:`step_keys`).
"""

from __future__ import annotations

import datetime
import json
import os
import platform

from fvk import RunConfig
from fvk.paper import PaperError

#: the lattice of the paper's experiment, where every budget step is timed
K = 20


def step_keys(c: dict) -> dict:
    """The names of the configuration's step, its plain step and the paper's (plain eem, double)."""
    planning = c["fft_planning"]
    return {"config": f"{c['integrator']} sce controls={c['controls']} {c['precision']} {planning}",
            "plain": f"{c['integrator']} none {c['precision']} {planning}",
            "paper": f"eem none double {planning}"}


def timed(c: dict, steps: int, derive: bool) -> dict:
    """CPU s per realisation-step of the configuration's step and the paper's (and its plain step with ``derive``),
    timed interleaved in this process: {"config", "paper", "plain"} and the session that records them."""
    from fvk.studies.common import step_costs

    one = dict(K=K, g=0.1, dt=1e-7, realisations=1, fft_planning=c["fft_planning"])
    cfgs = {"config": RunConfig(**one, integrator=c["integrator"], control_variate="sce", precision=c["precision"],
                                controls=c["controls"]),
            "paper": RunConfig(**one, integrator="eem", control_variate="none")}
    if derive:
        cfgs["plain"] = RunConfig(**one, integrator=c["integrator"], control_variate="none", precision=c["precision"])
    costs = step_costs(cfgs, steps, 5)
    keys = step_keys(c)
    session = {"when": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%MZ"),
               "machine": f"{platform.machine()}, {os.cpu_count()} cores, {platform.python_implementation()} "
                          f"{platform.python_version()}", "steps": steps, "repeats": 5,
               "us_per_step": {keys[k]: round(v * 1e6, 2) for k, v in costs.items()}}
    costs.setdefault("plain", costs["config"])
    return {**costs, "session": session, "source": "timed in this process"}


def read(path: str) -> list:
    """The sessions of a step-cost file ([] when it does not exist)."""
    if not os.path.exists(path):
        return []
    try:
        with open(path) as fh:
            data = json.load(fh)
        sessions = data["sessions"]
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise PaperError(f"--costs: {path} is not a step-cost file ({type(e).__name__}: {e})") from None
    if int(data.get("K", -1)) != K:
        raise PaperError(f"--costs: {path} holds step costs at K = {data.get('K')}, not {K}")
    return sessions


def lookup(path: str, c: dict, derive: bool) -> dict | None:
    """The costs of the configuration's steps from the newest session of ``path`` that timed them all (None if
    none did)."""
    keys = step_keys(c)
    need = ["config", "paper"] + (["plain"] if derive else [])
    for s in reversed(read(path)):
        us = s.get("us_per_step", {})
        if all(keys[k] in us for k in need):
            costs = {k: us[keys[k]] * 1e-6 for k in need}
            costs.setdefault("plain", costs["config"])
            return {**costs, "session": s, "source": f"{path}, timed {s['when']} ({s['machine']})"}
    return None


def save(path: str, session: dict) -> None:
    """Append a timing session to ``path`` (atomically; made if absent)."""
    from fvk.io import write_text

    sessions = read(path) + [session]
    write_text(path, json.dumps({"K": K, "about": "CPU microseconds per realisation-step, timed interleaved in one "
                                 "process per session (fvk paper budget --time --save-costs)", "sessions": sessions},
                                indent=1) + "\n")
