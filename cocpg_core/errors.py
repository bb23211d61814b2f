"""
The package's one base exception: every error cocpg raises on purpose is a :class:`CocpgError`.

So a caller (a lab's own script, the command line) catches the package's refusals in one
``except`` and lets everything else through.  Each kind also derives from the built-in
exception its callers expect (``ValueError`` for a bad value or file, ``RuntimeError`` for
a thread that did not answer), and keeps its cause chained (``raise ... from e``).
"""


class CocpgError(Exception):
    """An error the package raises on purpose; its message says what is wrong."""
