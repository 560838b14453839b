"""Rule text -> AST: reading the file, the lark LALR parser of ``grammar.lark``, and its errors.

``parse_text`` and ``parse_file`` are the only entry points.  Every problem with the text itself
(bytes that are not UTF-8, NUL bytes, a tab in the indentation, a token where it does not belong,
nesting deeper than the rest of the pipeline can take) raises :class:`DslSyntaxError` naming the
file, with line and column where the text has lines.  Names, units and types are not judged here:
that is ``ruledsl.lang.check.checker``'s job, so that all of its findings can be reported at once.

The lark parser is built once per process on first use (not with ``cache=True``).  The tree it
returns becomes AST nodes in :mod:`ruledsl.lang.tree`; the wording of unexpected tokens lives in
:mod:`ruledsl.lang.parse_errors`.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import ClassVar

from lark import Lark, Token, Tree
from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken
from lark.indenter import DedentError, Indenter

from ..errors import DslSyntaxError, Span
from . import ast
from .parse_errors import describe_unexpected_token
from .tree import EXPR_RULES, KEYWORDS, TreeBuilder

__all__ = [
    "KEYWORDS", "MAX_BYTES", "MAX_DEPTH", "MAX_LINE", "build_parser", "get_parser", "parse_bytes", "parse_file",
    "parse_text", "printable_path", "read_file",
]

GRAMMAR_PATH = Path(__file__).with_name("grammar.lark")
MAX_DEPTH = 64  # nesting of expressions; deeper trees would overflow later recursive stages
MAX_LINE = 10_000  # characters in one line
MAX_BYTES = 1_000_000  # size of a rule file (the shipped ruleset has 25 kB; lark takes ~10 s per MB)

class _TabInIndent(Exception):
    def __init__(self, line: int, column: int):
        super().__init__("tab in indentation")
        self.line = line
        self.column = column


class _DslIndenter(Indenter):
    """lark's Indenter, refusing tabs and tolerant of a stray ')' (the parser reports it)."""

    NL_type = "_NL"
    OPEN_PAREN_types: ClassVar[list[str]] = ["LPAR"]
    CLOSE_PAREN_types: ClassVar[list[str]] = ["RPAR"]
    INDENT_type = "_INDENT"
    DEDENT_type = "_DEDENT"
    tab_len = 8

    def handle_NL(self, token: Token):
        if self.paren_level > 0:
            return
        indent_str = token.rsplit("\n", 1)[1]
        if "\t" in indent_str:
            line = (token.line or 1) + token.count("\n")
            raise _TabInIndent(line, indent_str.index("\t") + 1)
        yield from super().handle_NL(token)

    def _process(self, stream):
        token = None
        for token in stream:
            if token.type == self.NL_type:
                yield from self.handle_NL(token)
            else:
                yield token
            if token.type in self.OPEN_PAREN_types:
                self.paren_level += 1
            elif token.type in self.CLOSE_PAREN_types:
                self.paren_level = max(0, self.paren_level - 1)
        while len(self.indent_level) > 1:
            self.indent_level.pop()
            if token is not None:
                yield Token.new_borrow_pos(self.DEDENT_type, "", token)
            else:
                yield Token(self.DEDENT_type, "", 0, 1, 1, 1, 1, 0)


def build_parser(*, strict: bool = False) -> Lark:
    """A new LALR parser of the language.

    ``strict=True`` makes lark refuse shift/reduce conflicts and check every pair of terminals for
    regex collisions (with interegular); a test builds it so.  The everyday parser skips the
    collision scan, which costs ~0.15 s of ``ruledsl check``'s start-up and can only find what the
    strict test already rules out: lark runs it whenever interegular is importable, so it is
    switched off around the build.
    """
    import lark.lexer as lark_lexer

    saved = lark_lexer.has_interegular
    if not strict:
        lark_lexer.has_interegular = False
    try:
        return Lark(
            GRAMMAR_PATH.read_text(encoding="utf-8"),
            parser="lalr",
            lexer="contextual",
            postlex=_DslIndenter(),
            propagate_positions=True,
            maybe_placeholders=False,
            strict=strict,
        )
    finally:
        lark_lexer.has_interegular = saved


_PARSER: Lark | None = None


