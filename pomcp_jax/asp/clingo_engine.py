"""The paper's slow path: clingo called for every context, usable inside `jit`.

One `clingo.Control` is grounded once, as the host of the authors' planner does: features the
file declares `#external` for keep the file's declarations (only those groundings can be
true, see `host`), and every other feature atom the rules use is declared `#external` over
its entity tuples and value range here. A call fixes every external by an assumption (true
for the context's atoms, false for all others) and solves for the brave consequences of the
optimal models; the suggested actions are read from clingo's output (`#show`), as a host
does. With every external fixed the ground program has exactly the answer sets of the
program grounded with the context as facts (for undeclared features), so this is exact (the
tests compare it with a fresh Control per context); it only avoids re-grounding.
`clingo_mask_fn` wraps it in `jax.pure_callback` so the planner can time it against the
compiled mask.
"""

from __future__ import annotations

import os

import clingo
import jax
import jax.numpy as jnp
import numpy as np

from pomcp_jax.asp import host
from pomcp_jax.asp.parse import Consts, Program, parse_program
from pomcp_jax.domain import Signature


class ClingoEngine:
    """`engine(features) -> bool[A]` for one unbatched context, by one reused Control."""

    def __init__(self, program: str | os.PathLike | Program, signature: Signature,
                 num_actions: int | None = None, consts: Consts = None):
        program = parse_program(program, consts)
        self.program = program
        self.signature = signature
        sizes = dict(signature.entities)
        values = dict(signature.values)
        reach = [a.action + (sizes[a.args[0]] if a.offset_arg else 1)
                 for a in signature.actions]
        self.num_actions = num_actions if num_actions is not None else max(reach, default=0)
        used = host.program_predicates(program)
        self.layout = []  # (feature, entity shape, value range or None) of the used features
        for pred in signature.features:
            if pred.name in used:  # never read by the rules: no atoms, no assumptions
                self.layout.append((pred, tuple(sizes[d] for d in pred.args),
                                    values[pred.value] if pred.value is not None else None))
        self.control = host.control(program, ("--opt-mode=optN", "--enum-mode=brave",
                                              "--models=0"))
        self.control.add("base", [], host.external_declarations(program, signature))
        shown = host.ShownAtoms()
        self.control.register_observer(shown)
        self.control.ground([("base", [])])
        self.literals = [self._literal_table(pred, shape, vals)
                         for pred, shape, vals in self.layout]
        for table in self.literals:  # free, so that each call's assumptions fix them either way
            for lit in table.ravel().tolist():
                if lit:
                    self.control.assign_external(lit, None)
        # (program literals, action index) of every shown action atom or term; an atom is
        # one literal (none for a fact), a `#show t : body.` term the literals of its body
        self.actions = []
        for sym, lit in shown.atoms:
            self.actions += [((lit,) if lit else (), a)
                             for a in host.suggested_from_atoms([sym], signature)
                             if a < self.num_actions]
        for sym, condition in shown.terms:
            self.actions += [(tuple(condition), a)
                             for a in host.suggested_from_atoms([sym], signature)
                             if a < self.num_actions]

    def _literal_table(self, pred, shape, vals) -> np.ndarray:
        """int64[entity dims..., values]: the program literal of each context atom (0: none,
        i.e. an atom the ground program does not have, which can never be true)."""
        table = np.zeros(shape + ((len(vals),) if vals is not None else ()), np.int64)
        atoms = self.control.symbolic_atoms
        for index in np.ndindex(*table.shape):
            args = [clingo.Number(i) for i in index[:len(shape)]]
            if vals is not None:
                args.append(clingo.Number(vals[index[-1]]))
            atom = atoms[clingo.Function(pred.name, args)]
            table[index] = atom.literal if atom is not None and atom.is_external else 0
        return table

    def assumptions(self, features) -> list[int]:
        """Every external fixed: +literal for the context's atoms, -literal for the others."""
        parts = []
        for (pred, shape, vals), lits in zip(self.layout, self.literals):
            arr = np.asarray(features[pred.name])
            truth = arr[..., None] == np.asarray(vals) if vals is not None else arr.astype(bool)
            parts.append(np.where(truth, lits, -lits).ravel())
        if not parts:  # the rules read no feature
            return []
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
        hits = self._solve(features, lambda m: [a for lits, a in self.actions
                                                if all(m.is_true(x) for x in lits)])
        for a in hits or ():
            out[a] = True
        return out


def clingo_mask_fn(program: str | os.PathLike | Program, signature: Signature,
                   num_actions: int | None = None, consts: Consts = None):
    """`features -> bool[..., A]` that calls clingo through `jax.pure_callback` (jit/vmap ok).

    Leading batch axes (and `vmap`, as `vmap_method="broadcast_all"`) reach the host as one
    callback that loops over the contexts, so the per-context cost is the engine's own.
    """
    engine = ClingoEngine(program, signature, num_actions, consts)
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
