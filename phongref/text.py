"""Showing user-given text (file names, keys, descriptions) safely on one line.

A name may hold a newline, a terminal escape sequence or a bidi override
(U+202E, which reverses what follows on screen). phongref promises one line
per error and never lets a name rewrite the terminal, so every such string is
passed through :func:`printable` before it is shown.
"""

from __future__ import annotations

__all__ = ["printable"]

_SHORT = {"\n": "\\n", "\r": "\\r", "\t": "\\t"}


def _escape(ch: str) -> str:
    if ch in _SHORT:
        return _SHORT[ch]
    code = ord(ch)
    if code < 0x100:
        return f"\\x{code:02x}"
    if code < 0x10000:
        return f"\\u{code:04x}"
    return f"\\U{code:08x}"


def printable(text: object) -> str:
    """``text`` with every non-printable or format character escaped.

    Control characters, line and paragraph separators, format characters
    (bidi overrides, zero-width joiners) and unassigned code points become
    Python-style escapes (``\\n``, ``\\x1b``, ``\\u202e``); everything else,
    the space and non-ASCII letters included, is kept. The result is one
    printable line, and ``printable(printable(s)) == printable(s)``.

    Examples
    --------
    >>> printable("a\\nb")
    'a\\\\nb'
    >>> printable("évil\\u202etxt.toml")
    'évil\\\\u202etxt.toml'
    """
    text = str(text)
    if text.isprintable():  # the common case, at C speed
        return text
    return "".join(ch if ch.isprintable() else _escape(ch) for ch in text)
