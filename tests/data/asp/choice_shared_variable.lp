% expect: 3: variable S is shared between the choice rule's body and its elements; not supported
% S is global to the choice rule and used in its elements
1 { target(R) : dist(R,D), R != S } 1 :- sampled(S).
