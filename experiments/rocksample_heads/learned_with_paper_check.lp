% The learned rules of learned.lp with the check rules of rules/rocksample_paper.lp
cand_target(R) :- min_dist(R), guess(R,V), V >= 70, delta_x(R,DX), DX >= 0.
cand_target(R) :- min_dist(R), guess(R,V), V >= 40, num_sampled(N), N <= 0.
cand_target(R) :- best_guess(R), guess(R,V), V >= 60, dist(R,D), D <= 2, delta_x(R,DX), DX >= 0.
1 { target(R) : cand_target(R) } 1 :- cand_target(_).
:~ target(R), min_dist(R), guess(R,X). [-X@1, R, X]
east :- guess(R,V), V <= 30, delta_x(R,DX), DX <= -1, num_sampled(N), N >= 25.
east :- min_dist(R), guess(R,V), V >= 40, dist(R,D), D >= 2, num_sampled(N), N >= 25.
north :- target(R), guess(R,V), V >= 60, dist(R,D), D <= 3, delta_y(R,DY), DY >= 1.
north :- min_dist(R), guess(R,V), V <= 10, delta_y(R,DY), DY <= -1, num_sampled(N), N <= 0.
north :- min_dist(R), guess(R,V), 70 <= V <= 80, delta_y(R,DY), DY >= 1, num_sampled(N), N <= 0.
south :- target(R), guess(R,V), V >= 60, delta_x(R,DX), DX <= 0, delta_y(R,DY), DY <= -1.
south :- min_dist(R), guess(R,V), 70 <= V <= 80, dist(R,D), D <= 2, delta_y(R,DY), DY <= -1.
south :- min_dist(R), guess(R,V), V <= 10, delta_y(R,DY), DY >= 1, num_sampled(N), N <= 0.
check(R) :- target(R), not sampled(R), guess(R,V), V <= 50.
check(R) :- guess(R,V), not sampled(R), dist(R,D), D <= 0, V <= 80.
sample(R) :- guess(R,V), V >= 90, dist(R,D), D <= 0.
