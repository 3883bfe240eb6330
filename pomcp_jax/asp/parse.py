"""ASP rule files -> a small typed IR, with every construct outside the fragment rejected.

The parser is clingo's own (`clingo.ast`), so whatever clingo reads the same way is read here
the same way; this module only keeps the part of the language the compiler can turn into array
code exactly, and refuses the rest with one `AspError` that names the file, the line and the
construct. It knows nothing about a domain: the signature checks (unknown predicates, arities,
entity ranges, safety, stratification, separability) live in `analysis` and `codegen`.

Accepted statements: `#program base.`, `#const n = 3.` (overridden by `consts`, as clingo's
`-c n=4`), `#external atom : condition.`, `#show p/1.` and `#show.`, `#include "x.lp"`
(against the including file, as clingo), comments, facts (with integer intervals and pools,
e.g. `rock(0..3).`, `pct(0;10;20).`), normal rules, integrity constraints, choice rules
`L { p(X) : cond ; ... } U :- body.` and weak constraints `:~ body. [w@l, t1, ..., tn]` (and
`#minimize`, which clingo parses into the same thing).
"""

from __future__ import annotations

import itertools
import os
import re

import clingo
import clingo.ast as A

from pomcp_jax.asp.ir import (  # re-exported: the IR is read from here too
    Arith,
    Atom,
    AtomLit,
    Choice,
    ChoiceElement,
    Compare,
    Constraint,
    Consts,
    External,
    Interval,
    Literal,
    Loc,
    Neg,
    Num,
    Program,
    Rule,
    Term,
    Var,
    Weak,
    fail,
    term_vars,
)
from pomcp_jax.asp.source import AspError, check_int, prepare, read_file

__all__ = [
    "Arith", "AspError", "Atom", "AtomLit", "Choice", "ChoiceElement", "Compare",
    "Constraint", "Consts", "External", "Interval", "Literal", "Loc", "Neg", "Num",
    "Program", "Rule", "Term", "Var", "Weak", "fail", "parse_file", "parse_program",
    "parse_text", "term_vars",
]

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


def parse_file(path: str | os.PathLike, consts: Consts = None) -> Program:
    """Parse a rule file (see `parse_text`); `rules/...` also resolves to a shipped file."""
    resolved, text = read_file(os.fspath(path))
    return parse_text(text, resolved, consts, base_dir=os.path.dirname(resolved) or ".")


def parse_program(program: str | os.PathLike | Program, consts: Consts = None) -> Program:
    """A `Program` from a Program, a path to an `.lp` file, or ASP text.

    A string is taken as a path when it names an existing file or ends in `.lp`, else as text.
    `consts` override the file's `#const` definitions (a given Program must agree).
    """
    if isinstance(program, Program):
        if consts and dict(program.overrides) != dict(consts):
            raise ValueError(f"{program.file}: parsed with constants {dict(program.overrides)}"
                             f", asked for {dict(consts)}; parse it again with these")
        return program
    if isinstance(program, os.PathLike):
        return parse_file(program, consts)
    if program.endswith(".lp") or (len(program) < 4096 and "\n" not in program
                                   and os.path.exists(program)):
        return parse_file(program, consts)
    return parse_text(program, consts=consts)


def parse_text(text: str, file: str = "<string>", consts: Consts = None,
               base_dir: str | None = None) -> Program:
    """Parse ASP text into a `Program`; raises `AspError` naming file, line and construct.

    `consts` are clingo's `-c NAME=VALUE`: they override `#const` definitions and give values
    to constants the file uses without defining. `base_dir` is where relative `#include`s
    are found (the including file's folder; the working directory for text, as clingo).
    """
    overrides = {}
    for name, value in (consts or {}).items():
        if not re.fullmatch(r"_*[a-z][A-Za-z0-9_']*", name):
            raise AspError(f"--const {name}={value}: {name!r} is not a constant name "
                           "(lower-case identifier)")
        if isinstance(value, bool) or not isinstance(value, int):
            raise AspError(f"--const {name}={value!r}: the value must be an integer")
        overrides[name] = check_int(value, f"--const {name}", name)
    text = prepare(text, file, base_dir)
    messages: list[str] = []
    statements: list[A.AST] = []

    def logger(_code, message):
        messages.append(message)

    try:
        A.parse_string(text, statements.append, logger=logger, message_limit=1)
    except RuntimeError:
        raise _syntax_error(messages, file) from None
    parser = _Parser(file, overrides)
    parser.definitions(statements)
    for statement in statements:
        parser.statement(statement)
    return parser.program(text)


