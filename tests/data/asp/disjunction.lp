% expect: 3: disjunction is not supported (use a choice rule)
% a disjunctive head
east ; west :- sampled(0).
