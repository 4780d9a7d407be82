"""Best-effort line numbers for field paths: ``parts[1].magnets[0].polarity`` -> the line of that key.

tomllib reports lines only for syntax errors, so the loader scans the text once: it follows ``[table]`` and
``[[array]]`` headers (counting array items per parent), ``key = value`` lines and dotted keys, and skips
multi-line arrays and strings. A key inside an inline table is located at the line of the inline table. A
whole array of tables (``parts``, for a check across all parts) is located at its first ``[[parts]]``. When
the exact key is not in the file (a missing field), the line of the deepest enclosing table is returned.
"""

from __future__ import annotations

import re

_Token = tuple[str, int | None]
_HEADER_ARRAY = re.compile(r"^\[\[\s*([A-Za-z0-9_\-\.\s\"']+?)\s*\]\]\s*(#.*)?$")
_HEADER_TABLE = re.compile(r"^\[\s*([A-Za-z0-9_\-\.\s\"']+?)\s*\]\s*(#.*)?$")
_KEY = re.compile(r"^([A-Za-z0-9_\-\.\s\"']+?)\s*=(.*)$")
_PATH_PART = re.compile(r"([^.\[\]]+)((?:\[\d+\])*)")


def _path_tokens(path: str) -> list[_Token]:
    tokens: list[_Token] = []
    for name, indices in _PATH_PART.findall(path):
        numbers = re.findall(r"\d+", indices)
        tokens.append((name, int(numbers[0]) if numbers else None))
    return tokens


def _names(dotted: str) -> list[str]:
    return [name.strip().strip("\"'") for name in dotted.split(".")]


def _under(current: list[_Token], names: list[str]) -> list[_Token]:
    """Tokens for ``names`` read as a path from the root, reusing array indices of the current table."""
    out: list[_Token] = []
    for i, name in enumerate(names):
        out.append(current[i] if i < len(current) and current[i][0] == name else (name, None))
    return out


def _open_brackets(value: str) -> int:
    value = re.sub(r"\"(?:[^\"\\]|\\.)*\"|'[^']*'", "", value).split("#", 1)[0]
    return value.count("[") + value.count("{") - value.count("]") - value.count("}")


def _within(tokens: list[_Token], target: list[_Token]) -> bool:
    """Whether ``tokens`` (a place in the file) is ``target`` or encloses it; a target token without an index
    (a whole array of tables) is matched by the array's first item."""
    if len(tokens) > len(target):
        return False
    return all(
        have == want or (want[1] is None and have == (want[0], 0))
        for have, want in zip(tokens, target, strict=False)
    )


def find_line(text: str, path: str) -> int | None:
    """The 1-based line of ``path`` in TOML ``text`` (or of its deepest enclosing table), else ``None``."""
    target = _path_tokens(path)
    if not target:
        return None
    best: tuple[int, int] | None = None  # (matched length, line)
    current: list[_Token] = []
    counters: dict[tuple, int] = {}
    depth, in_string = 0, None
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if in_string is not None:
            if line.count(in_string) % 2 == 1:
                in_string = None
            continue
        if depth > 0:
            depth += _open_brackets(line)
            continue
        if not line or line.startswith("#"):
            continue
        if match := _HEADER_ARRAY.match(line):
            names = _names(match.group(1))
            parent = _under(current, names[:-1])
            key = (tuple(parent), names[-1])
            counters[key] = counters.get(key, -1) + 1
            tokens = current = [*parent, (names[-1], counters[key])]
        elif match := _HEADER_TABLE.match(line):
            names = _names(match.group(1))
            tokens = current = _under(current, names)
        elif match := _KEY.match(line):
            tokens = [*current, *((name, None) for name in _names(match.group(1)))]
            value = match.group(2).strip()
            for quote in ('"""', "'''"):
                if value.startswith(quote) and value.count(quote) == 1:
                    in_string = quote
            depth = _open_brackets(value) if in_string is None else 0
        else:
            continue
        if _within(tokens, target):
            if len(tokens) == len(target):
                return number
            if best is None or len(tokens) > best[0]:
                best = (len(tokens), number)
    return None if best is None else best[1]
