"""The house is linted: ``ruff check`` (its rules in pyproject.toml) passes on the whole
checkout, run here so that the README's test command runs it."""

import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_ruff_finds_nothing():
    ruff = shutil.which("ruff", path=str(Path(sys.executable).parent)) or shutil.which("ruff")
    assert ruff, "ruff is not installed: pip install -e '.[test]'"
    result = subprocess.run([ruff, "check", "--output-format", "concise", str(ROOT)],
                            capture_output=True, text=True, cwd=ROOT)
    assert result.returncode == 0, result.stdout + result.stderr


def test_eslint_finds_nothing_in_the_dashboard():
    eslint = ROOT / "node_modules" / ".bin" / "eslint"
    assert eslint.is_file(), ("ESLint is not installed: run `npm ci` at the top of the checkout "
                              "(the README's test command does)")
    result = subprocess.run([str(eslint), "--max-warnings", "0", "web/js"], capture_output=True,
                            text=True, cwd=ROOT)
    assert result.returncode == 0, result.stdout + result.stderr
