% Battery: the rules ILASP learned in the paper (section 6, "ILASP learns the following
% causal rules"), transcribed for clingo and for `pomcp-jax compile`.
%
% Features (SPEC.md): guess(L,V) -- P(level >= L) as a percentage floor(10p)*10, L in 0..10;
% dist_next(D) -- distance to the next station ahead (or to the goal); at_station.
%
% The bodies mix variables exactly as printed: L and V are existential (clingo grounds
% guess(L,V) over every level L, so `check` holds when SOME level L <= 4 has V >= 20).
% Ambiguity: the paper's prose reads guess as "the level is <= L with probability V" ("the
% level of battery is considerably low (<= 4) with non-negligible probability (>= 20%)"),
% while SPEC.md defines guess(L,V) as P(level >= L). With SPEC's definition guess(0,100)
% always holds, so L = 0 satisfies both the check and the recharge bodies: check is always
% suggested, and recharge whenever at a station with the next one at least 2 away. We keep
% the rules as written (the learner works on the same features, so it would learn them
% against SPEC's definition); the feature definition is the domain's to decide.
check :- V >= 20, L <= 4, guess(L,V).
advance :- dist_next(D), D <= 4.
recharge :- L <= 7, V >= 30, D >= 2, dist_next(D), guess(L,V), at_station.
