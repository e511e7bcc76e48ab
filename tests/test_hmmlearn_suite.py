"""hmmlearn's own GaussianHMM test suite, run against our GaussianHMM.

The module is hmmlearn 0.3.3's ``tests/test_gaussian_hmm.py`` from the
installed test-only hmmlearn (never imported by ``src/``), read as text with
one change: ``from .. import hmm`` becomes ``from gaze_intent_core import hmm``
(its helpers still come from ``hmmlearn.tests``). So every assertion is
hmmlearn's, on our class. The tests that cannot pass, each for a reason that
is not a gap a user would hit, are listed in EXPECTED_FAILURES and run as
strict xfails: if one starts passing, the list is wrong and the suite fails.
"""
import importlib.util
import pathlib
import re

import numpy as np
import pytest

import hmmlearn  # noqa: F401  test-only oracle (requirements-test.txt): missing is an error

pytestmark = pytest.mark.slow     # 98 tests, about 30 s on an idle machine
_spec = importlib.util.find_spec("hmmlearn.tests")
_SOURCE = pathlib.Path(_spec.origin).with_name("test_gaussian_hmm.py")

# test id -> why it cannot pass with our class
EXPECTED_FAILURES = {
    "TestGaussianHMMWithSphericalCovars::test_underflow_from_scaling[scaling]":
        "asserts that hmmlearn's scaling recursion underflows to a ValueError; ours runs "
        "in the log domain for both implementations and fits the same data",
}


def _load_suite():
    text = _SOURCE.read_text()
    changed, n = re.subn(r"^from \.\. import hmm$", "from gaze_intent_core import hmm", text,
                         flags=re.MULTILINE)
    assert n == 1, "hmmlearn's test module no longer imports its hmm module the expected way"
    changed = changed.replace("from . import ", "from hmmlearn.tests import ", 1)
    # hmmlearn.tests sets np.seterr(all="warn") on import: keep it from leaking into our suite
    saved = np.geterr()
    try:
        namespace = {"__name__": "hmmlearn_gaussian_suite", "__file__": str(_SOURCE)}
        exec(compile(changed, str(_SOURCE), "exec"), namespace)
    finally:
        np.seterr(**saved)
    return namespace


SEED = 2021   # hmmlearn's conftest seeds numpy's global state once per session at random


@pytest.fixture(autouse=True)
def _seeded_global_state():
    """Each test starts from the same global numpy state (random_state=None draws from it), so
    a test's initialisation does not depend on which tests ran before it."""
    saved = np.random.get_state()
    np.random.seed(SEED)
    yield
    np.random.set_state(saved)


_SUITE = _load_suite()
for _name, _obj in _SUITE.items():
    if _name.startswith("Test") and isinstance(_obj, type):
        globals()[_name] = _obj


def test_expected_failures_name_real_tests():
    """Every listed exception names a test that exists in hmmlearn's module."""
    for key in EXPECTED_FAILURES:
        cls, name = key.split("::")
        base = name.split("[")[0]
        assert cls in _SUITE and hasattr(_SUITE[cls], base), key
