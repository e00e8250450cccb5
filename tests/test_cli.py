"""The `lichtspiel` command, run as a user runs it."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

GOOD = b"WorldBegin\nAttributeBegin\nSphere 1 -1 1 360\nAttributeEnd\nWorldEnd\n"
BAD = b'WorldBegin\nSphere 1 -1 "x" 360\nSphere 1 -1 1 360\nFoo\nWorldEnd\n'


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(["lichtspiel", *args], capture_output=True, text=True, check=False)


def test_help_and_version() -> None:
    r = run("--help")
    assert r.returncode == 0
    assert "rib" in r.stdout
    r = run("rib", "--help")
    assert "check" in r.stdout
    assert "cat" in r.stdout
    r = run("--version")
    assert r.returncode == 0
    assert r.stdout.startswith("lichtspiel, version ")


def test_module_entry_point() -> None:
    r = subprocess.run(
        [sys.executable, "-m", "lichtspiel", "--help"], capture_output=True, text=True, check=False
    )
    assert r.returncode == 0
    assert "Usage:" in r.stdout


def test_check_ok(tmp_path: Path) -> None:
    p = tmp_path / "good.rib"
    p.write_bytes(GOOD)
    r = run("rib", "check", str(p))
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == f"{p}: 5 requests, ok"


def test_check_lists_every_error_and_exits_1(tmp_path: Path) -> None:
    p = tmp_path / "bad.rib"
    p.write_bytes(BAD)
    r = run("rib", "check", str(p))
    assert r.returncode == 1
    lines = r.stdout.splitlines()
    assert lines == [
        f"{p}:2:1: error: Sphere: argument 'zmax': expected a number, found string \"x\"",
        f"{p}:4:1: error: unknown request 'Foo'",
        f"{p}: 3 requests, 2 error(s)",
    ]
    assert "Traceback" not in r.stderr


def test_check_missing_file_keeps_going(tmp_path: Path) -> None:
    good = tmp_path / "good.rib"
    good.write_bytes(GOOD)
    r = run("rib", "check", str(tmp_path / "missing.rib"), str(good))
    assert r.returncode == 1
    assert "missing.rib: error: No such file or directory" in r.stderr
    assert f"{good}: 5 requests, ok" in r.stdout
    assert "Traceback" not in r.stderr


def test_cat_to_stdout_and_file(tmp_path: Path) -> None:
    p = tmp_path / "good.rib"
    p.write_bytes(b"WorldBegin AttributeBegin Sphere 1 -1 1 360 AttributeEnd WorldEnd")
    r = run("rib", "cat", str(p))
    assert r.returncode == 0
    assert r.stdout == (
        "WorldBegin\n  AttributeBegin\n    Sphere 1 -1 1 360\n  AttributeEnd\nWorldEnd\n"
    )
    out = tmp_path / "out.rib.gz"
    r = run("rib", "cat", str(p), "-o", str(out), "--binary", "--gzip")
    assert r.returncode == 0, r.stderr
    assert out.read_bytes()[:2] == b"\x1f\x8b"
    r = run("rib", "check", str(out))
    assert r.stdout.strip() == f"{out}: 5 requests, ok"


def test_cat_reports_dropped_requests(tmp_path: Path) -> None:
    p = tmp_path / "bad.rib"
    p.write_bytes(BAD)
    out = tmp_path / "out.rib"
    r = run("rib", "cat", str(p), "-o", str(out))
    assert r.returncode == 1
    assert "expected a number" in r.stderr
    assert out.read_text().count("Sphere") == 1


@pytest.mark.parametrize("args", [["rib", "check"], ["rib", "cat"], ["nosuch"]])
def test_usage_errors_are_clean(args: list[str]) -> None:
    r = run(*args)
    assert r.returncode == 2
    assert "Usage:" in r.stderr
    assert "Traceback" not in r.stderr
