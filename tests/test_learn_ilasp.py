"""`--export-ilasp`: the exported task's examples, checked with clingo against the learned
rules (inc atoms in the answer set, exc atoms out of it), are covered exactly where the
learner's own coverage says they are."""

import numpy as np
import pytest
from learn_helpers import answer_set, missed, planted_examples, signature

from pomcp_jax.learn.ilasp import export_tasks, read_examples
from pomcp_jax.learn.learner import learn_head
from pomcp_jax.learn.space import load_bias

PROGRAM = """check(R) :- target(R), not sampled(R), guess(R,V), V <= 40.
exit :- guess(R,V), V <= 40, not sampled(R), num_sampled(N), N >= 25."""
HEADS = {"check": True, "exit": False}


@pytest.mark.parametrize("head", list(HEADS))
def test_exported_examples_have_the_learners_coverage(tmp_path, head):
    examples, _ = planted_examples(PROGRAM, HEADS, 150, seed=3, flip=0.05)
    sig = signature()
    bias = load_bias("rules/rocksample.bias", sig, maxbody=3)
    h = learn_head(examples, bias, sig, head, HEADS[head], time_limit=20)
    paths = export_tasks(examples, bias, sig, str(tmp_path))
    text = (tmp_path / f"{head}.las").read_text()
    assert str(tmp_path / f"{head}.las") in paths
    rules = "\n".join(r.text for r in h.rules)
    ours = missed(examples, bias, head, HEADS[head], h)
    checked = [x for x in read_examples(text) if "_alt_" not in x.name]
    assert len(checked) == len(examples.tasks[head].weight)
    uncovered = np.zeros(len(checked), bool)
    for x in checked:
        atoms = answer_set(rules, x.context)
        e = int(x.name.rsplit("_", 1)[1])
        uncovered[e] = not (set(x.inc) <= atoms and not set(x.exc) & atoms)
    assert (uncovered == ours).all()
    assert int(examples.tasks[head].weight[uncovered].sum()) == h.uncovered
