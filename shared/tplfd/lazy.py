"""Package namespaces that import their submodules on first use (PEP 562).

``from tplfd.motion import MotionConfig`` then loads only ``tplfd.motion.config``, not Pinocchio
and SciPy with it, so that a command's ``--help`` (and any command that needs little) starts fast.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable


def lazy_exports(package: str, exports: dict[str, tuple[str, ...]]) -> tuple[Callable, Callable]:
    """``__getattr__`` and ``__dir__`` for ``package`` whose public names are ``exports``: each
    module, the names it defines."""
    namespace = importlib.import_module(package)
    home = {name: module for module, names in exports.items() for name in names}

    def __getattr__(name: str):
        if name not in home:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(home[name]), name)
        setattr(namespace, name, value)
        return value

    def __dir__() -> list[str]:
        return sorted(set(vars(namespace)) | set(home))

    return __getattr__, __dir__
