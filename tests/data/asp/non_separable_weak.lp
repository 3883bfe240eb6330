% expect: 4: weak constraint is not separable: it must mention exactly one chosen atom, positively, and otherwise only atoms that do not depend on choices (found target(R), target(S))
% a weak constraint over two chosen atoms
1 { target(R) : guess(R,V), V >= 50 } 2.
:~ target(R), target(S), R != S. [1@1, R, S]
east :- target(_).