def _syntax_error(messages: list[str], file: str) -> AspError:
    for message in messages:
        match = re.match(r"^<string>:(\d+):[\d:-]*\s*(?:error:\s*)?(.*)", message.strip())
        if match:
            lines = [x.strip() for x in match.group(2).strip().splitlines()]
            if lines[0].startswith("file could not be opened"):
                return AspError(f"{file}:{match.group(1)}: #include: file could not be "
                                f"opened: {' '.join(lines[1:])}")
            detail = re.sub(r"^syntax error,?\s*", "", lines[0])
            return AspError(f"{file}:{match.group(1)}: syntax error: {detail}")
    detail = messages[0].strip().splitlines()[0] if messages else "syntax error"
    return AspError(f"{file}: syntax error: {detail}")


class _Parser:
    """Walks clingo's AST statement by statement, collecting the IR."""

    def __init__(self, file: str, overrides: dict[str, int], fast: bool = True):
        self.file = file
        self.fast = fast
        self.overrides = overrides
        self.shows: list[tuple[str, int]] | None = None
        self.show_terms: list[tuple[str, int, Loc]] = []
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
                       text, self.file, tuple(self.overrides.items()),
                       None if self.shows is None else tuple(self.shows),
                       tuple(self.show_terms))

    def definitions(self, statements) -> None:
        """Every `#const` first (clingo allows a use before the definition); -c wins."""
        self.consts = dict(self.overrides)
        defined: set[str] = set()
        for node in statements:
            if node.ast_type != A.ASTType.Definition:
                continue
            self.locate(node)
            if node.name in defined:
                raise self.error(f"#const {node.name} is defined twice")
            defined.add(node.name)
            if node.name in self.overrides:
                if not node.is_default:
                    raise self.error(f"#const {node.name} is marked [override] and cannot be "
                                     "set from outside (clingo: redefinition of constant)")
                continue
            value = self.term(node.value)
            if not isinstance(value, Num):
                raise self.error(f"#const {node.name} must be an integer")
            self.consts[node.name] = value.value

    def locate(self, node: A.AST) -> None:
        begin = node.location.begin
        origin = begin.filename
        self.loc = Loc(origin if origin not in ("<string>", "") else self.file, begin.line)

    def error(self, message: str) -> AspError:
        return fail(self.loc, message)

    # statements

    def statement(self, node: A.AST) -> None:
        self.locate(node)
        kind = node.ast_type
        if kind == A.ASTType.Program:
            if node.name != "base" or len(node.parameters):
                raise self.error(f"#program {node.name} is not supported (only #program base)")
        elif kind in (A.ASTType.Comment, A.ASTType.Definition):
            pass
        elif kind == A.ASTType.ShowSignature:
            self.shows = self.shows or []
            if node.name and node.positive:  # `#show.` hides everything; -p/n shows nothing
                self.shows.append((node.name, node.arity))
        elif kind == A.ASTType.ShowTerm:
            term = node.term
            name = getattr(term, "name", None) or str(term)
            arity = len(getattr(term, "arguments", ()) or ())
            self.show_terms.append((name, arity, self.loc))
        elif kind == A.ASTType.External:
            if node.external_type.ast_type != A.ASTType.SymbolicTerm or \
                    str(node.external_type) != "false":
                raise self.error("#external with a default value other than false "
                                 "is not supported")
            self.externals.append(self.external(node))
        elif kind == A.ASTType.Rule:
            fast = _simple_rule(str(node), self.loc, self.anonymous) if self.fast else None
            if fast is not None:
                self.rules.append(fast)
            else:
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
        symbol = head.atom.symbol if head.atom.ast_type == A.ASTType.SymbolicAtom else None
        if not body and symbol is not None and symbol.ast_type == A.ASTType.Pool:
            for one in symbol.arguments:  # clingo unpools `p(1;2).` into p(1) ; p(2)
                self.rules.append(Rule(self.symbolic_atom(head.atom.update(symbol=one),
                                                          fact=True), (), self.loc))
            return
        self.rules.append(Rule(self.symbolic_atom(head.atom, fact=not body), body, self.loc))

    def external(self, node: A.AST) -> External:
        """A declaration: clingo grounds it (see `host`), so its condition may use anything
        clingo accepts (intervals, pools, arithmetic); only the predicate is kept exactly."""
        symbol = node.atom.symbol if node.atom.ast_type == A.ASTType.SymbolicAtom else None
        if symbol is not None and symbol.ast_type == A.ASTType.Pool:
            symbol = symbol.arguments[0]
        try:
            atom = self.symbolic_atom(node.atom, fact=True)
        except AspError:
            if symbol is None or symbol.ast_type != A.ASTType.Function:
                raise
            atom = Atom(symbol.name, tuple(Var(f"_{next(self.anonymous)}", anonymous=True)
                                           for _ in symbol.arguments))
        try:
            condition = self.body(node.body)
        except AspError:
            condition = ()
        return External(atom, condition, self.loc)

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
            raise self.error(f"pool {symbol} is only supported in facts (write one rule "
                             "per alternative)")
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
                raise self.error(f"symbolic constant {sym.name!r} is not defined (terms are "
                                 "integers and variables; define it with #const or give it "
                                 f"with --const {sym.name}=VALUE)")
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
                return Num(check_int(_fold(op, left.value, right.value), str(self.loc),
                                     str(node)))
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


