"""Infix LTLf syntax -> `Formula`.

Grammar (tightest first): atoms and unary operators `!`/`~`, `X`, `F`, `G`; then `U`, `W`,
`R` (right-associative); then `&`; then `|` (both left-associative); then `->`, `<->`
(right-associative). Parentheses override. Atoms: propositions `[a-z_][a-z0-9_]*`, `true`,
`false` (also `TRUE`/`FALSE`, as the DTL toolbox writes them). Operator letters may run
together (`GF p` = `G F p`). This reads the authors' fully parenthesised files, e.g.
`(~p3 U (p5 & (~p2 U p0)))`.
"""
from __future__ import annotations

import re
from dataclasses import dataclass

from .syntax import BINARY_BY_SYMBOL, UNARY_BY_SYMBOL, Const, Formula, Prop


class FormulaSyntaxError(ValueError):
    """A malformed formula; `column` is 1-based."""

    def __init__(self, text: str, column: int, message: str) -> None:
        self.text, self.column, self.reason = text, column, message
        pointer = " " * (column - 1) + "^"
        super().__init__(f"column {column}: {message}\n  {text}\n  {pointer}")


@dataclass(frozen=True)
class _Token:
    kind: str  # "prop", "const", "unary", "binary", "(", ")", "end"
    text: str
    column: int


_TOKEN = re.compile(
    r"\s*(?:(?P<const>\b(?:true|false|TRUE|FALSE)\b)|(?P<prop>[a-z_][a-z0-9_]*)"
    r"|(?P<binary><->|->|&|\||[UWR])|(?P<unary>[!~XFG])|(?P<paren>[()]))"
)
_LEVELS = ({"->", "<->"}, {"|"}, {"&"}, {"U", "W", "R"})
_RIGHT_ASSOC = {"->", "<->", "U", "W", "R"}
MAX_DEPTH = 64  # deeper nesting is refused, so nothing downstream can exceed Python's recursion limit
_EXPECTED_OPERAND = "a proposition, 'true', 'false', '(' or a unary operator (! ~ X F G)"


def _tokenize(text: str) -> list[_Token]:
    tokens, pos = [], 0
    while pos < len(text):
        if text[pos:].isspace():
            break
        m = _TOKEN.match(text, pos)
        if m is None or m.lastgroup is None:
            column = pos + len(text[pos:]) - len(text[pos:].lstrip()) + 1
            raise FormulaSyntaxError(text, column, f"unexpected character {text[column - 1]!r}")
        kind = "paren" if m.lastgroup == "paren" else m.lastgroup
        value = m.group(m.lastgroup)
        column = m.start(m.lastgroup) + 1
        tokens.append(_Token(value if kind == "paren" else kind, value, column))
        pos = m.end()
    tokens.append(_Token("end", "", len(text) + 1))
    return tokens


class _Parser:
    def __init__(self, text: str) -> None:
        self.text = text
        self.tokens = _tokenize(text)
        self.pos = 0
        self.nesting = 0  # open parentheses, unary operators and right operands of U W R -> <->

    def peek(self) -> _Token:
        return self.tokens[self.pos]

    def take(self) -> _Token:
        token = self.tokens[self.pos]
        self.pos += 1
        return token

    def fail(self, token: _Token, expected: str) -> FormulaSyntaxError:
        found = "end of input" if token.kind == "end" else repr(token.text)
        return FormulaSyntaxError(self.text, token.column, f"expected {expected}, found {found}")

    def formula(self) -> Formula:
        f = self.binary(0)
        if self.peek().kind != "end":
            raise self.fail(self.peek(), "a binary operator or end of input")
        if _height(f) > MAX_DEPTH:  # e.g. a long chain `a & b & c & ...`
            raise FormulaSyntaxError(self.text, 1, f"formula nested deeper than {MAX_DEPTH} levels")
        return f

    def nested(self, token: _Token, parse):
        """`parse()` one level deeper; refused beyond MAX_DEPTH levels."""
        self.nesting += 1
        if self.nesting > MAX_DEPTH:
            raise FormulaSyntaxError(self.text, token.column, f"formula nested deeper than {MAX_DEPTH} levels")
        try:
            return parse()
        finally:
            self.nesting -= 1

    def binary(self, level: int) -> Formula:
        if level == len(_LEVELS):
            return self.unary()
        left = self.binary(level + 1)
        while self.peek().kind == "binary" and self.peek().text in _LEVELS[level]:
            token = self.take()
            op = token.text
            right = (self.nested(token, lambda: self.binary(level)) if op in _RIGHT_ASSOC
                     else self.binary(level + 1))
            left = BINARY_BY_SYMBOL[op](left, right)
            if op in _RIGHT_ASSOC:
                break
        return left

    def unary(self) -> Formula:
        token = self.take()
        if token.kind == "unary":
            symbol = "!" if token.text == "~" else token.text
            return UNARY_BY_SYMBOL[symbol](self.nested(token, self.unary))
        if token.kind == "prop":
            return Prop(token.text)
        if token.kind == "const":
            return Const(token.text.lower() == "true")
        if token.kind == "(":
            inner = self.nested(token, lambda: self.binary(0))
            close = self.take()
            if close.kind != ")":
                raise self.fail(close, f"')' to close the '(' at column {token.column}")
            return inner
        raise self.fail(token, _EXPECTED_OPERAND)


def _height(f: Formula) -> int:
    """Height of the tree (0 for a leaf), without recursion."""
    stack, height = [(f, 0)], 0
    while stack:
        g, d = stack.pop()
        height = max(height, d)
        stack.extend((c, d + 1) for c in g.children)
    return height


def parse(text: str) -> Formula:
    """Parse infix LTLf text into a `Formula`; raises `FormulaSyntaxError` naming the column
    (also for nesting deeper than `MAX_DEPTH` levels)."""
    if not isinstance(text, str):
        raise TypeError(f"parse expects a string, got {type(text).__name__}")
    if not text.strip():
        raise FormulaSyntaxError(text, 1, "expected a formula, found an empty string")
    return _Parser(text).formula()
