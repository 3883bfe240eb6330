% The learned rules of docs/data/rocksample_learned_1000x32768.lp (today's labelling) without their exit rule
north :- target(R), guess(R,V), V >= 60, dist(R,D), D <= 3, delta_y(R,DY), DY >= 1.
north :- min_dist(R), guess(R,V), V <= 10, delta_y(R,DY), DY <= -1, num_sampled(N), N <= 0.
north :- min_dist(R), guess(R,V), 70 <= V <= 80, delta_y(R,DY), DY >= 1, num_sampled(N), N <= 0.
south :- target(R), guess(R,V), V >= 60, delta_x(R,DX), DX <= 0, delta_y(R,DY), DY <= -1.
south :- min_dist(R), guess(R,V), 70 <= V <= 80, dist(R,D), D <= 2, delta_y(R,DY), DY <= -1.
south :- min_dist(R), guess(R,V), V <= 10, delta_y(R,DY), DY >= 1, num_sampled(N), N <= 0.
east :- target(R), min_dist(R), delta_x(R,DX), DX >= 1, num_sampled(N), N >= 25.
east :- target(R), guess(R,V), V >= 60, delta_x(R,DX), DX >= 1, delta_y(R,DY), DY <= 0.
sample(R) :- guess(R,V), V >= 90, dist(R,D), D <= 0.
check(R) :- target(R), guess(R,V), V <= 50, dist(R,D), D <= 1.
check(R) :- best_guess(R), guess(R,V), V <= 80, dist(R,D), D <= 0.
check(R) :- target(R), guess(R,V), V <= 50, dist(R,D), D <= 2, delta_x(R,DX), DX <= 0.
check(R) :- target(R), guess(R,V), V <= 50, dist(R,D), D <= 2, delta_y(R,DY), DY >= 1.
check(R) :- min_dist(R), best_guess(R), guess(R,V), V <= 0, delta_x(R,DX), DX >= 1.
cand_target(R) :- min_dist(R), guess(R,V), V >= 70, delta_x(R,DX), DX >= 0.
cand_target(R) :- min_dist(R), guess(R,V), V >= 40, num_sampled(N), N <= 0.
cand_target(R) :- best_guess(R), guess(R,V), V >= 60, dist(R,D), D <= 2, delta_x(R,DX), DX >= 0.
1 { target(R) : cand_target(R) } 1 :- cand_target(_).
:~ target(R), min_dist(R), guess(R,X). [-X@1, R, X]
