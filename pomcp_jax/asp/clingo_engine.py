"""The paper's slow path: clingo called for every context, usable inside `jit`.

One `clingo.Control` is grounded once with every possible context atom declared `#external`
(each feature atom over its entity tuples and its value range). A call fixes every external
by an assumption (true for the context's atoms, false for all others) and solves for the
brave consequences of the optimal models. The ground program with all externals fixed has
exactly the answer sets of the program grounded with the context as facts, so this is exact
(the tests compare it with a fresh Control per context); it only avoids re-grounding.
`clingo_mask_fn` wraps it in `jax.pure_callback` so the planner can time it against the
compiled mask.
"""

from __future__ import annotations

import itertools
import os

import clingo
import jax
import jax.numpy as jnp
import numpy as np

from pomcp_jax.asp.parse import Program, parse_program
from pomcp_jax.asp.verify import suggested_from_atoms
from pomcp_jax.domain import Signature


class ClingoEngine:
    """`engine(features) -> bool[A]` for one unbatched context, by one reused Control."""

    def __init__(self, program: str | os.PathLike | Program, signature: Signature,
                 num_actions: int | None = None):
        program = parse_program(program)
        self.signature = signature
        sizes = dict(signature.entities)
        values = dict(signature.values)
        reach = [a.action + (sizes[a.args[0]] if a.offset_arg else 1)
                 for a in signature.actions]
        self.num_actions = num_actions if num_actions is not None else max(reach, default=0)
        used = _mentioned(program)
        decls = []
        self.layout = []  # (feature, entity shape, value range or None) of the used features
        for pred in signature.features:
            if pred.name not in used:
                continue  # never read by the rules: no atoms, no assumptions
            shape = tuple(sizes[d] for d in pred.args)
            vals = values[pred.value] if pred.value is not None else None
            for index in itertools.product(*(range(n) for n in shape)):
                args = list(map(str, index))
                for v in vals if vals is not None else (None,):
                    atom_args = args + ([str(v)] if v is not None else [])
                    decls.append(f"#external {pred.name}({','.join(atom_args)})."
                                 if atom_args else f"#external {pred.name}.")
            self.layout.append((pred, shape, vals))
        self.control = clingo.Control(["--opt-mode=optN", "--enum-mode=brave", "--models=0",
                                       "--warn=none"])
        self.control.add("base", [], program.text)
        self.control.add("base", [], "\n".join(decls))
        self.control.ground([("base", [])])
        lits = []
        for pred, shape, vals in self.layout:
            table = np.zeros(shape + ((len(vals),) if vals is not None else ()), np.int64)
            for index in itertools.product(*(range(n) for n in table.shape)):
                args = [clingo.Number(i) for i in index[:len(shape)]]
                if vals is not None:
                    args.append(clingo.Number(vals[index[-1]]))
                sym = clingo.Function(pred.name, args)
                atom = self.control.symbolic_atoms[sym]
                table[index] = atom.literal if atom is not None else 0
            lits.append(table)
        self.literals = lits
        for table in lits:  # free, so that each call's assumptions fix them either way
            for lit in table.ravel().tolist():
                if lit:
                    self.control.assign_external(lit, None)

        self.actions = []  # (program literal, action index) of every ground action atom
        for sym_atom in self.control.symbolic_atoms:
            hits = suggested_from_atoms([sym_atom.symbol], signature)
            for a in hits:
                if a < self.num_actions:
                    self.actions.append((sym_atom.literal, a))

    def assumptions(self, features) -> list[int]:
        """Every external fixed: +literal for the context's atoms, -literal for the others."""
        parts = []
        for (pred, shape, vals), lits in zip(self.layout, self.literals):
            arr = np.asarray(features[pred.name])
            truth = arr[..., None] == np.asarray(vals) if vals is not None else arr.astype(bool)
            parts.append(np.where(truth, lits, -lits).ravel())
        flat = np.concatenate(parts)
        return flat[flat != 0].tolist()

    def _solve(self, features, read):
        last = None
        with self.control.solve(assumptions=self.assumptions(features), yield_=True) as handle:
            for model in handle:
                if model.optimality_proven or not model.cost:
                    last = read(model)
        return last

    def brave_atoms(self, features) -> set[clingo.Symbol] | None:
        """All brave-optimal atoms (None when unsat); for tests and explanations."""
        atoms = self._solve(features, lambda m: m.symbols(atoms=True))
        return None if atoms is None else set(atoms)

    def __call__(self, features) -> np.ndarray:
        """`bool[A]`: the suggested actions for one unbatched context."""
        out = np.zeros(self.num_actions, bool)
        hits = self._solve(features, lambda m: [a for lit, a in self.actions if m.is_true(lit)])
        for a in hits or ():
            out[a] = True
        return out


def _mentioned(program: Program) -> set[str]:
    """Names of the predicates the program's statements read or write."""
    names = set()
    for statement in (program.rules + program.constraints + program.choices + program.weaks
                      + program.externals):
        for field in ("head", "atom"):
            atom = getattr(statement, field, None)
            if atom is not None:
                names.add(atom.name)
        bodies = [getattr(statement, "body", ()), getattr(statement, "condition", ())]
        bodies += [e.condition for e in getattr(statement, "elements", ())]
        names.update(e.atom.name for e in getattr(statement, "elements", ()))
        for body in bodies:
            names.update(lit.atom.name for lit in body if hasattr(lit, "atom"))
    return names


def clingo_mask_fn(program: str | os.PathLike | Program, signature: Signature,
                   num_actions: int | None = None):
    """`features -> bool[..., A]` that calls clingo through `jax.pure_callback` (jit/vmap ok).

    Leading batch axes (and `vmap`, as `vmap_method="broadcast_all"`) reach the host as one
    callback that loops over the contexts, so the per-context cost is the engine's own.
    """
    engine = ClingoEngine(program, signature, num_actions)
    preds = signature.features
    count = engine.num_actions

    def host(*arrays):
        arrays = [np.asarray(a) for a in arrays]
        batch = arrays[0].shape[:arrays[0].ndim - len(preds[0].args)]
        flat = [a.reshape((-1,) + a.shape[len(batch):]) for a in arrays]
        out = np.zeros((flat[0].shape[0], count), bool)
        for i in range(out.shape[0]):
            out[i] = engine({p.name: a[i] for p, a in zip(preds, flat)})
        return out.reshape(batch + (count,))

    def mask(features):
        arrays = [jnp.asarray(features[p.name]) for p in preds]
        batch = arrays[0].shape[:arrays[0].ndim - len(preds[0].args)]
        return jax.pure_callback(host, jax.ShapeDtypeStruct(batch + (count,), jnp.bool_),
                                 *arrays, vmap_method="broadcast_all")

    mask.engine = engine
    return mask
