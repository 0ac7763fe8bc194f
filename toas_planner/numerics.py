"""What the last bits of a plan depend on besides the code and the request.

A plan is deterministic: the same request and seed give the same
trajectory bit for bit, in one process and across processes on one
machine. Across machines the last bits may differ, because some of the
arithmetic is chosen at run time by the CPU: numpy picks a SIMD kernel for
``power``, ``exp``, ``sin`` and others by the features the CPU has (on
AVX-512 machines it uses other approximations than on AVX2 ones, and they
differ in the last bit of about 5 % of the values of ``x ** 3``), OpenBLAS
picks its kernels the same way, and glibc picks FMA variants of its
elementary functions. Durations, violations and everything the verifier
checks are unaffected by such bits in the cases the tests pin; the bytes of
the samples are not. Each of these choices can also be forced by the
environment: numpy's by ``NPY_DISABLE_CPU_FEATURES`` (seen in its dispatch
table), OpenBLAS's by ``OPENBLAS_CORETYPE`` (seen in the core each OpenBLAS
copy reports it runs), glibc's by ``GLIBC_TUNABLES`` (its ``glibc.cpu``
entries).

:func:`numerics_fingerprint` names that run-time choice, so that a test
pinning trajectory bytes knows whether the pins were recorded on a machine
that makes the same choices as the one it runs on.
"""

import ctypes
import functools
import hashlib
import importlib
import importlib.metadata
import json
import os
import platform
from typing import Any

#: Distributions whose compiled code computes a plan's numbers.
_DISTRIBUTIONS = ("numpy", "scipy", "numba", "llvmlite", "pin")

#: The symbols an OpenBLAS build names its running core by: numpy's and scipy's
#: wheels carry their own copies, with a ``scipy_`` prefix and (64-bit integer
#: builds) a ``64_`` suffix.
_CORENAME_SYMBOLS = ("scipy_openblas_get_corename64_", "scipy_openblas_get_corename",
                     "openblas_get_corename64_", "openblas_get_corename")


def _version(name: str) -> str:
    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return "absent"


def _mapped_paths() -> list[str]:
    """Return the files mapped into this process (``/proc/self/maps``), or [] where unknown.

    The path is a line's sixth field, spaces and all; a file deleted since
    it was mapped keeps its path with `` (deleted)`` after it, dropped here.
    """
    try:
        with open("/proc/self/maps", encoding="utf-8", errors="replace") as maps:
            lines = maps.read().splitlines()
    except OSError:
        return []
    paths = set()
    for line in lines:
        fields = line.split(None, 5)
        if len(fields) == 6 and fields[5].startswith("/"):
            paths.add(fields[5].removesuffix(" (deleted)"))
    return sorted(paths)


def _numpy_or_scipy_blas(path: str) -> bool:
    """Whether a mapped OpenBLAS is numpy's or scipy's, not another package's own copy.

    The wheels carry theirs in ``numpy.libs`` and ``scipy.libs``; numpy and
    scipy built against the system's (Debian, ROS) link one outside any
    package directory. A package's own copy (casadi's ``libcasadi-tp-
    openblas``, loaded with IPOPT by the ``optimal`` method) computes none of a
    plan's numbers here, and counting it would make the fingerprint depend on
    whether a process had solved an NLP before it was first asked.
    """
    parent = os.path.basename(os.path.dirname(path))
    if parent in ("numpy.libs", "scipy.libs"):
        return True
    parts = path.split(os.sep)
    return "site-packages" not in parts and "dist-packages" not in parts


