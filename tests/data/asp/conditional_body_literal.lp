% expect: 3: conditional literal sampled(R): dist(R,D) in a body is not supported
% conditional literals in bodies
east :- sampled(R) : dist(R,D).
