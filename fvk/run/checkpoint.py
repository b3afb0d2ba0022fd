"""Checkpoints (HDF5): per-realisation state, RNG state and correlator state.

Layout::

    /            attrs: format, config_hash, config (JSON), step, realisations, checksum
    /shared/...  estimator counters common to all realisations
    /r{i}/xi     state of realisation i, compact layout
    /r{i}/zeta   its shadow OU state (runs with a control variate)
    /fftw/wisdom{j}  FFTW wisdom the plans were made from (fft_planning: measure)
    /meta/wall_time_s  the stepping wall time up to this step, every earlier resume included (absent in
                       checkpoints written before 2026-12-24: the time before them is then not known)
    /r{i}/est/.. its estimator sums and buffers;  attrs rng: JSON of its PCG64 state

Written atomically (temporary file, fsync, rename, fsync of the directory): a kill at
any instant leaves the old or the new checkpoint, never a torn one.  The checksum
(SHA-256 over every dataset and the key attributes) catches files damaged afterwards.
Checkpoints are per realisation, so a run can resume on a different number of ranks.
"""

from __future__ import annotations

import hashlib
import json

import numpy as np

from fvk.io import atomic_write

#: default wall seconds between periodic checkpoints (`fvk simulate --checkpoint-every`, the workflow)
CHECKPOINT_EVERY = 300.0

__all__ = ["save", "load", "CheckpointError", "FORMAT"]

#: 2 (2026-12-20): the estimators' sums and history hold whole compact layouts (1: the independent modes)
FORMAT = 2


class CheckpointError(RuntimeError):
    """A checkpoint that cannot be used (corrupt, or from another configuration)."""


