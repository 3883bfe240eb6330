% expect: 4: the body uses 2 atoms that depend on choices (target(R), target(S)); only one is supported (brave consequences must be linear)
% a body with two chosen atoms is not linear
{ target(R) : dist(R,D), D <= 1 }.
east :- target(R), target(S), R != S.
