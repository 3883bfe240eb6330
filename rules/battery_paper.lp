% Battery: the rules ILASP learned in the paper (section 6, "ILASP learns the following
% causal rules"), for clingo and for `pomcp-jax compile`.
%
% Features (docs/domains.md): guess(L,V) -- P(level >= L) as a percentage, L in 0..10;
% dist_next(D) -- distance to the next station ahead (or to the goal); at_station.
%
% L and V are existential, as printed: clingo grounds guess(L,V) over every level L, so
% `check` holds when SOME level L <= 4 has V >= 20.
%
% The paper's rules were learned on the authors' planner, whose host program declares the
% context as `#external guess(L,V) : level(L), prob(V).` with prob 0..90: it never sets
% guess(L,100), so in the context the rules were learned from, a level known for sure
% matches no guess literal. `V <= 90` in both guess bodies states that reading in the rules
% themselves, for any host. Without it guess(0,100), true in every belief, makes `check`
% hold everywhere and `recharge` at every station with the next one >= 2 away.
check :- V >= 20, V <= 90, L <= 4, guess(L,V).
advance :- dist_next(D), D <= 4.
recharge :- L <= 7, V >= 30, V <= 90, D >= 2, dist_next(D), guess(L,V), at_station.
