"""Device types registered by name: one config class per type, its implementation imported lazily.

The robots (:mod:`tplfd.hw.robots`) and cameras (:mod:`tplfd.hw.cameras`) of a cell each keep one
:class:`DeviceTypes`, so a ``[robot]`` or ``[camera]`` table names its type and options alike.
"""

from __future__ import annotations

import dataclasses
import importlib
from typing import Any, Callable

from tplfd.errors import InputError


def check_options(cls: type, options: set[str], where: str, what: str, hidden: set[str] = frozenset()) -> None:
    """InputError naming ``where`` and ``what`` if ``options`` are not all fields of the dataclass
    ``cls`` (but ``hidden`` ones)."""
    fields = {f.name for f in dataclasses.fields(cls)} - set(hidden)
    unknown = sorted(options - fields)
    if unknown:
        raise InputError(f"{where}: unknown option(s) {unknown} of {what}; known: {sorted(fields)}")


def construct(cls: type, table: dict[str, Any], where: str) -> Any:
    """``cls(**table)``; its InputError or TypeError as an InputError naming ``where``."""
    try:
        return cls(**table)
    except (InputError, TypeError) as error:
        raise InputError(f"{where}: {error}") from None


class DeviceTypes:
    """Config classes registered under a type name, each with its implementation ("module:Class").

    Parameters
    ----------
    kind : what the devices are, in errors ("robot", "camera")
    """

    def __init__(self, kind: str) -> None:
        self.kind = kind
        self._types: dict[str, tuple[type, str]] = {}      # type name -> (config class, "module:Class")

    def register(self, name: str, implementation: str) -> Callable[[type], type]:
        """A class decorator: the config class is type ``name``, run by ``implementation``."""
        def decorate(cls: type) -> type:
            self._types[name] = (cls, implementation)
            return cls
        return decorate

    def names(self) -> list[str]:
        return sorted(self._types)

    def name_of(self, config: Any) -> str:
        """The registered type name of ``config``; InputError if its class is not registered."""
        for name, (cls, _) in self._types.items():
            if type(config) is cls:
                return name
        raise InputError(f"{type(config).__name__} is no registered {self.kind} type; known: {self.names()}")

    def config_class(self, name: str, options: set[str], where: str, hidden: set[str] = frozenset()) -> type:
        """The config class of type ``name``, after checking that ``options`` are its fields (but
        ``hidden`` ones); InputError naming ``where`` for an unknown type or option."""
        if name not in self._types:
            raise InputError(f"{where}: {self.kind} type {name!r} is unknown; known: {self.names()}")
        cls = self._types[name][0]
        check_options(cls, options, where, f"{self.kind} type {name!r}", hidden)
        return cls

    def make(self, config: Any) -> Any:
        """The device of ``config``'s type; its module is imported here, not before."""
        module, _, cls = self._types[self.name_of(config)][1].partition(":")
        return getattr(importlib.import_module(module), cls)(config)
