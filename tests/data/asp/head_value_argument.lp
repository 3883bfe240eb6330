% expect: 3: east(D): argument D is a value (distance); derived and action atoms take entity arguments only
% derived atoms take entity arguments only
east(D) :- dist(R,D).
