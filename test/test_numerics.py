"""The numerics fingerprint: what a plan's last bits depend on besides the code."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from toas_planner.numerics import blas_cores, numerics_fingerprint, numerics_platform

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_platform_names_the_kernels_numpy_uses_here():
    info = numerics_platform()
    json.dumps(info)  # JSON-able, as the docstring says
    assert set(info) == {"machine", "libc", "versions", "cpu_features", "dispatch", "blas",
                         "glibc_tunables"}
    assert info["glibc_tunables"] == ":".join(
        e for e in os.environ.get("GLIBC_TUNABLES", "").split(":") if e.startswith("glibc.cpu."))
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


def _openblas_verbose_cores(env_extra):
    """The cores OpenBLAS itself reports at load (OPENBLAS_VERBOSE=2), one per copy loaded."""
    env = dict(os.environ, OPENBLAS_VERBOSE="2", **env_extra)
    run = subprocess.run([sys.executable, "-c", "import numpy, scipy.linalg"], env=env,
                         capture_output=True, text=True, timeout=300, check=True)
    return sorted(line.split(":", 1)[1].strip() for line in (run.stdout + run.stderr).splitlines()
                  if line.startswith("Core:"))


def _other_core_env():
    """An OPENBLAS_CORETYPE that differs from the core running here, or skip."""
    cores = blas_cores()
    if not cores:
        pytest.skip("no OpenBLAS that reports its core is loaded here")
    if numerics_platform()["machine"] != "x86_64":
        pytest.skip(f"OPENBLAS_CORETYPE=Prescott names an x86_64 core; this is "
                    f"{numerics_platform()['machine']}")
    if set(cores.values()) == {"Katmai"}:  # (what OpenBLAS runs for Prescott)
        pytest.skip("OpenBLAS already runs its Prescott (Katmai) kernels here")
    return {"OPENBLAS_CORETYPE": "Prescott"}


def _wheel_cores():
    """blas_cores() where numpy's and scipy's wheels carry their OpenBLAS, else skip."""
    cores = blas_cores()
    if set(cores) != {"numpy.libs", "scipy.libs"}:
        pytest.skip(f"numpy's and scipy's OpenBLAS are not the wheels' own here: {cores}")
    return cores


@pytest.mark.system
def test_blas_cores_are_those_openblas_reports_at_load():
    cores = _wheel_cores()
    # numpy's and scipy's wheels each carry an OpenBLAS; both report the core.
    assert sorted(cores.values()) == _openblas_verbose_cores({})


@pytest.mark.system
def test_another_package_s_openblas_does_not_change_the_fingerprint():
    # casadi carries an OpenBLAS of its own (loaded with IPOPT, which the
    # optimal method solves with); it computes none of the planner's numbers,
    # and the fingerprint may be asked before or after it is loaded.
    _wheel_cores()
    code = ("import casadi as ca, json;"
            "from toas_planner.numerics import numerics_platform as p, _mapped_paths as m;"
            "before = json.dumps(p(), sort_keys=True);"
            "x = ca.SX.sym('x');"
            "ca.nlpsol('s', 'ipopt', {'x': x, 'f': (x - 1) ** 2},"
            " {'ipopt.print_level': 0, 'print_time': 0})(x0=0);"
            "print(json.dumps([before == json.dumps(p(), sort_keys=True),"
            " [q for q in m() if 'openblas' in q.lower()]]))")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=300, check=True)
    same, mapped = json.loads(run.stdout.strip().splitlines()[-1])
    assert any("casadi" in q for q in mapped), mapped  # (else this test shows nothing)
    assert same


def test_only_glibc_s_cpu_tunables_count(monkeypatch):
    monkeypatch.setenv("GLIBC_TUNABLES", "glibc.malloc.check=0")
    assert numerics_platform()["glibc_tunables"] == ""
    monkeypatch.setenv("GLIBC_TUNABLES",
                       "glibc.malloc.check=0:glibc.cpu.hwcaps=-AVX2_Usable,-FMA_Usable")
    assert numerics_platform()["glibc_tunables"] == "glibc.cpu.hwcaps=-AVX2_Usable,-FMA_Usable"


@pytest.mark.system
def test_fingerprint_changes_when_openblas_is_told_to_use_other_kernels():
    env = _other_core_env()
    code = ("import json; from toas_planner.numerics import numerics_fingerprint as f, "
            "blas_cores as b; print(f(), json.dumps(b()))")
    out = subprocess.run([sys.executable, "-c", code], env=dict(os.environ, **env),
                         capture_output=True, text=True, timeout=300, check=True).stdout.split(
                             maxsplit=1)
    assert out[0] != numerics_fingerprint()
    forced = json.loads(out[1])
    assert set(forced) == set(blas_cores())
    assert sorted(forced.values()) == _openblas_verbose_cores(env)
    assert set(forced.values()) != set(blas_cores().values())


@pytest.mark.system
def test_pinned_bytes_are_skipped_not_failed_under_other_blas_kernels():
    # Before the fingerprint named OpenBLAS's core, OPENBLAS_CORETYPE=Prescott kept this
    # machine's fingerprint while the TOAS plans' last bits moved: the bit-for-bit
    # test below failed (paper_00 and random_18). Under other kernels it must say why
    # it cannot compare, as on another machine.
    from test_suite_plans_pinned import DIGESTS_BY_FINGERPRINT
    if numerics_fingerprint() not in DIGESTS_BY_FINGERPRINT:
        pytest.skip(f"the pinned bytes are not recorded for this machine's numerics "
                    f"({numerics_fingerprint()}), so they are skipped here anyway")
    env = dict(os.environ, **_other_core_env())
    node = "test/test_suite_plans_pinned.py::test_suite_plans_are_unchanged_bit_for_bit"
    run = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                          "-p", "no:randomly", "-rs", f"{node}[paper_00-toas]"],
                         env=env, cwd=REPO, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    assert "1 skipped" in run.stdout, run.stdout[-3000:]
    assert "recorded on numerics fingerprints" in run.stdout, run.stdout[-3000:]
