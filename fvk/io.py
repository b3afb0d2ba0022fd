"""The I/O layer: every file fvk writes goes through here.

* The theory file is built here from its plain arrays (:func:`theory_dataset`, from
  :func:`fvk.theory.tables.solution`), the run file by :func:`fvk.estimators.run_dataset` (beside the
  registry of its fields); the numerics and the theory never build datasets.
  The sweep (merge, fits) and the studies work on labelled data by nature and build their own
  datasets, but write them only through :func:`write_dataset` with :func:`encoding` and
  :func:`provenance` from here.
* One atomic writer (:func:`atomic_write`: temporary file in the same folder, fsync, the umask's
  mode, rename, folder fsync; never over a non-regular file) for NetCDF, HDF5 checkpoints,
  wisdom, figures and texts, so a reader never sees a half-written output; a full disk is
  :class:`NoSpace` with the previous file intact.
* Path checks before any work (:func:`check_target`, :func:`check_distinct`) and one-line errors
  for unreadable inputs (:func:`open_input`).

Attributes are attached where a variable is built; encodings are passed at write time.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import errno
import functools
import hashlib
import os
import stat
import subprocess
import sys
import tempfile


__all__ = ["theory_dataset", "attr_value", "write_dataset", "write_text", "provenance", "check_target",
           "check_distinct", "OutputLock", "folder_lock", "atomic_write", "encoding", "open_input", "remove_stale_temps", "PathError", "NoSpace", "git_commit"]


@functools.lru_cache(maxsize=1)
def git_commit() -> str:
    """Commit of the fvk source tree, or 'unknown' outside a git checkout.

    Only the package's own files count (results written into the checkout do not make it dirty); a package
    with uncommitted changes reads ``<commit>-dirty.<hash>``, the hash the first 12 hex digits of the SHA-256
    of ``git diff HEAD -- fvk``, so that two different dirty states are told apart."""
    here = os.path.dirname(os.path.abspath(__file__))
    try:
        out = subprocess.run(["git", "-C", here, "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5)
        if out.returncode == 0:
            diff = subprocess.run(["git", "-C", here, "diff", "HEAD", "--", "."], capture_output=True,
                                  timeout=5).stdout
            if not diff:
                return out.stdout.strip()
            return f"{out.stdout.strip()}-dirty.{hashlib.sha256(diff).hexdigest()[:12]}"
    except (OSError, subprocess.SubprocessError):
        pass
    return "unknown"


def provenance(command: str | None = None) -> dict:
    from fvk import __version__

    cmd = command if command is not None else " ".join(sys.argv)
    now = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
    return {"Conventions": "CF-1.8", "fvk_version": __version__, "git_commit": git_commit(),
            "history": f"{now} fvk {__version__} ({git_commit()}): {cmd}"}


def attr_value(v):
    """netCDF attributes cannot be None or bool."""
    if v is None:
        return "none"
    if isinstance(v, bool):
        return int(v)
    return v


class PathError(OSError):
    """A user-given path that cannot be used; the message is one line naming the option."""


class NoSpace(OSError):
    """The disk is full (ENOSPC) while writing ``path``; nothing was replaced."""

    def __init__(self, path):
        super().__init__(errno.ENOSPC, f"no space left on device writing {path}")
        self.path = path


#: a write that fails with less than this left on its filesystem counts as "no space left"
FULL_BELOW_BYTES = 64 * 1024


def _disk_full(folder: str) -> bool:
    try:
        st = os.statvfs(folder)
    except OSError:
        return False
    return st.f_bavail * st.f_frsize < FULL_BELOW_BYTES


def _is_enospc(e: BaseException) -> bool:
    return (isinstance(e, OSError) and e.errno == errno.ENOSPC) or "No space left" in str(e)


def refuse_existing(path: str | None, option: str, force: bool) -> None:
    """Refuse to replace an existing ``path`` unless ``force`` (a command's ``--force``): a finished result is not
    overwritten by running a command again by mistake."""
    if path is not None and not force and os.path.lexists(path):
        raise PathError(f"{option}: {path} exists; pass --force to replace it")


def check_target(path: str, option: str = "--out") -> None:
    """Refuse a path that cannot be an output: empty, a directory, an existing non-regular file
    (device, FIFO, socket), or in a folder that cannot be made or written (probe file)."""
    if not isinstance(path, str) or not path.strip():
        raise PathError(f"{option}: empty path")
    try:
        path.encode("utf-8")
    except UnicodeEncodeError:
        raise PathError(f"{option}: {ascii(path)} is not a UTF-8 name (NetCDF and HDF5 cannot write it); "
                        "choose a name in UTF-8") from None
    if "\0" in path:
        raise PathError(f"{option}: {ascii(path)} contains a NUL byte")
    if path.endswith(("/", os.sep)):
        raise PathError(f"{option}: {path} ends with '/', which names a folder: give a file name")
    if os.path.isdir(path):
        raise PathError(f"{option}: {path} is a directory")
    base = os.path.basename(path)
    limit = _name_max(os.path.dirname(os.path.abspath(path)))
    if len(os.fsencode(base)) > limit:
        raise PathError(f"{option}: the file name is {len(os.fsencode(base))} bytes, more than this filesystem's "
                        f"{limit}")
    if os.path.islink(path):
        raise PathError(f"{option}: {path} is a symbolic link (to {os.readlink(path)}): fvk replaces outputs by "
                        "renaming a new file over them, which would replace the link, not its target; give the "
                        "target's own path")
    if os.path.lexists(path) and not stat.S_ISREG(os.stat(path).st_mode if os.path.exists(path)
                                                   else os.lstat(path).st_mode):
        raise PathError(f"{option}: {path} exists and is not a regular file")
    d = os.path.dirname(os.path.abspath(path)) or "."
    try:
        os.makedirs(d, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=d, prefix=".fvk-probe-")
        os.close(fd)
        os.unlink(tmp)
    except OSError as e:
        raise PathError(f"{option}: cannot write {path}: {e.strerror or e}") from None


def _name_max(folder: str) -> int:
    """The longest file name (bytes) the filesystem of ``folder`` (or its nearest existing parent) takes."""
    d = folder
    while d and not os.path.isdir(d):
        d = os.path.dirname(d) if os.path.dirname(d) != d else ""
    try:
        return int(os.pathconf(d or ".", "PC_NAME_MAX"))
    except (OSError, ValueError):
        return 255


#: temporary names are "." + name + "." + 8 random characters + ".tmp"; a name longer than this is
#: shortened to its first TEMP_NAME_KEEP characters and a hash, so every name the filesystem takes works
TEMP_NAME_KEEP = 100


def _temp_prefix(path: str) -> str:
    base = os.path.basename(path)
    if len(os.fsencode(base)) > TEMP_NAME_KEEP + 40:
        import hashlib

        base = base[:TEMP_NAME_KEEP] + "~" + hashlib.sha1(os.fsencode(base)).hexdigest()[:12]
    return "." + base + "."


def check_distinct(paths: dict) -> None:
    """Refuse two options naming the same file (``{option: path}``; None entries skipped)."""
    seen = {}
    for opt, p in paths.items():
        if not p:
            continue
        key = os.path.realpath(p)
        for o2, (k2, p2) in seen.items():
            same = key == k2
            if not same and os.path.exists(p) and os.path.exists(p2):
                try:
                    same = os.path.samefile(p, p2)
                except OSError:
                    pass
            if same:
                raise PathError(f"{opt}: {p} is the same file as {o2} {p2}")
        seen[opt] = (key, p)


def lock_path(path: str) -> str:
    """The lock file of output ``path`` (:class:`OutputLock`): ``.<name>.lock`` beside it (the name shortened as
    the temporary files' are)."""
    return os.path.join(os.path.dirname(os.path.abspath(path)), _temp_prefix(path) + "lock")


def lock_holder(path: str) -> str | None:
    """The pid of the process holding :class:`OutputLock` on ``path`` (an fvk process writing it), else None (no
    lock file, or one nobody holds: left by a killed writer)."""
    import fcntl

    try:
        fd = os.open(lock_path(path), os.O_RDONLY)
    except OSError:
        return None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except OSError:
            return os.read(fd, 32).decode(errors="replace").strip() or "unknown"
        fcntl.flock(fd, fcntl.LOCK_UN)
        return None
    finally:
        os.close(fd)


class OutputLock:
    """An exclusive lock on an output name, held while one process produces it (``flock`` on the hidden
    file ``.<name>.lock`` beside it, removed on release; a killed holder's lock dies with it).  A second
    process asking for the same name gets :class:`PathError` naming the holder's pid."""

    def __init__(self, path: str, option: str = "--out"):
        import fcntl

        self.lockfile = lock_path(path)
        while True:
            fd = os.open(self.lockfile, os.O_RDWR | os.O_CREAT, 0o666 & ~_umask())
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                try:
                    holder = os.read(fd, 32).decode(errors="replace").strip() or "unknown"
                finally:
                    os.close(fd)
                raise PathError(f"{option}: another fvk process (pid {holder}) is writing {path}; wait for it "
                                "to finish or choose another name") from None
            try:                            # the file we locked must still be the one under the name
                same = os.path.samestat(os.fstat(fd), os.stat(self.lockfile))
            except OSError:
                same = False
            if same:
                break
            os.close(fd)
        os.ftruncate(fd, 0)
        os.write(fd, str(os.getpid()).encode())
        self.fd = fd

    def release(self) -> None:
        if self.fd is None:
            return
        try:
            os.unlink(self.lockfile)
        except OSError:
            pass
        os.close(self.fd)
        self.fd = None


@contextlib.contextmanager
def folder_lock(folder):
    """Wait for an exclusive advisory lock (flock) on ``folder`` itself and hold it for the block, no lock file
    left behind (unlike :class:`OutputLock`, which refuses a second process at once); without a lock where the
    filesystem has none.  For a file that the first of several processes makes and the others read (the FFTW
    wisdom of a sweep)."""
    import fcntl

    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        yield
        return
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX)
        except OSError:
            pass
        yield
    finally:
        os.close(fd)                                  # closing releases the lock


def _umask() -> int:
    m = os.umask(0)
    os.umask(m)
    return m


def atomic_write(path: str, write) -> None:
    """Call ``write(tmp)`` on a temporary file next to ``path``, fsync it, give it the mode the umask
    asks for, and rename it over ``path`` (a regular file or a new name only); fsync the folder.

    A reader never sees a half-written file; on any failure the temporary file is removed and
    ``path`` is unchanged.  A full disk raises :class:`NoSpace` (one line, the path named)."""
    d = os.path.dirname(os.path.abspath(path)) or "."
    try:
        os.makedirs(d, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=d, prefix=_temp_prefix(path), suffix=".tmp")
        os.close(fd)
    except OSError as e:
        if _is_enospc(e):
            raise NoSpace(path) from None
        raise
    try:
        write(tmp)
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_umask())
        if os.path.lexists(path) and not (os.path.islink(path) or stat.S_ISREG(os.lstat(path).st_mode)):
            raise PathError(f"{path} exists and is not a regular file: not replaced")
        os.replace(tmp, path)
        try:
            dfd = os.open(d, os.O_RDONLY)
            try:
                os.fsync(dfd)
            finally:
                os.close(dfd)
        except OSError:
            pass
    except BaseException as e:
        # libraries (netCDF4/HDF5) report a full disk as their own error ("NetCDF: HDF error"): judge by
        # the space left while the temporary file still holds what it took
        full = _is_enospc(e) or (isinstance(e, Exception) and _disk_full(d))
        if os.path.exists(tmp):
            try:                # a library that failed to close it (HDF5 on a full disk) keeps the space of an
                os.truncate(tmp, 0)     # unlinked file for the process's life: free the blocks first
            except OSError:
                pass
            os.unlink(tmp)
        if full:
            raise NoSpace(path) from None
        raise


