"""Layering the code enforces (as tconbeer/harlequin does): import-linter contracts from
pyproject.toml, and fresh interpreters that check what importing really loads."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
HEAVY = ("numpy", "scipy", "sklearn", "textual", "vosk", "rich", "sounddevice", "pyttsx3")
BELOW_TUI = ("session", "live", "sources", "formats", "learning", "speech", "sim")


def loaded_after(code: str) -> set[str]:
    """Top-level module names loaded by a fresh interpreter after running ``code``."""
    script = code + "\nimport json, sys\nprint(json.dumps(sorted(sys.modules)))\n"
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         timeout=120, cwd=ROOT, check=True).stdout
    return {name.split(".")[0] for name in json.loads(out.splitlines()[-1])}


def test_the_import_contracts_in_pyproject_are_kept(capsys):
    importlinter_cli = pytest.importorskip("importlinter.cli")
    code = importlinter_cli.lint_imports(config_filename=str(ROOT / "pyproject.toml"))
    report = capsys.readouterr().out
    assert code == 0, report
    assert report.count("KEPT") >= 3 and "BROKEN" not in report


def test_the_command_line_starts_without_the_heavy_libraries():
    # what `poseapp --help` does: the parser with every command registered
    loaded = loaded_after("import poseapp.cli\nposeapp.cli.build_parser()")
    assert not loaded & set(HEAVY), sorted(loaded & set(HEAVY))


def test_nothing_below_the_tui_loads_textual():
    code = f"""
import importlib, pkgutil
import poseapp
for pkg in {BELOW_TUI!r}:
    base = importlib.import_module("poseapp." + pkg)
    for info in pkgutil.walk_packages(base.__path__, base.__name__ + "."):
        try:
            importlib.import_module(info.name)
        except ImportError as exc:  # an optional extra (camera, parquet) that is not here
            print("skipped", info.name, exc)
for name in ("records", "events", "skeleton", "defaults", "errors", "text", "clock"):
    importlib.import_module("poseapp." + name)
"""
    loaded = loaded_after(code)
    assert "numpy" in loaded  # the modules really were imported
    assert "textual" not in loaded and "rich" not in loaded


def test_no_cli_module_loads_a_heavy_library_at_import_time():
    # every module, handlers' helpers included (_frontends, _common): what a command's
    # --help or a parse error costs before its handler runs
    loaded = loaded_after("""
import importlib, pkgutil
import poseapp.cli
for info in pkgutil.iter_modules(poseapp.cli.__path__):
    importlib.import_module("poseapp.cli." + info.name)
""")
    assert "poseapp" in loaded
    assert not loaded & set(HEAVY), sorted(loaded & set(HEAVY))
