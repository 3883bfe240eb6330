% expect: 4: weak constraint level D must be an integer
% levels must be integers
1 { target(R) : dist(R,D) } 1.
:~ target(R), dist(R,D). [1@D, R]
