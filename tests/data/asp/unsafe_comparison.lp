% expect: 3: unsafe variable V in comparison V >= 3 (variables must be bound by a positive feature or derived atom; assignments are not supported)
% V occurs only in a comparison
east :- sampled(R), V >= 3.
