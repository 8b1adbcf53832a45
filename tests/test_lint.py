"""The house is linted and typed: ``ruff check`` (its rules in pyproject.toml) passes on the
whole checkout, ``mypy`` (its packages and strictness in pyproject.toml) on the packages it
lists, ESLint and TypeScript's checker (tsconfig.json) on the dashboard; run here so that the README's test command runs them."""

import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_ruff_finds_nothing():
    ruff = _venv_tool("ruff")
    assert ruff, "ruff is not installed: pip install -e '.[test]'"
    result = subprocess.run([ruff, "check", "--output-format", "concise", str(ROOT)],
                            capture_output=True, text=True, cwd=ROOT)
    assert result.returncode == 0, result.stdout + result.stderr


def _venv_tool(name: str) -> str | None:
    return shutil.which(name, path=str(Path(sys.executable).parent)) or shutil.which(name)


def test_mypy_finds_nothing():
    mypy = _venv_tool("mypy")
    assert mypy, "mypy is not installed: pip install -e '.[test]'"
    # No file arguments: the `files` list and the per-package strictness come from pyproject.toml.
    result = subprocess.run([mypy, "--no-error-summary", "--no-pretty"], capture_output=True,
                            text=True, cwd=ROOT)
    assert result.returncode == 0, result.stdout + result.stderr


def test_eslint_finds_nothing_in_the_dashboard():
    eslint = ROOT / "node_modules" / ".bin" / "eslint"
    assert eslint.is_file(), ("ESLint is not installed: run `npm ci` at the top of the checkout "
                              "(the README's test command does)")
    result = subprocess.run([str(eslint), "--max-warnings", "0", "web/js"], capture_output=True,
                            text=True, cwd=ROOT)
    assert result.returncode == 0, result.stdout + result.stderr


def test_typescript_checks_the_dashboard():
    tsc = ROOT / "node_modules" / ".bin" / "tsc"
    assert tsc.is_file(), ("TypeScript is not installed: run `npm ci` at the top of the checkout "
                           "(the README's test command does)")
    result = subprocess.run([str(tsc), "-p", "tsconfig.json"], capture_output=True, text=True,
                            cwd=ROOT)
    assert result.returncode == 0, result.stdout + result.stderr


def test_every_dashboard_module_is_type_checked():
    unchecked = [str(p.relative_to(ROOT)) for p in sorted((ROOT / "web" / "js").rglob("*.js"))
                 if not p.read_text(encoding="utf-8").startswith("// @ts-check\n")]
    assert not unchecked, f"start these with `// @ts-check`: {unchecked}"


def test_the_vendored_uplot_is_the_one_its_types_describe():
    # the checker types window.uPlot by the npm package (package.json); the page runs the copy
    vendored = ROOT / "web" / "vendor" / "uplot" / "uPlot.iife.min.js"
    packaged = ROOT / "node_modules" / "uplot" / "dist" / "uPlot.iife.min.js"
    assert packaged.is_file(), "uplot is not installed: run `npm ci` at the top of the checkout"
    assert vendored.read_bytes() == packaged.read_bytes(), (
        "web/vendor/uplot differs from the uplot npm package in package.json: copy it again "
        "from node_modules/uplot/dist, or pin the package to web/vendor/uplot/VERSION")
