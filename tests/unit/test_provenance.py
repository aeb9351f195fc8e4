"""What run.json, sample.json and validation records say produced them
(lsmshock/io/provenance.py): the kernels' source digest and the git commit of the code."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

from lsmshock.io import provenance
from lsmshock.kernels import kernel_digest


def test_versions_name_the_kernels_and_the_commit():
    v = provenance.versions()
    assert v["kernels"] == kernel_digest() and re.fullmatch(r"[0-9a-f]{12}", v["kernels"])
    assert v["source"] == "not a git checkout" or re.fullmatch(
        r"[0-9a-f]{40}(-dirty)?", v["source"]
    )


def test_the_commit_is_this_checkouts_head():
    """In a git checkout of lsmshock (a clone, CI's included) ``source`` is its HEAD."""
    root = Path(provenance.__file__).resolve().parents[2]
    try:
        head = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "HEAD"],
            capture_output=True, text=True, check=True,
        ).stdout.strip()  # fmt: skip
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    assert provenance.source_commit().removesuffix("-dirty") == head


def test_a_package_outside_its_own_checkout_names_no_commit(tmp_path, monkeypatch):
    """A wheel installed inside some other repository must not report that repository's
    commit as its own."""
    other = tmp_path / "project"
    (other / "venv" / "lsmshock").mkdir(parents=True)
    subprocess.run(["git", "init", "-q", str(other)], check=True)
    subprocess.run(
        ["git", "-C", str(other), "-c", "user.name=t", "-c", "user.email=t@t",
         "commit", "-q", "--allow-empty", "-m", "theirs"],
        check=True,
    )  # fmt: skip
    monkeypatch.setattr(provenance, "PACKAGE_DIR", other / "venv" / "lsmshock")
    provenance.source_commit.cache_clear()
    try:
        assert provenance.source_commit() == "not a git checkout"
    finally:
        provenance.source_commit.cache_clear()
