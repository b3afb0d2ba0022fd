"""Reading configuration files: YAML safely (size, depth, repeated keys, binary files refused, one-line errors
naming the file), run options from a YAML mapping, and the numbers a sweep config writes as strings.

Every error is a :class:`fvk.run.config.ConfigError` naming the option that gave the path."""

from __future__ import annotations

import math
import os

from fvk.run.config import ConfigError, integer_string

#: the largest config file read (a config is a few hundred bytes; this stops a runaway file early)
CONFIG_MAX_BYTES = 1 << 20
#: the first bytes of HDF5 (NetCDF-4) and classic NetCDF files
NETCDF_SIGNATURES = (b"\x89HDF", b"CDF\x01", b"CDF\x02")
#: the deepest nesting of lists/mappings a config may have (fvk's own use 2)
CONFIG_MAX_DEPTH = 16


def read_yaml(path: str, option: str = "--config"):
    """The one reader of every YAML config file fvk takes (run options, sweep configs, studies).

    Refused, each as one :class:`ConfigError` line naming ``option`` and the file: a missing or
    unreadable file, anything but a regular file (a FIFO would block the read for ever), a file over
    :data:`CONFIG_MAX_BYTES`, binary content (NUL bytes; NetCDF/HDF5 files), text that is not UTF-8,
    invalid YAML, nesting deeper than :data:`CONFIG_MAX_DEPTH`, numbers too long to read, and a key
    given twice in one mapping (YAML would keep the last silently).
    """
    data = _parse_yaml(_yaml_text(path, option), path, option)
    _check_depth(data, path, option)
    return data


def _yaml_text(path, option):
    """The text of a config file: a regular file, at most CONFIG_MAX_BYTES, UTF-8 (not UTF-16, not binary)."""
    import stat as _stat

    try:
        st = os.stat(path)
    except OSError as e:
        raise ConfigError(option, f"cannot read {path}: {e.strerror}") from None
    except ValueError as e:                       # e.g. an embedded NUL in the name
        raise ConfigError(option, f"cannot read {path!r}: {e}") from None
    if not _stat.S_ISREG(st.st_mode):
        what = "a directory" if _stat.S_ISDIR(st.st_mode) else "not a regular file (a FIFO, device or socket)"
        raise ConfigError(option, f"{path} is {what}")
    if st.st_size > CONFIG_MAX_BYTES:
        raise ConfigError(option, f"{path} is {st.st_size / 2**20:.1f} MiB; a config file is at most "
                                  f"{CONFIG_MAX_BYTES >> 20} MiB")
    try:
        with open(path, "rb") as fh:
            raw = fh.read(CONFIG_MAX_BYTES + 1)
    except OSError as e:
        raise ConfigError(option, f"cannot read {path}: {e.strerror}") from None
    if raw[:2] in (b"\xff\xfe", b"\xfe\xff"):
        raise ConfigError(option, f"{path} is UTF-16 text; save it as UTF-8")
    if raw[:4] in NETCDF_SIGNATURES or b"\x00" in raw:
        kind = "a NetCDF/HDF5 file" if raw[:4] in NETCDF_SIGNATURES else "a binary file"
        raise ConfigError(option, f"{path} is {kind}, not a YAML config")
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise ConfigError(option, f"{path} is not UTF-8 text (byte 0x{raw[e.start]:02x} at offset {e.start}); "
                                  "save it as UTF-8") from None


def _parse_yaml(text, path, option):
    """Safe YAML with every mapping's keys checked for repeats; YAML, depth and number errors as one line."""
    import yaml

    class Loader(yaml.SafeLoader):
        pass

    def mapping(loader, node, deep=False):
        seen = set()
        for key_node, _ in node.value:
            key = loader.construct_object(key_node, deep=deep)
            try:
                dup = key in seen
            except TypeError:                       # an unhashable key: YAML refuses it below
                break
            if dup:
                raise ConfigError(option, f"{path}: key {key!r} is given twice (line {key_node.start_mark.line + 1})")
            seen.add(key)
        return loader.construct_mapping(node, deep=deep)

    Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, mapping)
    try:
        return yaml.load(text, Loader=Loader)        # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as e:
        raise ConfigError(option, f"{path} is not valid YAML: {str(e).splitlines()[0]}") from None
    except ConfigError:
        raise
    except RecursionError:
        raise ConfigError(option, f"{path} is nested too deeply (at most {CONFIG_MAX_DEPTH} levels)") from None
    except ValueError as e:                          # e.g. Python's limit on the digits of an int
        why = str(e).split(";")[0].replace(" for integer string conversion", "")
        raise ConfigError(option, f"{path} holds a value that cannot be read ({why})") from None


def _check_depth(v, path, option, d=0):
    if d > CONFIG_MAX_DEPTH:
        raise ConfigError(option, f"{path} is nested too deeply (at most {CONFIG_MAX_DEPTH} levels)")
    for x in (v.values() if isinstance(v, dict) else v if isinstance(v, list) else ()):
        _check_depth(x, path, option, d + 1)


def load_yaml_options(path: str, option: str = "--config") -> dict:
    """Run options from a YAML mapping (keys with '-' or '_', each once); clear errors for bad files."""
    data = read_yaml(path, option)
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(option, f"{path} must hold a mapping of option: value")
    out = {}
    for k, v in data.items():
        key = str(k).replace("-", "_")
        if key in out:
            raise ConfigError(option, f"{path}: {key!r} is given twice (as {k!r} and with the other spelling)")
        out[key] = v
    return out


def numeric_strings(config: dict, schema: dict) -> dict:
    """``config`` with strings that read as numbers turned into numbers where ``schema`` wants a number
    (PyYAML reads ``5e-4`` as a string: YAML 1.1 needs ``5.0e-4``; Snakemake's ``--config seeds=[3,4]``
    gives a list of strings), also inside lists whose items the schema wants as numbers and across the
    branches of ``oneOf`` / ``anyOf``; other values unchanged."""
    props = schema.get("properties", {})
    return {k: _numeric(v, props.get(k, {})) for k, v in config.items()}


def _kinds(schema: dict) -> tuple[set, list]:
    """The JSON types ``schema`` allows (over its oneOf / anyOf branches) and the item schemas of its arrays."""
    kinds, items = set(), []
    for s in [schema] + schema.get("oneOf", []) + schema.get("anyOf", []):
        t = s.get("type", [])
        t = {t} if isinstance(t, str) else set(t)
        kinds |= t
        if "array" in t and isinstance(s.get("items"), dict):
            items.append(s["items"])
    return kinds, items


def _numeric(v, schema: dict):
    kinds, items = _kinds(schema)
    if isinstance(v, list) and len(items) == 1:
        return [_numeric(x, items[0]) for x in v]
    if isinstance(v, str) and "integer" in kinds and integer_string(v) is not None and \
            ("number" not in kinds or "." not in v and "e" not in v.lower()):
        return integer_string(v)             # exactly, also above 2**53
    if isinstance(v, str) and ("number" in kinds or "integer" in kinds):
        try:
            x = float(v)
        except ValueError:
            return v
        if "integer" in kinds and x.is_integer() and "number" not in kinds:
            return int(x)
        if "number" in kinds and math.isfinite(x):
            return x
    return v
