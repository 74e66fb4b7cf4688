"""vmgrasp: virtual-mechanism grasp control for the Shadow hand, from Python.

Minimal placeholder (branch ``testbed``): the bindings' own ``__init__`` replaces this file
at merge. The compiled extension ``vmgrasp._core`` is imported lazily, on first use of an
attribute that is not a submodule, so that ``vmgrasp.testbed`` imports without it.
"""

from __future__ import annotations

import importlib
from typing import Any


def __getattr__(name: str) -> Any:
    core = importlib.import_module("vmgrasp._core")
    return getattr(core, name)
