"""What the steady theory needs of a material, a feed and a scene: the protocols it defines itself.

The theory sits below the scene (docs/architecture.md), so it names no class of
:mod:`heaptransient.config`. It states instead what it reads, as
:class:`typing.Protocol` s; the frozen dataclasses ``Material``, ``Feed`` and
``Scene`` of :mod:`heaptransient.config.scene` satisfy them structurally (mypy
checks that where the scene hands itself to the theory), and so does any other
object with these attributes (a test's stand-in, a future scene type).

Members are read-only properties: a frozen dataclass's fields cannot be assigned,
and the theory never assigns them.
"""

from __future__ import annotations

from typing import Protocol


class Material(Protocol):
    """The grains and walls: the μ(I) law (μs, μ2, I0), wall friction μw, solid fraction φ; d and ρs for SI output."""

    @property
    def mu_s(self) -> float: ...

    @property
    def mu_2(self) -> float: ...

    @property
    def i0(self) -> float: ...

    @property
    def mu_w(self) -> float: ...

    @property
    def phi(self) -> float: ...

    @property
    def d_mm(self) -> float: ...

    @property
    def rho_s(self) -> float: ...


class Feed(Protocol):
    """A feed schedule's description (:meth:`heaptransient.theory.feed.FeedSchedule.from_feed` reads it).

    ``kind`` is one of ``constant``, ``step``, ``ramp``, ``table``; a step or a ramp has
    ``flux_to``, a table ``times`` and ``values`` (the scene checks that, the theory relies on it).
    """

    @property
    def flux(self) -> float: ...

    @property
    def kind(self) -> str | None: ...

    @property
    def flux_to(self) -> float | None: ...

    @property
    def time(self) -> float: ...

    @property
    def duration(self) -> float: ...

    @property
    def times(self) -> tuple[float, ...] | str | None: ...

    @property
    def values(self) -> tuple[float, ...] | str | None: ...

    @property
    def incline(self) -> float | None:
        """θ_b in degrees of a rough incline; None for a heap with an end plate."""
        ...


class FedScene(Protocol):
    """A scene with a feed, as :func:`heaptransient.theory.fed_steady.fed_steady_state` reads it."""

    @property
    def feed(self) -> Feed | None: ...

    @property
    def width(self) -> float | None: ...

    @property
    def material(self) -> Material: ...