def remove_stale_temps(path: str) -> list[str]:
    """Remove temporary files that :func:`atomic_write` left for ``path`` when a process was killed
    mid-write (".<name>.*.tmp" beside it); returns the removed paths."""
    import glob

    d = os.path.dirname(os.path.abspath(path)) or "."
    pattern = os.path.join(glob.escape(d), glob.escape(_temp_prefix(path)) + "*.tmp")
    removed = []
    for p in glob.glob(pattern):
        try:
            if stat.S_ISREG(os.lstat(p).st_mode):
                os.unlink(p)
                removed.append(p)
        except OSError:
            pass
    return removed


def write_text(path: str, text: str) -> None:
    """Write ``text`` to ``path`` atomically: never a half-written file."""
    def w(tmp):
        with open(tmp, "w") as fh:
            fh.write(text)
    atomic_write(path, w)


#: a long_name at most this long (xarray's plot labels are made of it); the rest of the text goes to description
LONG_NAME_MAX = 60


def _short(text: str) -> str:
    """The head of a long name: up to its first ': ', ' (', '; ' or ', ' past the tenth character, or its first words
    within LONG_NAME_MAX."""
    for sep in (": ", " (", "; ", ", "):
        i = text.find(sep, 10)
        if 0 < i <= LONG_NAME_MAX:
            return text[:i]
    return text[:LONG_NAME_MAX].rsplit(" ", 1)[0]


