"""The IR of a rule file: terms, literals, statements and the `Program` (see `parse`).

Frozen dataclasses that print as ASP; the compiler reads only these, never clingo's AST.
"""

from __future__ import annotations

import dataclasses

from pomcp_jax.asp.source import AspError

Consts = dict[str, int] | None  # NAME -> value, as clingo's `-c NAME=VALUE`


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
    """A parsed rule file. `text` is the checked source (relative `#include`s made absolute),
    which the verifier hands to clingo with `clingo_args`."""

    rules: tuple[Rule, ...]
    constraints: tuple[Constraint, ...]
    choices: tuple[Choice, ...]
    weaks: tuple[Weak, ...]
    externals: tuple[External, ...]
    consts: tuple[tuple[str, int], ...]
    text: str
    file: str
    overrides: tuple[tuple[str, int], ...] = ()  # the `-c NAME=VALUE` given from outside
    shows: tuple[tuple[str, int], ...] | None = None  # `#show p/n.` signatures; None: no #show
    show_terms: tuple[tuple[str, int, Loc], ...] = ()  # `#show t(X) : body.` (name, arity)

    @property
    def clingo_args(self) -> list[str]:
        """clingo options that give clingo the same constants (`-c NAME=VALUE` each)."""
        return [arg for name, value in self.overrides for arg in ("-c", f"{name}={value}")]

    def shown(self, key: tuple[str, int]) -> bool:
        """Whether atoms of `key` are in clingo's output (every atom when there is no #show)."""
        return self.shows is None or key in self.shows
