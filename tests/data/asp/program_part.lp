% expect: 3: #program step is not supported (only #program base)
% only the base program
#program step(t).
east :- sampled(0).
