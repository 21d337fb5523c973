"""Method specs: ``NAME`` or ``NAME(key=value, ...)``, on the command line and in the API.

``NAME`` is a built-in preset (``tp-auto-rec``) or a user's class
(``module:Class``, ``path/to/file.py:Class``); the keyword arguments are
Python literals (numbers, strings, ``True`` / ``False`` / ``None``, tuples,
lists, dicts) passed to the estimator's constructor over the preset's own:

    tp-auto-rec
    tp-auto(frame_fit='match', reg=0.001)
    examples/my_method.py:NearestDemo(k=3)

:meth:`MethodSpec.parse` reads one, :func:`split_specs` a comma-separated
list of them (commas inside parentheses belong to the spec). ``str(spec)`` is
the canonical form (keywords sorted, values by ``repr``): the ``method`` of an
episode record and of a sweep's resume key.
"""

from __future__ import annotations

import ast
import re
from dataclasses import dataclass
from typing import Any

from tpinfer import TPInferError

#: A spec's name: a preset name, or ``module:Class`` / ``path/file.py:Class`` (no parentheses).
_NAME = re.compile(r"^\s*([^()\s][^()]*?)\s*(?:\((.*)\))?\s*$", re.S)


class MethodSpecError(TPInferError, ValueError):
    """A method spec is not ``NAME`` or ``NAME(key=value, ...)`` with literal values."""


@dataclass(frozen=True)
class MethodSpec:
    """One method as asked for: a name and the keyword arguments given with it.

    Attributes:
        name: a built-in preset name or a user's ``module:Class`` / ``path/file.py:Class``.
        params: ``((key, value), ...)`` the keyword arguments, sorted by key.
    """

    name: str
    params: tuple[tuple[str, Any], ...] = ()

    @classmethod
    def parse(cls, text: str | MethodSpec) -> MethodSpec:
        """The spec of ``text`` (``NAME`` or ``NAME(key=value, ...)``).

        Raises:
            MethodSpecError: an empty name, positional arguments, a repeated key or a value that is
                not a Python literal; the message shows the form to use.
        """
        if isinstance(text, MethodSpec):
            return text
        m = _NAME.match(str(text))
        if m is None:
            raise MethodSpecError(f"method {text!r}: write NAME or NAME(key=value, ...), e.g. "
                                  "tp-auto(frame_fit='match')")
        name, args = m.group(1).strip(), m.group(2)
        params = () if args is None or not args.strip() else _keywords(args, str(text))
        return cls(name, params)

    @property
    def kwargs(self) -> dict[str, Any]:
        """The keyword arguments as a dict."""
        return dict(self.params)

    @property
    def is_user(self) -> bool:
        """Whether the name is a user's class (``module:Class``), not a preset."""
        return ":" in self.name

    def __str__(self) -> str:
        if not self.params:
            return self.name
        return f"{self.name}({', '.join(f'{k}={v!r}' for k, v in self.params)})"


def _keywords(args: str, text: str) -> tuple[tuple[str, Any], ...]:
    """The sorted ``(key, literal value)`` pairs of a spec's argument list ``args``."""
    try:
        call = ast.parse(f"f({args})", mode="eval").body
    except SyntaxError:
        raise MethodSpecError(f"method {text!r}: its arguments are not key=value pairs; write e.g. "
                              "tp-auto(frame_fit='match', reg=0.001)") from None
    if not isinstance(call, ast.Call) or call.args or any(k.arg is None for k in call.keywords):
        raise MethodSpecError(f"method {text!r}: give every argument by name (key=value), e.g. "
                              "tp-auto(reg=0.001)")
    out: dict[str, Any] = {}
    for kw in call.keywords:
        if kw.arg in out:
            raise MethodSpecError(f"method {text!r}: {kw.arg!r} is given twice")
        try:
            out[kw.arg] = ast.literal_eval(kw.value)
        except ValueError:
            raise MethodSpecError(f"method {text!r}: the value of {kw.arg!r} must be a Python literal (a number, "
                                  "a quoted string, True/False/None, a tuple, list or dict of them)") from None
    return tuple(sorted(out.items()))


def split_specs(text: str) -> list[str]:
    """``"tp-auto(reg=1e-3, frame_fit='match'),promp"`` -> the two specs (commas at the top level only).

    Raises:
        MethodSpecError: unbalanced parentheses, brackets or quotes.
    """
    out, depth, quote, cur = [], 0, None, []
    for ch in str(text):
        if quote:
            quote = None if ch == quote else quote
        elif ch in "'\"":
            quote = ch
        elif ch in "([{":
            depth += 1
        elif ch in ")]}":
            depth -= 1
            if depth < 0:
                break
        elif ch == "," and depth == 0:
            out.append("".join(cur).strip())
            cur = []
            continue
        cur.append(ch)
    if depth != 0 or quote:
        raise MethodSpecError(f"methods {text!r}: unbalanced parentheses or quotes; write e.g. "
                              "tp-auto(reg=0.001),promp")
    out.append("".join(cur).strip())
    return [s for s in out if s]


__all__ = ["MethodSpec", "MethodSpecError", "split_specs"]
