% The paper's rules (rules/rocksample_paper.lp) with the target rules of the learned rules of learned.lp
cand_target(R) :- min_dist(R), guess(R,V), V >= 70, delta_x(R,DX), DX >= 0.
cand_target(R) :- min_dist(R), guess(R,V), V >= 40, num_sampled(N), N <= 0.
cand_target(R) :- best_guess(R), guess(R,V), V >= 60, dist(R,D), D <= 2, delta_x(R,DX), DX >= 0.
1 { target(R) : cand_target(R) } 1 :- cand_target(_).
:~ target(R), min_dist(R), guess(R,X). [-X@1, R, X]
east :- target(R), delta_x(R,D), D >= 1.
west :- target(R), delta_x(R,D), D <= -1.
north :- target(R), delta_y(R,D), D >= 1.
south :- target(R), delta_y(R,D), D <= -1.
check(R) :- target(R), not sampled(R), guess(R,V), V <= 50.
check(R) :- guess(R,V), not sampled(R), dist(R,D), D <= 0, V <= 80.
sample(R) :- target(R), dist(R,D), D <= 0, not sampled(R), guess(R,V), V >= 90.
exit :- guess(R,V), V <= 40, not sampled(R), num_sampled(N), N >= 25.
exit :- dist(R,D), 5 <= D <= 8, not sampled(R), num_sampled(N), N >= 25.
