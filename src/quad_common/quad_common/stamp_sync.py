"""
Match inputs by stamp: a consumer acts on the inputs that carry the stamp it needs.

Nothing here depends on arrival order or on "whatever arrived last": each input is stored
under its stamp (integer ns of sim time), and :meth:`StampedInputs.complete` says when every
named input of one stamp is present.
"""

from __future__ import annotations

from typing import Any, Iterable


class StampedInputs:
    """Messages of several named inputs, indexed by stamp."""

    def __init__(self, names: Iterable[str]) -> None:
        self._by_name: dict[str, dict[int, Any]] = {name: {} for name in names}

    def put(self, name: str, stamp_ns: int, value: Any) -> None:
        self._by_name[name][stamp_ns] = value

    def get(self, name: str, stamp_ns: int) -> Any:
        return self._by_name[name][stamp_ns]

    def has(self, name: str, stamp_ns: int) -> bool:
        return stamp_ns in self._by_name[name]

    def complete(self, stamp_ns: int, names: Iterable[str] | None = None) -> bool:
        """Whether every input in ``names`` (default: all) holds a message stamped ``stamp_ns``."""
        wanted = self._by_name if names is None else names
        return all(stamp_ns in self._by_name[name] for name in wanted)

    def stamps(self, name: str) -> list[int]:
        """Return the stamps held for ``name``, oldest first."""
        return sorted(self._by_name[name])

    def drop_through(self, stamp_ns: int, names: Iterable[str] | None = None) -> None:
        """Forget every message stamped ``stamp_ns`` or earlier."""
        for name in (self._by_name if names is None else names):
            table = self._by_name[name]
            for stamp in [s for s in table if s <= stamp_ns]:
                del table[stamp]
