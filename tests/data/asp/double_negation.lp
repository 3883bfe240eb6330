% expect: 3: double negation (not not sampled(0)) is not supported
% not not
east :- not not sampled(0).