def cf_tidy(ds):
    """CF habits on every variable of ``ds`` (in place; idempotent): an estimate names its errors in
    ``ancillary_variables`` (``X_err``, ``X_syst``), and a long_name over LONG_NAME_MAX characters is cut to its head,
    the whole text kept in ``description``."""
    for name, v in ds.variables.items():
        anc = [f"{name}{s}" for s in ("_err", "_syst") if f"{name}{s}" in ds.variables]
        if anc and "ancillary_variables" not in v.attrs:
            v.attrs["ancillary_variables"] = " ".join(anc)
        ln = v.attrs.get("long_name")
        if isinstance(ln, str) and len(ln) > LONG_NAME_MAX:
            v.attrs.setdefault("description", ln)
            v.attrs["long_name"] = _short(ln)
    return ds


def write_dataset(ds, path: str, encoding: dict | None = None) -> None:
    """Write ``ds`` to ``path`` atomically (netCDF4 format), CF-tidied (:func:`cf_tidy`)."""
    cf_tidy(ds)
    atomic_write(path, lambda tmp: ds.to_netcdf(tmp, engine="netcdf4", format="NETCDF4", encoding=encoding or {}))


def open_input(path: str, option: str, kind: str | None = None):
    """Open a NetCDF input with one-line errors: missing, a directory, not NetCDF, or (``kind``
    given) not an fvk file of that kind (title "fvk <kind>...")."""
    import xarray as xr

    if os.path.isdir(path):
        raise PathError(f"{option}: {path} is a directory")
    if not os.path.exists(path):
        raise PathError(f"{option}: no such file: {path}")
    try:
        ds = xr.open_dataset(path)
    except Exception as e:  # noqa: BLE001 - any reader failure is a bad input
        raise PathError(f"{option}: {path} is not a readable NetCDF file ({type(e).__name__})") from None
    if kind is not None and not str(ds.attrs.get("title", "")).startswith(f"fvk {kind}"):
        ds.close()
        raise PathError(f"{option}: {path} is not an fvk {kind} file (title {ds.attrs.get('title', 'none')!r})")
    return ds


