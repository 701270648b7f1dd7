"""Stopping a run in a test as SIGTERM does: a stop is requested right after the n-th call of a method."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import pytest

from heaptransient.tools import interrupt


@contextmanager
def stop_after(target: type, method: str, calls: int) -> Iterator[None]:
    """Within the block, ``target.method`` requests a stop (:data:`heaptransient.tools.interrupt.requested`) after its ``calls``-th call."""
    original, count = getattr(target, method), [0]

    def counted(self, *args, **kwargs):
        result = original(self, *args, **kwargs)
        count[0] += 1
        if count[0] == calls:
            interrupt.requested = True
        return result

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(target, method, counted)
        yield
