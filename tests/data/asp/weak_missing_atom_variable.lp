% expect: 4: weak constraint: variable R of the chosen atom target(R) must appear among the terms [w@l, ..., R, ...] (otherwise clingo merges the tuples of distinct atoms; not separable)
% R is not among the terms: clingo would merge the tuples of different rocks
1 { target(R) : guess(R,V), V >= 50 } 1.
:~ target(R), dist(R,D). [D@1, D]
east :- target(_).
