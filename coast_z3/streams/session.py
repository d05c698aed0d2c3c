"""A planning session: Python values interned as PDDL objects, and the session's RNG.

No global registry: two sessions never share objects, so two problems in one process (or a
benchmark worker solving many) cannot leak values into each other. Values that hash are
interned by value (equal poses are one object); values that do not (numpy arrays) by identity,
with a reference kept so the identity stays valid for the session's life.
"""

from __future__ import annotations

from typing import Any


class Session:
    def __init__(self, seed: int = 0, constant_map: dict[str, Any] | None = None,
                 rng: Any = None) -> None:
        self.seed = seed
        self._rng = rng
        self._by_key: dict[Any, str] = {}
        self._values: dict[str, Any] = {}
        self._kept: list[Any] = []
        self._count = 0
        self._optimistic = 0
        self._named: list[str] = []
        for name, value in (constant_map or {}).items():
            self._named.append(self.intern(value, name=name.lower()))

    @property
    def rng(self):
        """A ``numpy.random.Generator`` seeded from the session's seed, made on first use."""
        if self._rng is None:
            import numpy as np

            self._rng = np.random.default_rng(self.seed)
        return self._rng

    @staticmethod
    def _key(value: Any) -> Any:
        try:
            hash(value)
        except TypeError:
            return ("id", id(value))
        return ("value", type(value).__name__, value)

    def intern(self, value: Any, name: str | None = None) -> str:
        """The PDDL object standing for ``value`` (``v0``, ``v1``, ... unless named)."""
        if isinstance(value, str) and value in self._values and name is None:
            return value  # already an object name (a constant, or an optimistic object)
        key = self._key(value)
        found = self._by_key.get(key)
        if found is not None:
            return found
        if name is None:
            name = f"v{self._count}"
            self._count += 1
        if key[0] == "id":
            self._kept.append(value)
        self._by_key[key] = name
        self._values[name] = value
        return name

    def optimistic(self, label: str = "o") -> str:
        """A fresh optimistic object: a placeholder for a value a stream will produce."""
        self._optimistic += 1
        name = f"#{label}{self._optimistic}"
        self._values[name] = None
        return name

    @staticmethod
    def is_optimistic(name: str) -> bool:
        return name.startswith("#")

    def value(self, name: str) -> Any:
        return self._values[name]

    def objects(self) -> list[str]:
        return list(self._values)

    def named(self) -> list[str]:
        """The objects the user named (``constant_map``): what a constraints file can say."""
        return list(self._named)
