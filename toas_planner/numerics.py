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
the samples are not.

:func:`numerics_fingerprint` names that run-time choice, so that a test
pinning trajectory bytes knows whether the pins were recorded on a machine
that makes the same choices as the one it runs on.
"""

import functools
import hashlib
import importlib
import importlib.metadata
import json
import platform
from typing import Any

#: Distributions whose compiled code computes a plan's numbers.
_DISTRIBUTIONS = ("numpy", "scipy", "numba", "llvmlite", "pin")


def _version(name: str) -> str:
    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return "absent"


def numerics_platform() -> dict[str, Any]:
    """Return the run-time choices a plan's last bits depend on, as a JSON-able dict.

    Returns
    -------
    dict
        ``machine`` (``platform.machine()``), ``libc`` (name and version),
        ``versions`` (of numpy, scipy, numba, llvmlite and Pinocchio's
        ``pin``), ``cpu_features`` (the CPU features numpy found that
        select a kernel: the dispatch targets, plus FMA3 for glibc's
        variants) and ``dispatch`` (per numpy function and signature, the
        SIMD target it uses here, from :func:`numpy.lib.introspect.opt_func_info`).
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
