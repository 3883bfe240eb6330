% expect: 4: choice rule condition 'target(R)' depends on a choice; nested choices are not supported
% a choice conditioned on another choice
1 { target(R) : dist(R,D), D <= 1 } 1.
{ next(R) : target(R) }.
east :- next(_).
