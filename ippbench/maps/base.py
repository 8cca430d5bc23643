"""Shared behaviour of look-ahead views."""

from __future__ import annotations


class ViewOfBelief:
    """Mixin for look-ahead views: a view is valid only for the belief state it was made
    from. Subclasses set ``self.base`` (the live belief) and ``self.base_version``."""

    base: object
    base_version: int

    def _root(self):
        return self.base

    def _check(self) -> None:
        if self.base.version != self.base_version:
            raise RuntimeError("look-ahead view used after its belief was updated; "
                               "simulate again from the updated belief")
