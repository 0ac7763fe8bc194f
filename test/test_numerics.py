"""The numerics fingerprint: what a plan's last bits depend on besides the code."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from toas_planner.numerics import numerics_fingerprint, numerics_platform


def test_platform_names_the_kernels_numpy_uses_here():
    info = numerics_platform()
    json.dumps(info)  # JSON-able, as the docstring says
    assert set(info) == {"machine", "libc", "versions", "cpu_features", "dispatch"}
    assert info["versions"]["numpy"] == np.__version__
    # numpy's own report of the kernel behind float64 power is what the dict holds.
    from numpy.lib.introspect import opt_func_info
    assert info["dispatch"]["power"]["ddd"] == opt_func_info("power", "float64")["power"]["ddd"][
        "current"]


def test_fingerprint_is_sixteen_hex_digits_of_the_platform():
    fp = numerics_fingerprint()
    assert len(fp) == 16 and set(fp) <= set("0123456789abcdef")
    assert numerics_fingerprint() == fp
    # Of the platform: its digest, so machines that differ in any entry differ here.
    import hashlib
    text = json.dumps(numerics_platform(), sort_keys=True)
    assert fp == hashlib.sha256(text.encode()).hexdigest()[:16]


@pytest.mark.system
def test_fingerprint_changes_when_numpy_is_told_to_use_other_kernels():
    features = numerics_platform()["cpu_features"]
    if "X86_V4" not in features:
        pytest.skip("needs an x86_64 CPU whose numpy uses its AVX-512 (X86_V4) kernels; "
                    f"this one has {features}")
    env = dict(os.environ, NPY_DISABLE_CPU_FEATURES="X86_V4 AVX512_ICL AVX512_SPR")
    code = ("from toas_planner.numerics import numerics_fingerprint as f, numerics_platform as p;"
            "import numpy as np, math;"
            "x = np.random.default_rng(0).uniform(0, 2, 100000);"
            "print(f(), int((x ** 3.0 != np.array([math.pow(v, 3.0) for v in x])).sum()))")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         timeout=300, check=True).stdout.split()
    assert out[0] != numerics_fingerprint()
    # Without AVX-512 numpy's power is libm's; with it, it is not, in the last bits of some.
    x = np.random.default_rng(0).uniform(0, 2, 100000)
    import math
    here = int((x ** 3.0 != np.array([math.pow(v, 3.0) for v in x])).sum())
    assert int(out[1]) == 0 and here > 0
