% expect: 4: recursion through near/1 is not supported (rules must be stratified and non-recursive)
% near is recursive
near(R) :- dist(R,D), D <= 1.
near(R) :- near(S), delta_x(S,X), delta_x(R,X).
east :- near(_).
