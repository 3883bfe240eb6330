% expect: 3: unsafe variable R in head check(R) (every variable must occur in a positive feature or derived atom of the body)
% R is not bound by the body
check(R) :- num_sampled(N), N >= 25.
