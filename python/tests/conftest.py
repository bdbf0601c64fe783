"""Shared by the Python tests: every folder they make with tempfile lands in one scratch folder,
removed when the session ends, passed or failed."""

import shutil
import tempfile

import pytest


@pytest.fixture(scope="session", autouse=True)
def _scratch_root():
    root = tempfile.mkdtemp(prefix="homview-py-tests-")
    before = tempfile.tempdir
    tempfile.tempdir = root
    yield
    tempfile.tempdir = before
    shutil.rmtree(root, ignore_errors=True)
