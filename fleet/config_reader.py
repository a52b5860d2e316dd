"""Typed, line-aware access to a parsed TOML file, for one-line errors that name the
file, the line and the key (tomllib itself reports no positions for valid files)."""

from __future__ import annotations

import difflib
import re
from pathlib import Path
from typing import Any, Literal, overload


class ConfigError(ValueError):
    """A fleet file that cannot be used, with the file and line that say why."""


# Line numbers: tomllib reports none for valid files, so map (table, index, key) -> line
# by scanning the text; hand-written files use one key per line, which is what we cover.

_HEADER = re.compile(r"^\s*(\[\[?)\s*([A-Za-z0-9_.\- ]+?)\s*\]\]?\s*(#.*)?$")
_KEY = re.compile(r"^\s*([A-Za-z0-9_\-]+)\s*=")


class TomlLines:
    def __init__(self, text: str) -> None:
        self.where: dict[tuple[str, int, str], int] = {}
        self.tables: dict[tuple[str, int], int] = {}
        table, index = "", 0
        counts: dict[str, int] = {}
        for lineno, line in enumerate(text.splitlines(), start=1):
            h = _HEADER.match(line)
            if h:
                table = h.group(2).strip()
                if h.group(1) == "[[":
                    index = counts.get(table, 0)
                    counts[table] = index + 1
                else:
                    # [vehicles.camera] belongs to the latest [[vehicles]] entry
                    parent = table.rsplit(".", 1)[0] if "." in table else ""
                    index = counts[parent] - 1 if parent in counts else 0
                self.tables.setdefault((table, index), lineno)
                continue
            k = _KEY.match(line)
            if k:
                self.where.setdefault((table, index, k.group(1)), lineno)

    def line(self, table: str, index: int, key: str | None = None) -> int | None:
        if key is not None and (table, index, key) in self.where:
            return self.where[(table, index, key)]
        return self.tables.get((table, index))


class TableReader:
    """Typed access to one TOML table with errors that name file, line and key."""

    def __init__(self, path: Path, lines: TomlLines, table: str, index: int, data: dict[str, Any],
                 label: str) -> None:
        self.path, self.lines, self.table, self.index = path, lines, table, index
        self.data, self.label = data, label
        self.used: set[str] = set()

    def fail(self, key: str | None, message: str) -> ConfigError:
        line = self.lines.line(self.table, self.index, key)
        where = f"{self.path}:{line}" if line else str(self.path)
        what = f"{self.label}.{key}" if key else self.label
        return ConfigError(f"{where}: {what}: {message}")

    def raw(self, key: str, required: bool) -> Any:
        self.used.add(key)
        if key not in self.data:
            if required:
                typo = difflib.get_close_matches(key, [k for k in self.data if k not in self.used],
                                                 n=1)
                if typo:
                    raise self.fail(typo[0], f"unknown key; did you mean {key!r}?")
                raise self.fail(None, f"missing required key {key!r}")
            return None
        return self.data[key]

    # The overloads say what the checker cannot see: with a default, or required (a
    # missing key raises), the value is never None.
    @overload
    def number(self, key: str, *, default: float, required: bool = False,
               minimum: float | None = None, maximum: float | None = None,
               exclusive_minimum: bool = False) -> float: ...
    @overload
    def number(self, key: str, *, default: None = None, required: Literal[True],
               minimum: float | None = None, maximum: float | None = None,
               exclusive_minimum: bool = False) -> float: ...
    @overload
    def number(self, key: str, *, default: float | None = None, required: bool = False,
               minimum: float | None = None, maximum: float | None = None,
               exclusive_minimum: bool = False) -> float | None: ...
    def number(self, key: str, *, default: float | None = None, required: bool = False,
               minimum: float | None = None, maximum: float | None = None,
               exclusive_minimum: bool = False) -> float | None:
        value = self.raw(key, required)
        if value is None:
            return default
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.fail(key, f"expected a number, got {value!r}")
        value = float(value)
        if minimum is not None and (value < minimum or (exclusive_minimum and value == minimum)):
            rel = ">" if exclusive_minimum else ">="
            raise self.fail(key, f"must be {rel} {minimum:g}, got {value:g}")
        if maximum is not None and value > maximum:
            raise self.fail(key, f"must be <= {maximum:g}, got {value:g}")
        return value

    @overload
    def integer(self, key: str, *, default: int, required: bool = False,
                minimum: int | None = None, maximum: int | None = None) -> int: ...
    @overload
    def integer(self, key: str, *, default: None = None, required: Literal[True],
                minimum: int | None = None, maximum: int | None = None) -> int: ...
    @overload
    def integer(self, key: str, *, default: int | None = None, required: bool = False,
                minimum: int | None = None, maximum: int | None = None) -> int | None: ...
    def integer(self, key: str, *, default: int | None = None, required: bool = False,
                minimum: int | None = None, maximum: int | None = None) -> int | None:
        value = self.raw(key, required)
        if value is None:
            return default
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(key, f"expected a whole number, got {value!r}")
        if minimum is not None and value < minimum:
            raise self.fail(key, f"must be >= {minimum}, got {value}")
        if maximum is not None and value > maximum:
            raise self.fail(key, f"must be <= {maximum}, got {value}")
        return value

    @overload
    def string(self, key: str, *, default: str, required: bool = False,
               choices: tuple[str, ...] | None = None) -> str: ...
    @overload
    def string(self, key: str, *, default: None = None, required: Literal[True],
               choices: tuple[str, ...] | None = None) -> str: ...
    @overload
    def string(self, key: str, *, default: str | None = None, required: bool = False,
               choices: tuple[str, ...] | None = None) -> str | None: ...
    def string(self, key: str, *, default: str | None = None, required: bool = False,
               choices: tuple[str, ...] | None = None) -> str | None:
        value = self.raw(key, required)
        if value is None:
            return default
        if not isinstance(value, str) or not value.strip():
            raise self.fail(key, f"expected a non-empty string, got {value!r}")
        if choices is not None and value not in choices:
            raise self.fail(key, f"must be one of {', '.join(map(repr, choices))}, got {value!r}")
        return value

    def file(self, key: str, *, required: bool = False, value: Any = None) -> Path | None:
        raw = value if value is not None else self.raw(key, required)
        if raw is None:
            return None
        if not isinstance(raw, str) or not raw.strip():
            raise self.fail(key, f"expected a file path, got {raw!r}")
        path = Path(raw).expanduser()
        if not path.is_absolute():
            path = self.path.parent / path
        if not path.is_file():
            raise self.fail(key, f"file not found: {path}; check the path (relative paths are "
                                 f"taken from the fleet file's folder)")
        return path

    def check_unknown(self) -> None:
        for key in self.data:
            if key not in self.used:
                close = difflib.get_close_matches(key, sorted(self.used), n=1)
                hint = f"; did you mean {close[0]!r}?" if close else ""
                raise self.fail(key, f"unknown key{hint}")
