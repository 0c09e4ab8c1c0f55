# Where every optional tool is required (SKINFIT_REQUIRE_TOOLS=1: CI), a test
# that skips (a tool missing) fails instead: a skip must not pass as a pass.
import os

import pytest


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    if report.skipped and os.environ.get("SKINFIT_REQUIRE_TOOLS") == "1":
        report.outcome = "failed"
        report.longrepr = "skipped where every tool is required (SKINFIT_REQUIRE_TOOLS=1): %s" % (report.longrepr,)
