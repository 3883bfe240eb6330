% expect: 4: 'not target(R)' negates an atom that depends on a choice; brave consequences are then not compositional (not supported)
% not of a chosen atom
1 { target(R) : dist(R,D), D <= 1 } 1.
east :- guess(R,V), not target(R).
