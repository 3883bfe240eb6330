"""Search-tree export: the JSON view keeps the tree's counts, the DOT output is a valid graph."""

from __future__ import annotations

import json
import re
import shutil
import subprocess

import pytest

import domains
from pomcp_jax import PlannerConfig, RulePrior, cli, step_tree, tree_dict, tree_dot
from pomcp_jax.inspect_tree import action_atoms

ROCKS = domains.make("rocksample", layout="paper-12x4")
SIMS = 200


@pytest.fixture(scope="module")
def rules_tree():
    """The tree of step 5 (the first step whose root the paper's rules mark) under those
    rules with pseudo-visits, so that its root has prior marks and pseudo-counts; and the
    config."""
    rules = RulePrior.from_file("rules/rocksample_paper.lp", ROCKS.signature, ROCKS.num_actions)
    config = PlannerConfig(num_simulations=SIMS, tree_knowledge="rules", rules=rules,
                           prior_form="visits").validate(ROCKS)
    tree, _ = step_tree(ROCKS, config, seed=0, step=5)
    return tree, config


def test_root_visits_are_the_simulations_and_edges_add_the_pseudo_visits(rules_tree):
    tree, config = rules_tree
    count = config.pseudo_visits[0]
    doc = tree_dict(tree, action_atoms(ROCKS), max_depth=1, top_k=ROCKS.num_actions,
                    prior_visits=count)
    root = doc["nodes"][0]
    assert root["visits"] == doc["num_simulations"] == SIMS
    suggested = [e for e in root["actions"] if e["prior"]]
    assert suggested
    assert sum(e["visits"] for e in root["actions"]) == SIMS + count * len(suggested)
    assert doc["num_nodes"] == int(tree.num_nodes) <= SIMS + 1


def test_every_kept_branch_counts_the_visits_of_its_node(rules_tree):
    tree, _ = rules_tree
    doc = tree_dict(tree, action_atoms(ROCKS), max_depth=3, top_k=2)
    by_id = {n["id"]: n for n in doc["nodes"]}
    assert len(by_id) == len(doc["nodes"])
    for node in doc["nodes"]:
        assert node["depth"] <= 3 and len(node["actions"]) <= 2
        visited = int((tree.visits[node["id"]] > 0).sum())
        assert len(node["actions"]) + node["hidden_actions"] == visited
        for edge in node["actions"]:
            assert len(edge["children"]) <= 2
            assert edge["prior"] == bool(tree.prior_mask[node["id"], edge["action"]])
            for child in edge["children"]:
                assert by_id[child["node"]]["depth"] == node["depth"] + 1
                assert by_id[child["node"]]["visits"] == child["visits"]
    json.dumps(doc)  # plain data only


def test_action_names_are_the_domains_asp_atoms():
    assert action_atoms(ROCKS) == ("north", "east", "south", "west", "sample", "check(0)",
                                   "check(1)", "check(2)", "check(3)")
    assert action_atoms(domains.make("tiger")) == ("listen", "open-left", "open-right")


def test_dot_output_is_a_graph_whose_edges_join_declared_nodes(rules_tree):
    tree, _ = rules_tree
    doc = tree_dict(tree, action_atoms(ROCKS), max_depth=2, top_k=3)
    dot = tree_dot(doc, title='rules "fired"\nsample(1)')
    _check_dot(dot)
    if shutil.which("dot"):
        svg = subprocess.run(["dot", "-Tsvg"], input=dot, capture_output=True, text=True,
                             check=False)
        assert svg.returncode == 0, svg.stderr
        assert "<svg" in svg.stdout


def test_explain_writes_the_chosen_steps_tree_as_json_and_dot(tmp_path, capsys):
    out = tmp_path / "tree.json"
    code = cli.main(["explain", "--domain", "battery", "--length", "10", "--rules",
                     "rules/battery_paper.lp", "--sims", "64", "--no-progress",
                     "--first-episode", "3", "--tree-out", str(out), "--tree-step", "1",
                     "--tree-depth", "1"])
    assert code == 0
    doc = json.loads(out.read_text())
    assert (doc["episode"], doc["step"]) == (3, 1) and doc["nodes"][0]["visits"] == 64
    assert doc["action_chosen_from_tree"] == doc["action_taken"]
    assert max(n["depth"] for n in doc["nodes"]) <= 1
    _check_dot((tmp_path / "tree.dot").read_text())
    assert "tree.dot" in capsys.readouterr().out


_STATEMENT = re.compile(
    r'(?P<a>\w+)(?: -> (?P<b>\w+))?(?: \[(?P<attrs>(?:[^\]"]|"(?:[^"\\]|\\.)*")*)\])?;'
    r'|(?P<graph>\w+=(?:\w+|"(?:[^"\\]|\\.)*")(?:; \w+=\w+)?;)')


def _check_dot(dot: str) -> None:
    """The subset of DOT that `tree_dot` writes: one digraph, one statement per line, every
    string closed, every edge between declared nodes."""
    lines = dot.strip().splitlines()
    assert lines[0] == "digraph search_tree {" and lines[-1] == "}"
    declared, edges = set(), []
    for line in lines[1:-1]:
        match = _STATEMENT.fullmatch(line.strip())
        assert match, f"not a DOT statement: {line!r}"
        if match["b"]:
            edges.append((match["a"], match["b"]))
        elif match["a"] not in ("node", "edge", None):
            declared.add(match["a"])
    assert edges and all(a in declared and b in declared for a, b in edges)
    assert dot.count("{") == dot.count("}") == 1