# The common statement shape, read from clingo's own rendering of it: a normal rule whose
# terms are variables and integers and whose body literals are atoms, `not` atoms and single
# comparisons. Walking clingo's AST costs about a millisecond a rule (each attribute is a
# foreign call); a file of tens of thousands of learned rules is read this way in seconds.
# Anything else (constants, arithmetic, pools, intervals, ...) takes the AST walk.
_TERM = r"-?\d+|_*[A-Z][A-Za-z0-9_']*|_"
_ATOM = re.compile(rf"(_*[a-z][A-Za-z0-9_']*)(?:\(((?:{_TERM})(?:,(?:{_TERM}))*)\))?$")
_COMPARE = re.compile(rf"({_TERM}) (<=|>=|!=|<|>|=) ({_TERM})$")


def _simple_term(text: str, anonymous) -> Term:
    if text == "_":
        return Var(f"_{next(anonymous)}", anonymous=True)
    return Num(int(text)) if text[0] in "-0123456789" else Var(text)


def _simple_rule(text: str, loc: Loc, anonymous) -> Rule | None:
    """The IR of a rule in the common shape (see above), or None to take the AST walk."""
    head_text, sep, body_text = text[:-1].partition(" :- ")
    if not text.endswith(".") or head_text.startswith("#"):
        return None
    parts = []  # ("cmp", match) | ("atom", match, negated): all matched before any `_` is named
    for part in body_text.split("; ") if sep else ():
        compare = _COMPARE.match(part)
        if compare is not None:
            parts.append(("cmp", compare, False))
            continue
        negated = part.startswith("not ")
        atom = _ATOM.match(part[4:] if negated else part)
        if atom is None:
            return None
        parts.append(("atom", atom, negated))
    head = _ATOM.match(head_text)
    if head is None:
        return None

    def atom(match) -> Atom:
        args = match.group(2)
        return Atom(match.group(1), tuple(_simple_term(t, anonymous) for t in args.split(","))
                    if args else ())

    body: list[Literal] = []
    for kind, match, negated in parts:  # body first, then head: the AST walk's order
        if kind == "cmp":
            body.append(Compare(match.group(2), _simple_term(match.group(1), anonymous),
                                _simple_term(match.group(3), anonymous)))
        else:
            body.append(AtomLit(atom(match), negated))
    return Rule(atom(head), tuple(body), loc)


def _fold(op: str, a: int, b: int) -> int:
    return a + b if op == "+" else a - b if op == "-" else a * b


def _bound(op: str, value: int, left: bool) -> tuple[int | None, int | None]:
    """Bounds on the count from one guard: `value op count` (left) or `count op value`."""
    if left:  # value op count  ->  count op' value
        op = {"<": ">", "<=": ">=", ">": "<", ">=": "<=", "=": "=", "!=": "!="}[op]
    return {"<": (None, value - 1), "<=": (None, value), ">": (value + 1, None),
            ">=": (value, None), "=": (value, value), "!=": (None, None)}[op]

