"""The house's import graph: every package of ``app`` sits in a layer and imports only from the
layers below it, so the graph has no cycle and no upward arrow. Imports are read from the source
(``ast``), function-level ones included: a lazy import is still an arrow."""

import ast
from pathlib import Path

APP = Path(__file__).resolve().parents[1] / "app"

# Bottom to top. A package may import packages of the layers before its own, never its own layer
# or a later one. A new package goes in the lowest layer its imports allow.
LAYERS = (
    ("exceptions",),
    ("resources", "model_files", "ports", "motion", "envelope"),
    ("kinematics", "storage", "safety", "metrics", "drives"),
    ("trajectory", "accuracy", "twin", "accounts"),
    ("control", "prescribing", "mocap"),
    ("reports", "viewer", "interaction"),
    ("fhir",),
    ("sessions",),
    ("api",),
    ("bench",),
    ("cli",),
    ("__main__",),
)
LAYER = {name: k for k, names in enumerate(LAYERS) for name in names}


def _package(path: Path) -> str:
    """app/<package>/... or app/<module>.py -> the top-level part's name."""
    return path.relative_to(APP).with_suffix("").parts[0]


def _arrows() -> set[tuple[str, str, str]]:
    arrows = set()
    for path in APP.rglob("*.py"):
        source = _package(path)
        if source == "__init__":
            continue
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            else:
                continue
            for name in names:
                parts = name.split(".")
                if parts[0] == "app" and len(parts) > 1 and parts[1] != source:
                    arrows.add((source, parts[1], str(path.relative_to(APP.parent))))
    return arrows


def test_every_package_of_app_has_a_layer():
    packages = {_package(p) for p in APP.rglob("*.py")} - {"__init__"}
    assert packages <= set(LAYER), f"put {sorted(packages - set(LAYER))} in a layer of LAYERS"


def test_no_package_imports_its_own_layer_or_one_above():
    upward = sorted(f"{where}: {source} (layer {LAYER[source]}) imports {target} "
                    f"(layer {LAYER.get(target, '?')})"
                    for source, target, where in _arrows()
                    if LAYER.get(target, len(LAYERS)) >= LAYER.get(source, -1))
    assert not upward, "\n".join(upward)