def _digest(items, attrs) -> str:
    h = hashlib.sha256()
    for k in sorted(attrs):
        h.update(f"{k}={attrs[k]}".encode())
    for name in sorted(items):
        a = np.ascontiguousarray(items[name])
        h.update(name.encode())
        h.update(str(a.dtype).encode() + str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _flatten(payload) -> tuple[dict, dict]:
    """payload -> ({dataset path: array}, {group path: rng JSON})."""
    items, rng = {}, {}
    for k, v in payload["shared"].items():
        items[f"shared/{k}"] = np.asarray(v)
    for j, w in enumerate(payload.get("fftw_wisdom") or ()):   # plans of fft_planning: measure
        items[f"fftw/wisdom{j}"] = np.frombuffer(bytes(w), np.uint8)
    if payload.get("wall_time_s") is not None:
        items["meta/wall_time_s"] = np.float64(payload["wall_time_s"])
    for i, rec in payload["realisations"].items():
        for k, v in rec.items():            # xi, and zeta with a control variate
            if k not in ("rng", "est"):
                items[f"r{i}/{k}"] = np.asarray(v)
        for k, v in rec["est"].items():
            items[f"r{i}/est/{k}"] = np.asarray(v)
        rng[f"r{i}"] = json.dumps(rec["rng"], sort_keys=True)
    return items, rng


def save(path: str, payload: dict, cfg) -> None:
    """Write ``payload`` = {"step", "shared": {...}, "realisations": {i: {"xi", "rng", "est"}}, and optionally
    "fftw_wisdom", "wall_time_s"}."""
    import h5py

    items, rng = _flatten(payload)
    attrs = {"format": FORMAT, "config_hash": cfg.hash(), "step": int(payload["step"]),
             "realisations": len(payload["realisations"])}
    attrs["checksum"] = _digest({**items, **{k + "/rng": np.frombuffer(v.encode(), np.uint8)
                                             for k, v in rng.items()}}, attrs)
    def write(tmp):
        with h5py.File(tmp, "w") as f:
            for k, v in attrs.items():
                f.attrs[k] = v
            f.attrs["config"] = json.dumps(cfg.as_dict(), sort_keys=True)
            for name, a in items.items():
                f.create_dataset(name, data=a)
            for g, s in rng.items():
                f[g].attrs["rng"] = s

    atomic_write(path, write)


def _differences(stored: dict, current: dict) -> str:
    """The options in which two recorded configurations differ; an option a record leaves out (RunConfig.as_dict
    omits some at their default) is named with that default, not as None."""
    from fvk.run.config import RunConfig

    default = {k: f.default for k, f in RunConfig.declared().items()}
    value = lambda d, k: d.get(k, default.get(k))           # noqa: E731
    diffs = [f"{k}: checkpoint {value(stored, k)!r}, now {value(current, k)!r}"
             for k in sorted(set(stored) | set(current)) if value(stored, k) != value(current, k)]
    return "; ".join(diffs) or "the configuration hash differs"


def load(path: str, cfg) -> dict:
    """Read and verify a checkpoint written for ``cfg``; raises :class:`CheckpointError` for any
    file that is not a sound checkpoint of this configuration (never another exception)."""
    try:
        return _load(path, cfg)
    except CheckpointError:
        raise
    except Exception as e:  # noqa: BLE001 - hand-made or damaged files: wrong types, shapes, keys
        raise CheckpointError(f"checkpoint {path} is corrupt or unreadable ({type(e).__name__}: {e}); "
                              f"remove {path} or pass --restart to start over") from None


def _load(path: str, cfg) -> dict:
    import h5py

    hint = f"remove {path} or pass --restart to start over"
    try:
        with h5py.File(path, "r") as f:
            attrs = {k: f.attrs[k] for k in ("format", "config_hash", "step", "realisations", "checksum")}
            stored_cfg = json.loads(f.attrs["config"])
            if int(attrs["format"]) != FORMAT:
                raise CheckpointError(f"checkpoint {path} has format {attrs['format']}, expected {FORMAT}; {hint}")
            if attrs["config_hash"] != cfg.hash():
                raise CheckpointError(f"checkpoint {path} belongs to another configuration "
                                      f"({_differences(stored_cfg, cfg.as_dict())}); {hint}")
            items, rng = {}, {}

            def visit(name, obj):
                if isinstance(obj, h5py.Dataset):
                    items[name] = obj[()]
                elif "rng" in obj.attrs:
                    rng[name] = obj.attrs["rng"]

            f.visititems(visit)
    except CheckpointError:
        raise
    except (OSError, KeyError, ValueError) as e:
        raise CheckpointError(f"checkpoint {path} is corrupt or unreadable ({e}); {hint}") from None
    rng = {k: (v.decode() if isinstance(v, bytes) else str(v)) for k, v in rng.items()}
    check = {k: attrs[k] for k in ("format", "config_hash", "step", "realisations")}
    check = {"format": int(check["format"]), "config_hash": str(check["config_hash"]),
             "step": int(check["step"]), "realisations": int(check["realisations"])}
    got = _digest({**items, **{k + "/rng": np.frombuffer(v.encode(), np.uint8) for k, v in rng.items()}}, check)
    if got != attrs["checksum"]:
        raise CheckpointError(f"checkpoint {path} is corrupt (checksum mismatch); {hint}")
    payload = {"step": check["step"], "shared": {}, "realisations": {}}
    for name, a in items.items():
        parts = name.split("/")
        if parts[0] == "shared":
            payload["shared"][parts[1]] = a
        elif parts[0] == "fftw":
            continue
        elif parts[0] == "meta":
            payload[parts[1]] = float(a)
        else:
            i = int(parts[0][1:])
            rec = payload["realisations"].setdefault(i, {"est": {}})
            if parts[1] == "est":
                rec["est"][parts[2]] = a
            else:
                rec[parts[1]] = a
    wis = sorted((k for k in items if k.startswith("fftw/wisdom")), key=lambda k: int(k[len("fftw/wisdom"):]))
    if wis:
        payload["fftw_wisdom"] = tuple(np.asarray(items[k], np.uint8).tobytes() for k in wis)
    for g, s in rng.items():
        payload["realisations"][int(g[1:])]["rng"] = json.loads(s)
    if len(payload["realisations"]) != cfg.realisations:
        raise CheckpointError(f"checkpoint {path} holds {len(payload['realisations'])} realisations, "
                              f"the run has {cfg.realisations}; {hint}")
    return payload
