% Battery: the published policy file of the paper's authors, restated for this project.
%
% This is the rule file the authors' planner loads: the host grounds it once and sets each
% context with assign_external, so only the declared groundings of a feature can be true
% (guess values 0..90 in steps of 10, distances 0..max_dist). Here guess(L,100) or
% dist_next(9) are simply false, exactly as that host sees them (docs/results.md, "The
% authors' Battery rules", measures what that changes).
%
% Restated with two changes: `dist_station_next` is renamed `dist_next` (this project's
% feature name), and the `open`/`open_next` externals are dropped, as this domain has no
% such features. Constants can be set from outside: `--const max_dist=8`.
#program base.
#const num_levels=10.
#const max_dist=6.
level(0..num_levels).
dist(0..max_dist).
prob(0). prob(10). prob(20). prob(30). prob(40). prob(50). prob(60). prob(70). prob(80). prob(90).
#external guess(L,D) : level(L), prob(D).
#external at_station.
#external dist_next(D) : dist(D).
recharge :- V2 <= 6; V1 <= 60; guess(V2, V1); at_station.
check :- V1 >= 5; dist_next(V1).
advance :- V2 <= 8; V1 >= 70; guess(V2, V1).
