"""The loop every protocol's trial runs: step the stage under an observer, announcing each phase."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

from recorder.scene import Stage


class Observer(Protocol):
    """What watches an episode: told of every phase and called after every physics step."""

    def event(self, episode: Any, phase: str) -> None: ...

    def stepped(self, episode: Any) -> None: ...


class Episode:
    """A stage stepped under an observer; each protocol's trial subclasses it with its own action."""

    stage: Stage
    phase: str

    def _enter(self, phase: str, observer: Observer) -> None:
        self.phase = phase
        observer.event(self, phase)

    def _steps(self, count: int, observer: Observer) -> None:
        for _ in range(count):
            self.stage.step()
            observer.stepped(self)

    def _until(self, done: Callable[[], bool], observer: Observer) -> None:
        while not done():
            self._steps(1, observer)
