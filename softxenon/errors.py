"""User-facing errors.

Every mistake a user can make (a broken OBJ, a bad scene file, a missing texture, a bad
command-line value) raises a subclass of :class:`SoftxenonError`.  The CLI prints its
message as one line on stderr and exits with status 2; anything else is a bug.
"""


class SoftxenonError(Exception):
    """A user error: the message is shown as-is, without a traceback."""


class ObjError(SoftxenonError):
    """A Wavefront OBJ or MTL file that cannot be read.  Message: ``path:line: reason``."""

    def __init__(self, path, line, reason):
        self.path = str(path)
        self.line = line
        self.reason = reason
        where = f"{self.path}:{line}" if line is not None else self.path
        super().__init__(f"{where}: {reason}")


class TextureError(SoftxenonError):
    """An image file that cannot be used as a texture.  Message: ``path: reason``."""


class SceneError(SoftxenonError):
    """A scene file with a wrong or missing key.  Message: ``path: [table.key] reason``."""


class RenderError(SoftxenonError):
    """Render settings that cannot produce an image (size, camera, ...)."""
