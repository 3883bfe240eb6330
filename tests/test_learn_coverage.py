import numpy as np
import pytest
from learn_helpers import answer_set, contexts, facts, signature

from pomcp_jax.learn import coverage as C
from pomcp_jax.learn import reduce as R
from pomcp_jax.learn.examples import ExampleSet, Task
from pomcp_jax.learn.space import build_space, load_bias, rule_text


@pytest.mark.parametrize("head,with_var", [("east", False), ("exit", False),
                                           ("check", True), ("target", True)])
def test_numpy_coverage_equals_clingo_brave_coverage(head, with_var):
    """Random hypotheses (1-3 rules of the RockSample bias) on random examples: an example
    is covered by the packed-bit coverage iff clingo's answer set of the hypothesis plus the
    context derives the inc atom and no excluded atom."""
    sig = signature()
    bias = load_bias("rules/rocksample.bias", sig, maxbody=2)
    n, m = 40, 4
    ctx = contexts(n, seed=7)
    rng = np.random.default_rng(11)
    size = m if with_var else 1
    inc = rng.integers(-1, size, n).astype(np.int32)
    task = Task(head, "rock" if with_var else None, size, np.arange(n, dtype=np.int32), inc,
                np.ones(n, np.int64), n)
    examples = ExampleSet(ctx, {head: task}, {}, {})
    space = build_space(bias, head, with_var)
    cov = C.coverage(space, task, examples, m)
    pos, bad = cov.unpack("pos"), cov.unpack("bad")
    atom = (lambda g: f"{head}({g})") if with_var else (lambda g: head)
    for trial in range(12):
        rules = rng.choice(space.size, rng.integers(1, 4), replace=False)
        program = "\n".join(rule_text(space, r, bias, sig) for r in rules)
        ours = np.where(inc >= 0, pos[rules].any(0), True) & ~bad[rules].any(0)
        for e in range(n):
            atoms = answer_set(program, facts(ctx, e, sig, without=head))
            derived = {g for g in range(size) if atom(g) in atoms}
            want = inc[e] < 0 or inc[e] in derived
            want = want and not (derived - {int(inc[e])})
            assert ours[e] == want, (program, e, inc[e], derived)


def test_merge_identical_keeps_one_shortest_rule_per_distinct_coverage():
    sig = signature()
    bias = load_bias("rules/rocksample.bias", sig, maxbody=2)
    n = 60
    ctx = contexts(n, seed=3)
    inc = np.random.default_rng(0).integers(-1, 4, n).astype(np.int32)
    task = Task("check", "rock", 4, np.arange(n, dtype=np.int32), inc, np.ones(n, np.int64), n)
    space = build_space(bias, "check", True)
    cov = C.coverage(space, task, ExampleSet(ctx, {"check": task}, {}, {}), 4)
    p = R.problem(cov.pos, cov.bad, inc >= 0, task.weight, space.length, 1)
    kept = R.merge_identical(p)
    key = np.concatenate([p.good, p.bad], axis=1)
    assert len(kept.ids) == len({row.tobytes() for row in key})
    assert len({key[k].tobytes() for k in kept.ids}) == len(kept.ids)
    for k in kept.ids:
        same = (key == key[k]).all(1)
        assert space.length[k] == space.length[same].min()
