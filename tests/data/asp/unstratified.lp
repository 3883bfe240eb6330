% expect: 4: unstratified negation: a/0 depends on itself through 'not' (not supported)
% a and b negate each other
a :- not b, sampled(0).
b :- not a, sampled(1).
east :- a.
