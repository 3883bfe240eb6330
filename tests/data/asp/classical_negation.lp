% expect: 3: classical negation (-sampled(0)) is not supported
% strong negation
east :- -sampled(0).
