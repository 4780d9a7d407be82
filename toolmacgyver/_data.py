"""Where the shipped data is: the scenario specs (``tasks/``) and the controller configs (``controllers/``).

Both folders live at the top of the repository, where users read and copy them. A wheel carries copies
inside the package, as ``toolmacgyver/_data/<folder>`` (``setup.py``'s build step puts them there), found
with :mod:`importlib.resources`; a source checkout or an editable install, which has no such copy, uses the
repository's folders.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Literal

DataFolder = Literal["tasks", "controllers"]


def data_dir(folder: DataFolder) -> Path:
    """The installed copy of ``folder`` if the package carries one, else the source checkout's."""
    packaged = resources.files("toolmacgyver") / "_data" / folder
    if packaged.is_dir():
        return Path(str(packaged))
    return Path(__file__).resolve().parents[1] / folder
