% expect: 4: weak constraint weight V: variable V is not determined by the entity variables among the terms, so clingo's tuple semantics would merge distinct bindings (not separable; add the entity variables it depends on to the terms)
% V belongs to another rock S, not to the terms
1 { target(R) : guess(R,V), V >= 50 } 1.
:~ target(R), guess(S,V). [V@1, R]
east :- target(_).
