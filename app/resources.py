"""Where the console's data folders are: ``models/``, ``migrations/`` and ``web/``.

In a checkout (and an editable install) they are the top-level folders beside ``app/``, where
the design keeps them. A built wheel (``pip install .``) carries them inside the package, as
``app/_data/<name>`` (``force-include`` in pyproject.toml). :func:`data_dir` finds them either
way; nothing else in the code knows where they are.
"""

from __future__ import annotations

from pathlib import Path

from app.exceptions import ConsoleError

_PACKAGE = Path(__file__).resolve().parent
DATA_FOLDERS = ("models", "migrations", "web")


def data_dir(name: str) -> Path:
    """The folder ``name`` (one of :data:`DATA_FOLDERS`) of this installation."""
    if name not in DATA_FOLDERS:
        raise ValueError(f"{name!r} is not a data folder; one of {', '.join(DATA_FOLDERS)}")
    places = (_PACKAGE / "_data" / name, _PACKAGE.parent / name)
    for place in places:
        if place.is_dir():
            return place
    raise ConsoleError(f"the console's {name}/ folder is missing (looked in "
                       f"{' and '.join(map(str, places))}): reinstall the console")
