"""Rule text -> AST: the lark LALR parser of ``grammar.lark`` and the tree builder.

``parse_text`` and ``parse_file`` are the only entry points.  Every problem with the text itself
(bytes that are not UTF-8, NUL bytes, a tab in the indentation, a token where it does not belong,
nesting deeper than the rest of the pipeline can take) raises :class:`DslSyntaxError` naming the
file, with line and column where the text has lines.  Names, units and types are not judged here:
that is ``ruledsl.check``'s job, so that all of its findings can be reported at once.

The lark parser is built once per process on first use (not with ``cache=True``).
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path
from typing import ClassVar

from lark import Lark, Token, Tree
from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken
from lark.indenter import DedentError, Indenter

from . import ast
from .errors import DslSyntaxError, Span
from .parse_errors import describe_unexpected_token
from .units import UnitError, parse_unit

__all__ = [
    "KEYWORDS", "MAX_BYTES", "MAX_DEPTH", "MAX_LINE", "build_parser", "get_parser", "parse_bytes", "parse_file",
    "parse_text", "printable_path",
]

GRAMMAR_PATH = Path(__file__).with_name("grammar.lark")
MAX_DEPTH = 64  # nesting of expressions; deeper trees would overflow later recursive stages
MAX_LINE = 10_000  # characters in one line
MAX_BYTES = 1_000_000  # size of a rule file (the shipped ruleset has 25 kB; lark takes ~10 s per MB)

# The keyword terminals of grammar.lark (a test keeps the two in step).
KEYWORDS = frozenset({
    "ruleset", "allow", "unsensed", "param", "let", "phase", "initial", "final", "rule", "example", "in", "given",
    "for", "expect", "when", "after", "while", "ramp", "and", "or", "not", "true", "false",
})
_NUMBER_PARTS = re.compile(r"((?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?)\s*(.*)")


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
    return parse_bytes(data, name)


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
        return _Builder(file, text, lines).ruleset(tree)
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
        if root is None and node.data in _EXPR_RULES:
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


# ------------------------------------------------------------------------------------ tree -> AST
_CALL_SHAPES = ("step", "step5", "latch")
_EXPR_RULES = {"binary", "unary", "number", "boolean", "name", "phase_ref", "call", "group", "call_args", "point",
               "keyword_arg"}
# Nodes whose span ends on their first line (a block's span is its header line, for the caret).
_STATEMENTS = {"ruleset_decl", "allow", "param", "let", "assign", "transition", "given", "for_clause", "expect",
               "phase", "rule", "example"}


def _unquote(tok: Token) -> str:
    body = tok[1:-1]
    return re.sub(r"\\(.)", r"\1", body)


class _Builder:
    """Turns lark's tree into ast nodes with spans (recursion bounded by _check_depth)."""

    def __init__(self, file: str, text: str, lines: list[str]):
        self.file = file
        self.text = text
        self.lines = lines

    # ---- spans
    def span(self, node) -> Span:
        if isinstance(node, Token):
            line, col, eline, ecol = node.line, node.column, node.end_line, node.end_column
        else:
            m = node.meta
            if getattr(m, "empty", True):
                return Span(file=self.file)
            line, col, eline, ecol = m.line, m.column, m.end_line, m.end_column
            if node.data in _STATEMENTS and eline is not None and line is not None and eline > line:
                # a statement's meta runs up to the next line (its newline token), a block's to its
                # end: end both on their first line
                text = self.lines[line - 1].split("#", 1)[0].rstrip() if 0 < line <= len(self.lines) else ""
                eline, ecol = line, max(col + 1, len(text) + 1)
        src = self.lines[line - 1] if line and 0 < line <= len(self.lines) else None
        return Span(self.file, line, col, eline, ecol, src)

    def error(self, message: str, node) -> DslSyntaxError:
        return DslSyntaxError(message, self.span(node))

    def ident(self, tok: Token) -> str:
        """A name as written; keywords are reserved even where lark's contextual lexer lets them through."""
        if str(tok) in KEYWORDS:
            raise self.error(f"'{tok}' is a reserved word and cannot be used as a name", tok)
        return str(tok)

    @staticmethod
    def trees(node: Tree, data: str | None = None) -> list[Tree]:
        return [c for c in node.children if isinstance(c, Tree) and (data is None or c.data == data)]

    @staticmethod
    def tokens(node: Tree, *types: str) -> list[Token]:
        return [c for c in node.children if isinstance(c, Token) and (not types or c.type in types)]

    # ---- top level
    def ruleset(self, tree: Tree) -> ast.Ruleset:
        items = self.trees(tree)
        if not items:
            raise DslSyntaxError("no statements: a rule file starts with 'ruleset \"NAME\"'", Span(file=self.file))
        first = items[0]
        if first.data != "ruleset_decl":
            raise self.error("a rule file must start with 'ruleset \"NAME\"'", first)
        name = _unquote(self.tokens(first, "STRING")[0])
        allow = False
        params, lets, defaults, phases, examples = [], [], [], [], []
        for item in items[1:]:
            kind = item.data
            if kind == "ruleset_decl":
                raise self.error("a second 'ruleset' line: a file holds one ruleset", item)
            if kind == "allow":
                allow = True
            elif kind == "param":
                params.append(self.param(item))
            elif kind == "let":
                lets.append(self.let(item))
            elif kind == "assign":
                defaults.append(self.assign(item))
            elif kind == "phase":
                phases.append(self.phase(item))
            elif kind == "example":
                examples.append(self.example(item))
        return ast.Ruleset(
            name=name,
            file=self.file,
            source=self.text,
            allow_unsensed=allow,
            params=tuple(params),
            lets=tuple(lets),
            defaults=tuple(defaults),
            phases=tuple(phases),
            examples=tuple(examples),
            span=self.span(first),
        )

    def param(self, tree: Tree) -> ast.Param:
        name = self.tokens(tree, "NAME")[0]
        num = self.number_token(self.tokens(tree, "NUMBER")[0])
        if self.tokens(tree, "MINUS"):
            num = ast.Num(-num.value, num.unit, num.dim, span=num.span)
        return ast.Param(self.ident(name), num, span=self.span(tree))

    def let(self, tree: Tree) -> ast.Let:
        name = self.tokens(tree, "NAME")[0]
        return ast.Let(self.ident(name), self.expr(tree.children[-1]), span=self.span(tree))

    def assign(self, tree: Tree) -> ast.Assign:
        target = tree.children[0]
        op = tree.children[1]
        value = self.expr(tree.children[2])
        when = ramp = None
        for t in self.trees(tree, "while_clause"):
            when = self.expr(t.children[-1])
        for t in self.trees(tree, "ramp_clause"):
            ramp = self.expr(t.children[-1])
        return ast.Assign(
            target=self.ident(target), op=str(op), value=value, when=when, ramp=ramp,
            span=self.span(tree), target_span=self.span(target),
        )

    def phase(self, tree: Tree) -> ast.Phase:
        name = self.tokens(tree, "NAME")[0]
        flags = [str(f.children[0]) for f in self.trees(tree, "phase_flag")]
        for f in self.trees(tree, "phase_flag"):
            if flags.count(str(f.children[0])) > 1:
                raise self.error(f"'{f.children[0]}' written twice", f)
        body, transitions = [], []
        for item in self.trees(tree):
            if item.data == "assign":
                body.append(self.assign(item))
            elif item.data == "let":
                body.append(self.let(item))
            elif item.data == "rule":
                body.append(self.rule(item))
            elif item.data == "transition":
                transitions.append(self.transition(item))
        return ast.Phase(
            name=self.ident(name), body=tuple(body), transitions=tuple(transitions),
            initial="initial" in flags, final="final" in flags, span=self.span(tree),
        )

    def rule(self, tree: Tree) -> ast.Rule:
        name = self.tokens(tree, "NAME")[0]
        body = []
        for item in self.trees(tree):
            body.append(self.assign(item) if item.data == "assign" else self.let(item))
        return ast.Rule(self.ident(name), tuple(body), span=self.span(tree))

    def transition(self, tree: Tree) -> ast.Transition:
        target = self.tokens(tree, "NAME")[0]
        when = after = None
        for t in self.trees(tree, "when_clause"):
            when = self.expr(t.children[-1])
        for t in self.trees(tree, "after_clause"):
            after = self.expr(t.children[-1])
        return ast.Transition(self.ident(target), when, after, span=self.span(tree), target_span=self.span(target))

    def example(self, tree: Tree) -> ast.Example:
        title = _unquote(self.tokens(tree, "STRING")[0])
        phase = self.tokens(tree, "NAME")[0]
        rule = None
        for r in self.trees(tree, "example_rule"):
            rule = self.ident(self.tokens(r, "NAME")[0])
        given, expects = [], []
        duration = None
        for item in self.trees(tree):
            if item.data == "given":
                for b in self.trees(item, "binding"):
                    nm = b.children[0]
                    given.append((self.ident(nm), self.expr(b.children[-1]), self.span(nm)))
            elif item.data == "for_clause":
                if duration is not None:
                    raise self.error("a second 'for' line: an example runs for one duration", item)
                duration = self.expr(item.children[-1])
            elif item.data == "expect":
                expects.append(self.expr(item.children[-1]))
        return ast.Example(
            title=title, phase=self.ident(phase), rule=rule, given=tuple(given), duration=duration,
            expects=tuple(expects), span=self.span(tree),
        )

    # ---- expressions
    def number_token(self, tok: Token) -> ast.Num:
        m = _NUMBER_PARTS.fullmatch(str(tok))
        number, unit = m.group(1), m.group(2).strip() or None
        raw = float(number)
        span = self.span(tok)
        if not math.isfinite(raw):
            raise DslSyntaxError(f"number {number} is too large", span)
        if unit is None:
            return ast.Num(raw, None, (), span=span)
        try:
            scale, dim = parse_unit(unit)
        except UnitError:
            # Left for the checker, which reports it with the other findings (dim None: unknown).
            return ast.Num(raw, unit, None, span=span)
        value = raw * scale
        if not math.isfinite(value):
            raise DslSyntaxError(f"number {tok} is too large", span)
        return ast.Num(value, unit, dim, span=span)

    def expr(self, node) -> ast.Expr:
        if isinstance(node, Token):
            if node.type == "NUMBER":
                return self.number_token(node)
            if node.type == "NAME":
                return ast.Name(self.ident(node), span=self.span(node))
            raise self.error(f"unexpected {node!s}", node)  # pragma: no cover
        kind = node.data
        span = self.span(node)
        if kind == "number":
            return self.number_token(node.children[0])
        if kind == "boolean":
            return ast.Bool(node.children[0].type == "TRUE", span=span)
        if kind == "name":
            return ast.Name(self.ident(node.children[0]), span=span)
        if kind == "phase_ref":
            return ast.Name("phase", span=span)
        if kind == "group":
            return self.expr(node.children[1])
        if kind == "unary":
            op_tok, operand = node.children
            inner = self.expr(operand)
            if op_tok.type == "MINUS":
                if isinstance(inner, ast.Num):
                    return ast.Num(-inner.value, inner.unit, inner.dim, span=span)
                return ast.Unary("-", inner, span=span)
            return ast.Unary("not", inner, span=span)
        if kind == "binary":
            left, op_tok, right = node.children
            return ast.Binary(str(op_tok), self.expr(left), self.expr(right), span=span)
        if kind == "call":
            return self.call(node)
        if kind in ("point", "keyword_arg"):
            what = "'x -> h' points" if kind == "point" else "'name: value' arguments"
            raise self.error(f"{what} may only appear as arguments of step, step5 or latch", node)
        raise self.error(f"unexpected {kind}", node)  # pragma: no cover

    def call(self, node: Tree) -> ast.Expr:
        func = str(node.children[0])
        span = self.span(node)
        args = []
        for a in self.trees(node, "call_args"):
            args = list(a.children)
            args = [c for c in args if not (isinstance(c, Token) and c.type == "COMMA")]
        kinds = [c.data if isinstance(c, Tree) and c.data in ("point", "keyword_arg") else "expr" for c in args]
        if func in ("step", "step5"):
            if kinds != ["expr", "point", "point"]:
                raise DslSyntaxError(f"{func} takes a value and two points: {func}(x, x0 -> h0, x1 -> h1)", span)
            p0, p1 = args[1], args[2]
            return ast.Step(
                func, self.expr(args[0]),
                self.expr(p0.children[0]), self.expr(p0.children[-1]),
                self.expr(p1.children[0]), self.expr(p1.children[-1]),
                span=span,
            )
        if func == "latch":
            if kinds != ["expr", "keyword_arg"] or str(args[1].children[0]) != "until":
                raise DslSyntaxError("latch takes a condition and a reset: latch(SET, until: RESET)", span)
            return ast.Latch(self.expr(args[0]), self.expr(args[1].children[-1]), span=span)
        if ("point" in kinds or "keyword_arg" in kinds) and func in ast.CALLS:
            bad = args[kinds.index("point")] if "point" in kinds else args[kinds.index("keyword_arg")]
            what = "'x -> h' points" if "point" in kinds else "'name: value' arguments"
            raise self.error(f"{what} may only appear as arguments of step, step5 or latch, not of {func}", bad)
        if "point" in kinds or "keyword_arg" in kinds:
            import difflib

            close = difflib.get_close_matches(func, _CALL_SHAPES, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise DslSyntaxError(
                f"unknown function {func!r}{hint}: only step, step5 and latch take 'x -> h' or 'until:' arguments",
                self.span(node.children[0]),
            )
        return ast.Call(func, tuple(self.expr(a) for a in args), span=span)
