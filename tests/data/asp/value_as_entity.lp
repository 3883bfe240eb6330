% expect: 3: variable D is used both as a value (distance) and as an entity index (rock) in guess(D,V)
% D is a distance, used as a rock index
east :- dist(R,D), guess(D,V), V >= 50.
