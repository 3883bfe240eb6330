"""The mode bias can say what the paper says: every rule of rules/rocksample_paper.lp is a
candidate of the shipped bias (rule distance 0 to one of them), and `all` expands to every
value of a feature's range."""

import pytest
from learn_helpers import signature

from pomcp_jax.learn.distance import program_rules, slot_distance
from pomcp_jax.learn.space import build_space, load_bias, parse_bias, rule_text, space_size

PAPER = program_rules("rules/rocksample_paper.lp")


@pytest.mark.parametrize("head", sorted({k[1] for r in PAPER for k in r if k[0] == "head"}))
def test_every_paper_rule_is_in_the_search_space(head):
    sig = signature()
    bias = load_bias("rules/rocksample.bias", sig)
    name = "target" if head == "target" else head
    with_var = dict(bias.heads)[name]
    space = build_space(bias, name, with_var)
    wanted = [r for r in PAPER if ("head", head) in r]
    found = {i: False for i in range(len(wanted))}
    for r in range(space.size):
        slots = program_rules(rule_text(space, r, bias, sig))[0]
        for i, want in enumerate(wanted):
            found[i] |= slot_distance(slots, want) == 0
        if all(found.values()):
            break
    assert all(found.values()), [wanted[i] for i, ok in found.items() if not ok]


def test_all_means_every_value_of_the_range():
    sig = signature()
    bias = parse_bias("head exit\nvar rock R\ncmp guess V >= all\ncmp guess V <= all\n"
                      "range dist D all\n", sig)
    ge = sorted(c.value for c in bias.conditions if c.op == ">=")
    le = sorted(c.value for c in bias.conditions if c.op == "<=")
    ranges = {(c.value, c.high) for c in bias.conditions if c.op == "range"}
    assert ge == list(range(10, 101, 10)) and le == list(range(0, 91, 10))
    top = max(sig.value_range("distance"))
    assert (5, 8) in ranges and all(0 < lo < hi < top for lo, hi in ranges)
    assert space_size(bias, "exit") == build_space(bias, "exit", False).size