def blas_cores() -> dict[str, str]:
    """Return the kernel set ("core") numpy's and scipy's OpenBLAS run in this process.

    OpenBLAS picks its kernels at load time by the CPU, or as
    ``OPENBLAS_CORETYPE`` forces them (another core's kernels can order and
    round a dot product differently, and the segment searches order their
    seeds by one). numpy and scipy are imported first, so their copies are
    among those found.

    Returns
    -------
    dict
        The library's directory name (``numpy.libs``, ``scipy.libs``: the
        wheel that carries it; a system one's own directory, e.g.
        ``openblas-pthread``) -> its core (e.g. ``"Haswell"``), for every
        such OpenBLAS mapped into this process whose core it reports (see
        :func:`_numpy_or_scipy_blas`); empty where none is found (another
        BLAS, or no ``/proc/self/maps``).
    """
    import numpy.linalg  # noqa: F401  (loads numpy's BLAS)
    import scipy.linalg  # noqa: F401  (loads scipy's)

    cores: dict[str, str] = {}
    for path in _mapped_paths():
        if "openblas" not in path.lower() or not _numpy_or_scipy_blas(path):
            continue
        try:
            lib = ctypes.CDLL(path)  # already mapped: the same handle, nothing loaded anew
        except OSError:
            continue
        for symbol in _CORENAME_SYMBOLS:
            get = getattr(lib, symbol, None)
            if get is not None:
                get.restype = ctypes.c_char_p
                name = get()
                if name:
                    where = os.path.basename(os.path.dirname(path))
                    cores[where] = name.decode(errors="replace")
                break
    return cores


def _glibc_cpu_tunables() -> str:
    """Return the ``glibc.cpu.*`` entries of ``GLIBC_TUNABLES`` ("" where none).

    Those choose glibc's kernels (its FMA variants among them); the others
    (``glibc.malloc.*``, ``glibc.rtld.*``, ...) compute no number of a plan.
    """
    entries = os.environ.get("GLIBC_TUNABLES", "").split(":")
    return ":".join(e for e in entries if e.startswith("glibc.cpu."))


def numerics_platform() -> dict[str, Any]:
    """Return the run-time choices a plan's last bits depend on, as a JSON-able dict.

    Returns
    -------
    dict
        ``machine`` (``platform.machine()``), ``libc`` (name and version),
        ``versions`` (of numpy, scipy, numba, llvmlite and Pinocchio's
        ``pin``), ``cpu_features`` (the CPU features numpy found that
        select a kernel: the dispatch targets, plus FMA3 for glibc's
        variants), ``dispatch`` (per numpy function and signature, the
        SIMD target it uses here, from :func:`numpy.lib.introspect.opt_func_info`),
        ``blas`` (:func:`blas_cores`) and ``glibc_tunables`` (the
        ``glibc.cpu.*`` entries of the ``GLIBC_TUNABLES`` environment
        variable, "" where none: they can turn glibc's FMA variants off).
    """
    from numpy.lib.introspect import opt_func_info

    # numpy's own record of what it found and what it can dispatch to (the
    # module numpy.show_runtime reads); absent in a numpy built without dispatch.
    umath = importlib.import_module("numpy._core._multiarray_umath")
    features = getattr(umath, "__cpu_features__", {})
    dispatchable = set(getattr(umath, "__cpu_dispatch__", ()))
    dispatch = {name: {sig: info.get("current", "") for sig, info in sorted(sigs.items())}
                for name, sigs in sorted(opt_func_info().items())}
    return {
        "machine": platform.machine(),
        "libc": list(platform.libc_ver()),
        "versions": {name: _version(name) for name in _DISTRIBUTIONS},
        "cpu_features": sorted(k for k, on in features.items()
                               if on and (k in dispatchable or k in ("FMA3", "ASIMD"))),
        "dispatch": dispatch,
        "blas": blas_cores(),
        "glibc_tunables": _glibc_cpu_tunables(),
    }


@functools.lru_cache(maxsize=1)
def numerics_fingerprint() -> str:
    """Return a short digest of :func:`numerics_platform`: 16 hex digits.

    Two machines with the same fingerprint run the same kernels in the
    same library versions, so a plan's bytes recorded on one hold on the
    other.
    """
    text = json.dumps(numerics_platform(), sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]
