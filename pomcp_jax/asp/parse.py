"""ASP rule files -> a small typed IR, with every construct outside the fragment rejected.

The parser is clingo's own (`clingo.ast`), so whatever clingo reads the same way is read here
the same way; this module only keeps the part of the language the compiler can turn into array
code exactly, and refuses the rest with one `AspError` that names the file, the line and the
construct. It knows nothing about a domain: the signature checks (unknown predicates, arities,
entity ranges, safety, stratification, separability) live in `pomcp_jax.asp.compile`.

Accepted statements: `#program base.`, `#const n = 3.`, `#external atom : condition.`,
`#show ...`, comments, facts (with integer intervals/pools, e.g. `rock(0..3).`), normal rules,
integrity constraints, choice rules `L { p(X) : cond ; ... } U :- body.` and weak constraints
`:~ body. [w@l, t1, ..., tn]` (and `#minimize`, which clingo parses into the same thing).
"""

from __future__ import annotations

import dataclasses
import itertools
import os
import re

import clingo
import clingo.ast as A

from pomcp_jax import shipped


class AspError(ValueError):
    """A rule file outside the supported fragment: `file:line: what is wrong`."""


@dataclasses.dataclass(frozen=True)
class Loc:
    """Where a statement starts: the file (or "<string>") and its line."""

    file: str
    line: int

    def __str__(self) -> str:
        return f"{self.file}:{self.line}"


def fail(loc: Loc, message: str) -> AspError:
    return AspError(f"{loc}: {message}")


# ---- terms -------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Var:
    """A variable; every `_` becomes its own variable `_1`, `_2`, ... (anonymous=True)."""

    name: str
    anonymous: bool = False

    def __str__(self) -> str:
        return "_" if self.anonymous else self.name


@dataclasses.dataclass(frozen=True)
class Num:
    value: int

    def __str__(self) -> str:
        return str(self.value)


@dataclasses.dataclass(frozen=True)
class Arith:
    """`left op right` with op in + - * (integer arithmetic, as clingo)."""

    op: str
    left: Term
    right: Term

    def __str__(self) -> str:
        return f"({self.left}{self.op}{self.right})"


@dataclasses.dataclass(frozen=True)
class Neg:
    """Unary minus `-t`."""

    arg: Term

    def __str__(self) -> str:
        return f"-{self.arg}"


@dataclasses.dataclass(frozen=True)
class Interval:
    """`lo..hi` (facts only)."""

    lo: int
    hi: int

    def __str__(self) -> str:
        return f"{self.lo}..{self.hi}"


Term = Var | Num | Arith | Neg | Interval


def term_vars(term: Term) -> tuple[Var, ...]:
    """The variables of a term, in order of occurrence."""
    if isinstance(term, Var):
        return (term,)
    if isinstance(term, Arith):
        return term_vars(term.left) + term_vars(term.right)
    if isinstance(term, Neg):
        return term_vars(term.arg)
    return ()


# ---- atoms, literals, statements ---------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Atom:
    name: str
    args: tuple[Term, ...] = ()

    @property
    def key(self) -> tuple[str, int]:
        return (self.name, len(self.args))

    def __str__(self) -> str:
        if not self.args:
            return self.name
        return f"{self.name}({','.join(map(str, self.args))})"


@dataclasses.dataclass(frozen=True)
class AtomLit:
    """`atom` or `not atom`."""

    atom: Atom
    negated: bool = False

    def __str__(self) -> str:
        return f"not {self.atom}" if self.negated else str(self.atom)


@dataclasses.dataclass(frozen=True)
class Compare:
    """`left op right`, op in < <= > >= = != (a chained comparison becomes several)."""

    op: str
    left: Term
    right: Term

    def __str__(self) -> str:
        return f"{self.left} {self.op} {self.right}"


Literal = AtomLit | Compare


@dataclasses.dataclass(frozen=True)
class Rule:
    """`head :- body.`; a fact has an empty body."""

    head: Atom
    body: tuple[Literal, ...]
    loc: Loc


@dataclasses.dataclass(frozen=True)
class Constraint:
    """`:- body.`"""

    body: tuple[Literal, ...]
    loc: Loc


@dataclasses.dataclass(frozen=True)
class ChoiceElement:
    """`atom : condition` inside a choice head."""

    atom: Atom
    condition: tuple[Literal, ...]


@dataclasses.dataclass(frozen=True)
class Choice:
    """`lower { elements } upper :- body.`; None = no bound."""

    elements: tuple[ChoiceElement, ...]
    lower: int | None
    upper: int | None
    body: tuple[Literal, ...]
    loc: Loc


@dataclasses.dataclass(frozen=True)
class Weak:
    """`:~ body. [weight@level, terms]` (also one element of a `#minimize`)."""

    body: tuple[Literal, ...]
    weight: Term
    level: int
    terms: tuple[Term, ...]
    loc: Loc