def get_parser() -> Lark:
    """The process-wide parser, built on first use."""
    global _PARSER
    if _PARSER is None:
        _PARSER = build_parser()
    return _PARSER


# ------------------------------------------------------------------------------------ entry points
def parse_file(path) -> ast.Ruleset:
    """Read ``path`` as bytes and parse it; every failure is a DslSyntaxError naming the file."""
    data, name = read_file(path)
    return parse_bytes(data, name)


def read_file(path) -> tuple[bytes, str]:
    """``(bytes, printable name)`` of the rule file ``path``, as :func:`parse_file` reads it; a file
    that cannot be read is a DslSyntaxError naming it."""
    raw = os.fspath(path)
    if isinstance(raw, bytes):
        raw = os.fsdecode(raw)
    name = printable_path(raw)
    where = Span(file=name)
    try:
        p = Path(raw)
        if p.is_dir():
            raise DslSyntaxError("is a directory, not a rule file", where)
        if p.exists() and not p.is_file():
            raise DslSyntaxError("is not a regular file (a device, pipe or socket)", where)
        cap = 16 * MAX_BYTES  # too large even to look at; smaller ones get a located message
        with p.open("rb") as fh:
            data = fh.read(cap + 1)
        if len(data) > cap:
            raise DslSyntaxError(f"file too large (over {cap} bytes; a rule file may have at most {MAX_BYTES})",
                                 where)
    except FileNotFoundError:
        raise DslSyntaxError("no such file", where) from None
    except IsADirectoryError:
        raise DslSyntaxError("is a directory, not a rule file", where) from None
    except PermissionError:
        raise DslSyntaxError("permission denied", where) from None
    except OSError as exc:
        raise DslSyntaxError(f"cannot read the file: {exc.strerror or exc}", where) from None
    return data, name


def printable_path(path: str) -> str:
    """``path`` as text any terminal can print: undecodable bytes of a file name become U+FFFD."""
    return path.encode("utf-8", "surrogateescape").decode("utf-8", "replace")


def parse_bytes(data: bytes, file: str = "<input>") -> ast.Ruleset:
    """Decode UTF-8 (an optional BOM is dropped) and parse; bad bytes are reported with line:col."""
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line, col = _byte_position(data, exc.start)
        src = data.split(b"\n")[line - 1].decode("utf-8", "replace")
        raise DslSyntaxError(
            f"not UTF-8 text: byte 0x{data[exc.start]:02x} cannot be decoded (is this a binary file?)",
            Span(file, line, col, line, col + 1, src),
        ) from None
    return parse_text(text, file)


def parse_text(text: str, file: str = "<input>") -> ast.Ruleset:
    """Parse rule text into an :class:`ast.Ruleset` whose nodes all carry spans in ``file``."""
    if not isinstance(text, str):
        raise DslSyntaxError(f"rule text must be str, not {type(text).__name__}", Span(file=file))
    text = text.replace("\r\n", "\n")
    lines = text.split("\n")
    _precheck(text, lines, file)
    src = text if text.endswith("\n") else text + "\n"
    try:
        tree = get_parser().parse(src)
    except _TabInIndent as exc:
        raise DslSyntaxError(
            "tab in indentation: indent with spaces", _span_at(file, lines, exc.line, exc.column)
        ) from None
    except DedentError:
        raise DslSyntaxError("unindent does not match any outer indentation level", _dedent_span(file, lines)) from None
    except UnexpectedInput as exc:
        raise _convert_lark_error(exc, file, lines) from None
    except RecursionError:  # pragma: no cover - the parser is iterative; kept as a last guard
        raise DslSyntaxError("the text is nested too deeply", Span(file=file)) from None
    _check_depth(tree, file, lines)
    try:
        return TreeBuilder(file, text, lines).ruleset(tree)
    except RecursionError:  # pragma: no cover - _check_depth bounds the recursion
        raise DslSyntaxError("the text is nested too deeply", Span(file=file)) from None


# ------------------------------------------------------------------------------------ pre-checks
def _span_at(file: str, lines: list[str], line: int, column: int, width: int = 1) -> Span:
    src = lines[line - 1] if 0 < line <= len(lines) else None
    return Span(file, line, column, line, column + width, src)


