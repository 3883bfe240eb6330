% expect: 3: unsafe variable X in comparison X = (D+1) (variables must be bound by a positive feature or derived atom; assignments are not supported)
% assignments are outside the fragment
east :- dist(R,D), X = D + 1, X >= 3.
