% expect: 3: feature predicate sampled cannot be defined by the rules (features come from the context)
% features come from the context
sampled(R) :- dist(R,D), D <= 0.
