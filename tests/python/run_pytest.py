"""One ctest: runs the named pytest cases of the paintbake module.

    run_pytest.py NODEID...

Exit status: pytest's, except that a missing numpy or pytest is a skip
(77, the ctests' SKIP_RETURN_CODE) with the reason printed, and "no tests
collected" (pytest's 5: a renamed case, a bad node id) is a failure, so a
ctest never passes without running its case.
"""

import os
import sys

SKIP = 77

for module in ("numpy", "pytest"):
    try:
        __import__(module)
    except ImportError as e:
        print(f"SKIPPED: {sys.executable} cannot import {module} ({e}); "
              f"Debian: apt-get install python3-{module}")
        sys.exit(SKIP)

import pytest  # noqa: E402

here = os.path.dirname(os.path.abspath(__file__))
status = pytest.main(["-q", "-p", "no:cacheprovider", "--rootdir", here, *sys.argv[1:]])
if status == pytest.ExitCode.NO_TESTS_COLLECTED:
    print(f"FAILED: no test collected for {sys.argv[1:]}")
    sys.exit(1)
sys.exit(int(status))