@dataclasses.dataclass(frozen=True)
class External:
    """`#external atom : condition.` -- a declaration of context atoms; not a rule."""

    atom: Atom
    condition: tuple[Literal, ...]
    loc: Loc


@dataclasses.dataclass(frozen=True)
class Program:
    """A parsed rule file. `text` is the source, handed unchanged to clingo by the verifier."""

    rules: tuple[Rule, ...]
    constraints: tuple[Constraint, ...]
    choices: tuple[Choice, ...]
    weaks: tuple[Weak, ...]
    externals: tuple[External, ...]
    consts: tuple[tuple[str, int], ...]
    text: str
    file: str


# ---- the parser --------------------------------------------------------------------------

_CMP = {int(A.ComparisonOperator.GreaterThan): ">", int(A.ComparisonOperator.LessThan): "<",
        int(A.ComparisonOperator.LessEqual): "<=", int(A.ComparisonOperator.GreaterEqual): ">=",
        int(A.ComparisonOperator.NotEqual): "!=", int(A.ComparisonOperator.Equal): "="}
_ARITH = {int(A.BinaryOperator.Plus): "+", int(A.BinaryOperator.Minus): "-",
          int(A.BinaryOperator.Multiplication): "*"}
_UNSUPPORTED_STATEMENTS = {
    A.ASTType.Script: "#script", A.ASTType.Edge: "#edge", A.ASTType.Heuristic: "#heuristic",
    A.ASTType.ProjectAtom: "#project", A.ASTType.ProjectSignature: "#project",
    A.ASTType.TheoryDefinition: "#theory", A.ASTType.Defined: "#defined",
}


def parse_file(path: str | os.PathLike) -> Program:
    """Parse a rule file (see `parse_text`); `rules/...` also resolves to a shipped file."""
    path = shipped.find(os.fspath(path))
    try:
        with open(path, encoding="utf-8") as handle:
            text = handle.read()
    except OSError as error:
        raise AspError(f"{path}: cannot read rule file: {error.strerror or error}") from None
    return parse_text(text, path)


def parse_program(program: str | os.PathLike | Program) -> Program:
    """A `Program` from a Program, a path to an `.lp` file, or ASP text.

    A string is taken as a path when it names an existing file or ends in `.lp`, else as text.
    """
    if isinstance(program, Program):
        return program
    if isinstance(program, os.PathLike):
        return parse_file(program)
    if program.endswith(".lp") or (len(program) < 4096 and "\n" not in program
                                   and os.path.isfile(program)):
        return parse_file(program)
    return parse_text(program)


def parse_text(text: str, file: str = "<string>") -> Program:
    """Parse ASP text into a `Program`; raises `AspError` naming file, line and construct."""
    messages: list[str] = []
    statements: list[A.AST] = []

    def logger(_code, message):
        messages.append(message)

    try:
        A.parse_string(text, statements.append, logger=logger, message_limit=1)
    except RuntimeError:
        raise _syntax_error(messages, file) from None
    parser = _Parser(file)
    for statement in statements:
        parser.statement(statement)
    return parser.program(text)


def _syntax_error(messages: list[str], file: str) -> AspError:
    for message in messages:
        match = re.match(r"^<string>:(\d+):[\d:-]*\s*(?:error:\s*)?(.*)", message.strip())
        if match:
            detail = re.sub(r"^syntax error,?\s*", "", match.group(2).strip().splitlines()[0])
            return AspError(f"{file}:{match.group(1)}: syntax error: {detail}")
    detail = messages[0].strip().splitlines()[0] if messages else "syntax error"
    return AspError(f"{file}: syntax error: {detail}")


