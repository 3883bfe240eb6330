% expect: 3: guess(R): wrong arity for feature guess/2 (rock, percent)
% guess has two arguments (rock, percent)
east :- guess(R).