def _byte_position(data: bytes, offset: int) -> tuple[int, int]:
    line = data.count(b"\n", 0, offset) + 1
    start = data.rfind(b"\n", 0, offset) + 1
    col = len(data[start:offset].decode("utf-8", "replace")) + 1
    return line, col


def _precheck(text: str, lines: list[str], file: str) -> None:
    """Refuse text no rule file can be, before lark sees it (and with better words)."""
    if "\x00" in text:
        off = text.index("\x00")
        line = text.count("\n", 0, off) + 1
        col = off - (text.rfind("\n", 0, off) + 1) + 1
        raise DslSyntaxError("NUL byte in the text (is this a binary file?)", _span_at(file, lines, line, col))
    if not text.strip():
        raise DslSyntaxError("empty file: a rule file starts with 'ruleset \"NAME\"'", Span(file=file))
    for i, ln in enumerate(lines, 1):
        if len(ln) > MAX_LINE:
            raise DslSyntaxError(
                f"line too long ({len(ln)} characters; at most {MAX_LINE})", _span_at(file, lines, i, MAX_LINE + 1)
            )
    if len(text) > MAX_BYTES:
        raise DslSyntaxError(f"file too large ({len(text)} characters; a rule file may have at most {MAX_BYTES})",
                             Span(file=file))


def _dedent_span(file: str, lines: list[str]) -> Span:
    # lark does not say where; the first line whose indentation matches no open block is the culprit.
    stack = [0]
    for i, ln in enumerate(lines, 1):
        body = ln.split("#", 1)[0]
        if not body.strip():
            continue
        ind = len(ln) - len(ln.lstrip(" "))
        if ind > stack[-1]:
            stack.append(ind)
            continue
        while ind < stack[-1]:
            stack.pop()
        if ind != stack[-1]:
            return _span_at(file, lines, i, ind + 1)
    return Span(file=file)


def _convert_lark_error(exc: UnexpectedInput, file: str, lines: list[str]) -> DslSyntaxError:
    if isinstance(exc, UnexpectedCharacters):
        line, col = exc.line, exc.column
        ch = exc.char
        text = lines[line - 1] if 0 < line <= len(lines) else ""
        if ch == "\t":
            msg = "tab character: use spaces"
        elif ch == '"':
            msg = "unterminated string: a string must end with '\"' on the same line"
        elif ch == "\r":
            msg = "carriage return without a newline"
        elif not ch.isprintable() or ch.isspace():
            msg = f"unexpected control character {ch!r}"
        else:
            msg = f"unexpected character {ch!r}"
            if ch == "=" and text[col - 2 : col - 1] in "<>!=":
                msg = "unexpected '='"
        return DslSyntaxError(msg, _span_at(file, lines, line, col))
    if isinstance(exc, UnexpectedToken):
        msg, line, col, width = describe_unexpected_token(exc, lines)
        if line is None:
            line = _last_line(lines)
            col = len(lines[line - 1]) + 1 if lines else 1
        return DslSyntaxError(msg, _span_at(file, lines, line, col, width))
    if isinstance(exc, UnexpectedEOF):
        line = _last_line(lines)
        return DslSyntaxError("unexpected end of file", _span_at(file, lines, line, len(lines[line - 1]) + 1))
    return DslSyntaxError(str(exc).splitlines()[0], Span(file=file))  # pragma: no cover


def _last_line(lines: list[str]) -> int:
    for i in range(len(lines), 0, -1):
        if lines[i - 1].strip():
            return i
    return 1


def _check_depth(tree: Tree, file: str, lines: list[str]) -> None:
    """Refuse trees deeper than MAX_DEPTH (plus the statement levels), without recursing."""
    limit = MAX_DEPTH + 4
    stack: list[tuple[Tree, int, Tree | None]] = [(tree, 0, None)]
    while stack:
        node, depth, root = stack.pop()
        if root is None and node.data in EXPR_RULES:
            root = node  # report at the start of the outermost expression, where the nesting begins
        if depth > limit:
            meta = (root or node).meta
            line = getattr(meta, "line", None) or 1
            col = getattr(meta, "column", None) or 1
            raise DslSyntaxError(
                f"expression nested too deeply (more than {MAX_DEPTH} levels); split it with 'let'",
                _span_at(file, lines, line, col),
            )
        for child in node.children:
            if isinstance(child, Tree):
                stack.append((child, depth + 1, root))