class _Parser:
    """Walks clingo's AST statement by statement, collecting the IR."""

    def __init__(self, file: str):
        self.file = file
        self.rules: list[Rule] = []
        self.constraints: list[Constraint] = []
        self.choices: list[Choice] = []
        self.weaks: list[Weak] = []
        self.externals: list[External] = []
        self.consts: dict[str, int] = {}
        self.anonymous = itertools.count(1)
        self.loc = Loc(file, 1)

    def program(self, text: str) -> Program:
        return Program(tuple(self.rules), tuple(self.constraints), tuple(self.choices),
                       tuple(self.weaks), tuple(self.externals), tuple(self.consts.items()),
                       text, self.file)

    def error(self, message: str) -> AspError:
        return fail(self.loc, message)

    # statements

    def statement(self, node: A.AST) -> None:
        origin = node.location.begin.filename
        self.loc = Loc(origin if origin not in ("<string>", "") else self.file,
                       node.location.begin.line)
        kind = node.ast_type
        if kind == A.ASTType.Program:
            if node.name != "base" or len(node.parameters):
                raise self.error(f"#program {node.name} is not supported (only #program base)")
        elif kind in (A.ASTType.Comment, A.ASTType.ShowSignature, A.ASTType.ShowTerm):
            pass
        elif kind == A.ASTType.Definition:
            value = self.term(node.value)
            if not isinstance(value, Num):
                raise self.error(f"#const {node.name} must be an integer")
            if node.name in self.consts:
                raise self.error(f"#const {node.name} is defined twice")
            self.consts[node.name] = value.value
        elif kind == A.ASTType.External:
            if node.external_type.ast_type != A.ASTType.SymbolicTerm or \
                    str(node.external_type) != "false":
                raise self.error("#external with a default value other than false "
                                 "is not supported")
            self.externals.append(External(self.symbolic_atom(node.atom),
                                           self.body(node.body), self.loc))
        elif kind == A.ASTType.Rule:
            self.rule(node)
        elif kind == A.ASTType.Minimize:
            self.weak(node)
        elif kind in _UNSUPPORTED_STATEMENTS:
            raise self.error(f"{_UNSUPPORTED_STATEMENTS[kind]} is not supported")
        else:
            raise self.error(f"statement {str(node)!r} is not supported")

    def rule(self, node: A.AST) -> None:
        head = node.head
        kind = head.ast_type
        if kind == A.ASTType.Disjunction:
            raise self.error("disjunction is not supported (use a choice rule)")
        if kind == A.ASTType.HeadAggregate:
            raise self.error("head aggregates (#count/#sum heads) are not supported "
                             "(use a choice rule)")
        if kind == A.ASTType.TheoryAtom:
            raise self.error("theory atoms are not supported")
        if kind == A.ASTType.Aggregate:
            self.choice(node)
            return
        body = self.body(node.body)
        assert kind == A.ASTType.Literal, kind
        if head.sign != A.Sign.NoSign:
            raise self.error("negation in a rule head is not supported")
        if head.atom.ast_type == A.ASTType.BooleanConstant:
            if head.atom.value:
                return  # `#true :- body.` says nothing
            self.constraints.append(Constraint(body, self.loc))
            return
        if head.atom.ast_type == A.ASTType.Comparison:
            raise self.error("a comparison as a rule head is not supported")
        self.rules.append(Rule(self.symbolic_atom(head.atom, fact=not body), body, self.loc))

    def choice(self, node: A.AST) -> None:
        head = node.head
        lower, upper = None, None
        for guard, left in ((head.left_guard, True), (head.right_guard, False)):
            if guard is None:
                continue
            bound = self.term(guard.term)
            if not isinstance(bound, Num):
                raise self.error(f"choice bound {guard.term} is not an integer "
                                 "(define it with #const)")
            lo, hi = _bound(_CMP[int(guard.comparison)], bound.value, left)
            if lo is None and hi is None:
                raise self.error("choice bound with != is not supported")
            lower = lo if lo is not None and (lower is None or lo > lower) else lower
            upper = hi if hi is not None and (upper is None or hi < upper) else upper
        elements = []
        for element in head.elements:
            literal = element.literal
            if literal.sign != A.Sign.NoSign or literal.atom.ast_type != A.ASTType.SymbolicAtom:
                raise self.error(f"choice element {literal} must be a plain atom")
            elements.append(ChoiceElement(self.symbolic_atom(literal.atom),
                                          self.body(element.condition)))
        self.choices.append(Choice(tuple(elements), lower, upper, self.body(node.body), self.loc))

    def weak(self, node: A.AST) -> None:
        level = self.term(node.priority)
        if not isinstance(level, Num):
            raise self.error(f"weak constraint level {node.priority} must be an integer")
        weight = self.term(node.weight)
        terms = tuple(self.term(t) for t in node.terms)
        self.weaks.append(Weak(self.body(node.body), weight, level.value, terms, self.loc))

    # bodies

    def body(self, literals) -> tuple[Literal, ...]:
        out: list[Literal] = []
        for literal in literals:
            kind = literal.ast_type
            if kind == A.ASTType.ConditionalLiteral:
                raise self.error(f"conditional literal {literal} in a body is not supported")
            if kind in (A.ASTType.BodyAggregate, A.ASTType.Aggregate) or (
                    kind == A.ASTType.Literal and literal.atom.ast_type in
                    (A.ASTType.BodyAggregate, A.ASTType.Aggregate)):
                raise self.error(f"aggregate {literal} in a body is not supported")
            if kind != A.ASTType.Literal:
                raise self.error(f"body element {literal} is not supported")
            out.extend(self.literal(literal))
        return tuple(out)

    def literal(self, literal: A.AST) -> list[Literal]:
        atom = literal.atom
        sign = literal.sign
        if sign == A.Sign.DoubleNegation:
            raise self.error(f"double negation ({literal}) is not supported")
        if atom.ast_type == A.ASTType.Comparison:
            if sign != A.Sign.NoSign:
                raise self.error(f"negated comparison ({literal}) is not supported")
            terms = [self.term(atom.term)] + [self.term(g.term) for g in atom.guards]
            ops = [_CMP[int(g.comparison)] for g in atom.guards]
            return [Compare(op, terms[i], terms[i + 1]) for i, op in enumerate(ops)]
        if atom.ast_type == A.ASTType.BooleanConstant:
            raise self.error(f"#true/#false in a body is not supported ({literal})")
        if atom.ast_type == A.ASTType.TheoryAtom:
            raise self.error("theory atoms are not supported")
        return [AtomLit(self.symbolic_atom(atom), sign == A.Sign.Negation)]

    def symbolic_atom(self, atom: A.AST, fact: bool = False) -> Atom:
        if atom.ast_type != A.ASTType.SymbolicAtom:
            raise self.error(f"{atom} is not supported here")
        symbol = atom.symbol
        if symbol.ast_type == A.ASTType.UnaryOperation and \
                symbol.operator_type == A.UnaryOperator.Minus:
            raise self.error(f"classical negation (-{symbol.argument}) is not supported")
        if symbol.ast_type == A.ASTType.SymbolicTerm and symbol.symbol.type == \
                clingo.SymbolType.Function:
            sym = symbol.symbol
            if sym.arguments or not sym.positive:
                raise self.error(f"atom {symbol} is not supported")
            return Atom(sym.name)
        if symbol.ast_type == A.ASTType.Pool:
            raise self.error(f"pool {symbol} is not supported (write one fact per value, "
                             "or an interval lo..hi)")
        if symbol.ast_type != A.ASTType.Function or symbol.external:
            raise self.error(f"atom {symbol} is not supported")
        if not symbol.name:
            raise self.error(f"tuple {symbol} is not an atom")
        return Atom(symbol.name, tuple(self.term(t, fact) for t in symbol.arguments))

    def term(self, node: A.AST, fact: bool = False) -> Term:
        kind = node.ast_type
        if kind == A.ASTType.Variable:
            if node.name == "_":
                return Var(f"_{next(self.anonymous)}", anonymous=True)
            return Var(node.name)
        if kind == A.ASTType.SymbolicTerm:
            sym = node.symbol
            if sym.type == clingo.SymbolType.Number:
                return Num(sym.number)
            if sym.type == clingo.SymbolType.Function and not sym.arguments and sym.positive:
                if sym.name in self.consts:
                    return Num(self.consts[sym.name])
                raise self.error(f"symbolic constant {sym.name!r} is not supported (terms are "
                                 "integers and variables; define it with #const)")
            raise self.error(f"term {sym} is not supported (terms are integers and variables)")
        if kind == A.ASTType.UnaryOperation:
            if node.operator_type != A.UnaryOperator.Minus:
                raise self.error(f"operator in {node} is not supported")
            arg = self.term(node.argument)
            return Num(-arg.value) if isinstance(arg, Num) else Neg(arg)
        if kind == A.ASTType.BinaryOperation:
            op = _ARITH.get(int(node.operator_type))
            if op is None:
                raise self.error(f"arithmetic operator in {node} is not supported "
                                 "(only + - *)")
            left, right = self.term(node.left), self.term(node.right)
            if isinstance(left, Num) and isinstance(right, Num):
                return Num(_fold(op, left.value, right.value))
            return Arith(op, left, right)
        if kind == A.ASTType.Interval:
            lo, hi = self.term(node.left), self.term(node.right)
            if not fact:
                raise self.error(f"interval {node} is only supported in facts")
            if not (isinstance(lo, Num) and isinstance(hi, Num)):
                raise self.error(f"interval {node} must have integer bounds")
            return Interval(lo.value, hi.value)
        if kind == A.ASTType.Pool:
            if not fact:
                raise self.error(f"pool {node} is only supported in facts")
            raise self.error(f"pool {node} inside a term is not supported (write one fact "
                             "per value or an interval)")
        if kind == A.ASTType.Function:
            raise self.error(f"function term {node} is not supported "
                             "(terms are integers and variables)")
        raise self.error(f"term {node} is not supported")


def _fold(op: str, a: int, b: int) -> int:
    return a + b if op == "+" else a - b if op == "-" else a * b


def _bound(op: str, value: int, left: bool) -> tuple[int | None, int | None]:
    """Bounds on the count from one guard: `value op count` (left) or `count op value`."""
    if left:  # value op count  ->  count op' value
        op = {"<": ">", "<=": ">=", ">": "<", ">=": "<=", "=": "=", "!=": "!="}[op]
    return {"<": (None, value - 1), "<=": (None, value), ">": (value + 1, None),
            ">=": (value, None), "=": (value, value), "!=": (None, None)}[op]