def encoding(ds, level: int = 4) -> dict:
    """The one NetCDF encoding of fvk files: zlib on every data variable."""
    return {v: {"zlib": True, "complevel": level} for v in ds.data_vars}



def theory_dataset(sol: dict):
    """(dataset, encoding) of ``fvk theory`` from :func:`fvk.theory.tables.solution`: gamma(nx, ny),
    the shell averages, the asymptotic curves with the paper's and the fitted (A, B), the axis and
    diagonal cuts."""
    import xarray as xr

    lat = sol["lattice"]
    one = {"units": "1"}
    shell = {"gamma_shell": "shell average of the lattice SCE Gamma",
             "n_modes": "lattice modes in the shell (both of each +-n pair)",
             "gamma_asym_paper": "asymptotic Gamma with the paper's A(g), B(g)",
             "gamma_asym_fit": "asymptotic Gamma with (A, B) fitted to gamma_shell",
             "fit_residual": "relative residual gamma_asym_fit/gamma_shell - 1",
             "paper_residual": "relative deviation gamma_asym_paper/gamma_shell - 1"}
    ds = xr.Dataset(
        {"gamma": (("nx", "ny"), sol["gamma"], {"long_name": "SCE decay rate Gamma_n (lattice solution)", **one,
                                                 "comment": "NaN at the origin and off the lattice"}),
         **{k: (("n",), sol[k], {"long_name": v, **one}) for k, v in shell.items()},
         "gamma_axis": (("n_axis",), sol["gamma_axis"], {"long_name": "Gamma along the lattice axis (n, 0)", **one}),
         "gamma_diagonal": (("n_diag",), sol["gamma_diagonal"],
                            {"long_name": "Gamma along the diagonal (n, n)", **one})},
        coords={"nx": ("nx", lat.centred_coords(), {"long_name": "wavevector component n_x", **one}),
                "ny": ("ny", lat.centred_coords(), {"long_name": "wavevector component n_y", **one}),
                "n": ("n", sol["n"], {"long_name": "wavevector magnitude |n|", **one}),
                "n_axis": ("n_axis", sol["n_axis"], {"long_name": "|n| of the axis modes (n, 0)", **one}),
                "n_diag": ("n_diag", sol["n_diag"], {"long_name": "|n| of the diagonal modes (n, n)", **one})})
    ds.attrs.update(provenance())
    ds.attrs.update({"title": "fvk theory: lattice SCE solution", "K": lat.K, "g": sol["g"], "cutoff": lat.cutoff,
                     "n_max": float(lat.n_max)})
    ds.attrs.update({k: sol[k] for k in ("iterations", "residual", "A_paper", "B_paper", "A_fit", "B_fit",
                                         "A_fit_err", "B_fit_err", "fit_rms_residual", "fit_max_residual",
                                         "paper_rms_deviation")})
    return ds, encoding(ds)
