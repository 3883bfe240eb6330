% RockSample: the rules ILASP learned in the paper (section 6, "ILASP learns the following
% axioms"), transcribed for clingo and for `pomcp-jax compile`.
%
% Features come from the context as facts (docs/domains.md, "RockSample(N, M)"):
%   guess(R,V) dist(R,D) delta_x(R,D) delta_y(R,D) min_dist(R) sampled(R) num_sampled(N).
% The suggested actions are the action atoms that are brave consequences of the optimal
% answer sets of these rules plus the context facts.

% ---- target: which rock to go for -----------------------------------------------------
% The paper writes two normal rules for target(R) and two weak constraints over target(R).
% As normal rules they would make every candidate a target (the weak constraints would then
% rank the unique answer set against nothing and change nothing). The weak constraints only
% have an effect if target is a choice, so -- as the text says, "when multiple rocks can be
% targets according to causal rules, the agent ranks them" -- the two causal rules define the
% candidates and exactly one candidate is chosen as target whenever any exists. When several
% candidates tie at the optimum, all of them are (brave) targets.
cand(R) :- dist(R,D), not sampled(R), D <= 1.
cand(R) :- guess(R,V), not sampled(R), 70 <= V <= 80.
1 { target(R) : cand(R) } 1 :- cand(_).

% The paper's text says "primarily the closeness, secondly the probability to be valuable",
% but its levels say the opposite: the -V constraint is @2, and in clingo the higher level has
% priority. We keep the levels as printed (they are what ILASP learned): first prefer a
% candidate that is at minimum distance and has the highest guess, then the closest one.
% Note -V only applies to min_dist rocks, so any min_dist candidate with V > 0 beats the rest.
:~ target(R), dist(R,D). [D@1, R, D]
:~ target(R), min_dist(R), guess(R,V). [-V@2, R, V]

% ---- moves towards the target ----------------------------------------------------------
east :- target(R), delta_x(R,D), D >= 1.
west :- target(R), delta_x(R,D), D <= -1.
north :- target(R), delta_y(R,D), D >= 1.
south :- target(R), delta_y(R,D), D <= -1.

% ---- check and sample ------------------------------------------------------------------
check(R) :- target(R), not sampled(R), guess(R,V), V <= 50.
check(R) :- guess(R,V), not sampled(R), dist(R,D), D <= 0, V <= 80.
sample(R) :- target(R), dist(R,D), D <= 0, not sampled(R), guess(R,V), V >= 90.

% ---- exit (mapped to east by the domain's action map) ---------------------------------
% R is existential in both rules: some unsampled rock is unpromising (or far away).
exit :- guess(R,V), V <= 40, not sampled(R), num_sampled(N), N >= 25.
exit :- dist(R,D), 5 <= D <= 8, not sampled(R), num_sampled(N), N >= 25.
