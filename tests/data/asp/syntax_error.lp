% expect: 3: syntax error: unexpected <VARIABLE>
% a missing comma
east :- guess(R,V) V >= 50.
