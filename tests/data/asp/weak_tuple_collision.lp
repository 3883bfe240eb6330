% expect: 5: weak constraints at lines 4 and 5 may produce the same [w@1, terms] tuple, which clingo counts once; give them distinct constant terms or levels (not supported)
% both constraints yield the tuple [1@1, R]
{ target(R) : guess(R,V), V >= 50 }.
:~ target(R), sampled(R). [1@1, R]
:~ target(R), min_dist(R). [1@1, R]
east :- target(_).
