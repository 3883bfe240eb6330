% expect: 3: arithmetic operator in (D/2) is not supported (only + - *)
% only + - * are supported
east :- dist(R,D), D/2 >= 1.
