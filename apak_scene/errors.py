"""The one error type a user sees: a bad input, named by file, prim and attribute."""

from __future__ import annotations


class SceneError(Exception):
    """A bad input. `str()` gives the one line the CLI prints: file: prim: attribute: message."""

    def __init__(self, message: str, file: str = "", prim: str = "", attribute: str = ""):
        self.message = message
        self.file = file
        self.prim = prim
        self.attribute = attribute
        super().__init__(str(self))

    def __str__(self) -> str:
        parts = [p for p in (self.file, self.prim, self.attribute) if p]
        return ": ".join(parts + [self.message])

    def with_file(self, file: str) -> SceneError:
        """The same error, naming the file when the raiser did not know it."""
        return SceneError(self.message, self.file or file, self.prim, self.attribute)
