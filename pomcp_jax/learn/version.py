"""The learner's version: raised whenever a change makes it learn other rules from the same
traces (the labeller, the examples, the bias, the search's answer under a conflict limit).
Sweeps key learned rule sets and learn cells by it, so a results file resumed after such a
change runs those cells again instead of counting cells of older rules as finished;
`tests/test_learn_version.py` pins the rules it learns from a shipped trace and fails
until the version is raised with them. 1: every learner before this constant.
"""

LEARNER_VERSION = 2
