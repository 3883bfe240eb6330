"""ASP rules: parse (`clingo.ast` -> IR), compile (IR -> array mask), verify (against clingo).

The supported fragment and the exact semantics are documented in `compile.py`; anything
outside it raises `AspError` (a ValueError) naming the file, the line and the construct.
Modules, one idea each: `source` (reading a file, the checks clingo cannot make), `ir` and
`parse` (the IR and clingo's AST -> IR), `host` (declared externals and `#show`, as a host
sees them), `analysis` and `codegen` (the compiler's two halves), `plan` (the compiled steps
and their evaluation), `expr`, `select` and `unrolled` (array expressions, choices, the
single-context path), `clingo_engine` and `verify` (clingo grounded once; the check).
"""

from pomcp_jax.asp.clingo_engine import ClingoEngine, clingo_mask_fn
from pomcp_jax.asp.compile import CompiledRules, compile_rules
from pomcp_jax.asp.parse import AspError, Program, parse_file, parse_program, parse_text
from pomcp_jax.asp.verify import (
    Disagreement,
    FileCheck,
    VerifyReport,
    check_before_planning,
    clingo_brave,
    clingo_suggested,
    context_facts,
    random_contexts,
    verify_file,
    verify_rules,
)

__all__ = [
    "AspError", "ClingoEngine", "CompiledRules", "Disagreement", "FileCheck", "Program",
    "VerifyReport",
    "check_before_planning", "clingo_brave", "clingo_mask_fn", "clingo_suggested",
    "compile_rules", "context_facts",
    "parse_file", "parse_program", "parse_text", "random_contexts", "verify_file",
    "verify_rules",
]
